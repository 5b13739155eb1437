// SqliteCatalog: the embedded catalog in one SQLite file (sqlite_catalog.h, catalog/README.md).
#include "patina/catalog/sqlite_catalog.h"

#include <sqlite3.h>

#include <limits>
#include <set>
#include <system_error>
#include <utility>

#include "catalog_rows.h"
#include "catalog_util.h"
#include "sqlite_statement.h"
#include "version_files.h"

namespace patina::catalog {

using protocol::Status;
using protocol::StatusOr;

namespace {

// Forward migrations, one per schema version: kMigrations[i] takes user_version i to i + 1.
// Rule (catalog/README.md): never edit a released entry; append a new one.
const char* const kMigrations[] = {
    // 0 -> 1: models, versions, uploads, jobs, tokens.
    R"sql(
CREATE TABLE models (
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL CHECK (length(name) BETWEEN 1 AND 200),
  scene TEXT NOT NULL,
  is_public INTEGER NOT NULL DEFAULT 1 CHECK (is_public IN (0, 1)),
  inputs TEXT NOT NULL DEFAULT '{}',
  current_version INTEGER REFERENCES versions(id),
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL
);
CREATE TABLE versions (
  id INTEGER PRIMARY KEY,
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  number INTEGER NOT NULL CHECK (number >= 1),
  path TEXT NOT NULL UNIQUE,
  state TEXT NOT NULL DEFAULT 'published' CHECK (state IN ('published', 'retired')),
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  created_ms INTEGER NOT NULL,
  UNIQUE (model_id, number)
);
CREATE TABLE uploads (
  id TEXT PRIMARY KEY CHECK (length(id) = 32),
  state TEXT NOT NULL CHECK (state IN ('partial', 'complete')),
  length INTEGER NOT NULL CHECK (length >= 0),
  offset INTEGER NOT NULL DEFAULT 0 CHECK (offset >= 0 AND offset <= length),
  sha256 TEXT CHECK (sha256 IS NULL OR length(sha256) = 64),
  filename TEXT NOT NULL DEFAULT '',
  metadata TEXT NOT NULL DEFAULT '{}',
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL,
  CHECK (state = 'partial' OR (sha256 IS NOT NULL AND offset = length))
);
CREATE INDEX uploads_sha256 ON uploads(sha256);
CREATE TABLE jobs (
  id INTEGER PRIMARY KEY,
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'done', 'failed', 'cancelled')),
  inputs TEXT NOT NULL,
  stage TEXT NOT NULL DEFAULT '',
  progress REAL NOT NULL DEFAULT 0 CHECK (progress >= 0 AND progress <= 1),
  stages TEXT NOT NULL DEFAULT '[]',
  error TEXT NOT NULL DEFAULT '',
  attempts INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL DEFAULT 3 CHECK (max_attempts >= 1),
  worker TEXT NOT NULL DEFAULT '',
  lease_until_ms INTEGER NOT NULL DEFAULT 0,
  heartbeat_ms INTEGER NOT NULL DEFAULT 0,
  version_id INTEGER REFERENCES versions(id),
  created_ms INTEGER NOT NULL,
  updated_ms INTEGER NOT NULL
);
CREATE INDEX jobs_claim ON jobs(state, lease_until_ms, id);
CREATE INDEX jobs_model ON jobs(model_id, id);
CREATE TABLE tokens (
  id INTEGER PRIMARY KEY,
  hash TEXT NOT NULL UNIQUE CHECK (length(hash) = 64),
  role TEXT NOT NULL CHECK (role IN ('viewer', 'staff', 'admin')),
  label TEXT NOT NULL DEFAULT '',
  created_ms INTEGER NOT NULL
);
)sql",
    // 1 -> 2: hot spots and layouts (viewer metadata), with revisions for ETags.
    R"sql(
CREATE TABLE hotspots (
  id INTEGER PRIMARY KEY,
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  ordinal INTEGER NOT NULL DEFAULT 0,
  px REAL NOT NULL, py REAL NOT NULL, pz REAL NOT NULL,
  nx REAL NOT NULL, ny REAL NOT NULL, nz REAL NOT NULL,
  title TEXT NOT NULL,
  body TEXT NOT NULL DEFAULT '',
  kind TEXT NOT NULL CHECK (kind IN ('text', 'image', 'link', 'model')),
  target TEXT NOT NULL DEFAULT '',
  revision INTEGER NOT NULL DEFAULT 1,
  updated_ms INTEGER NOT NULL
);
CREATE INDEX hotspots_model ON hotspots(model_id, ordinal, id);
CREATE TABLE layouts (
  model_id INTEGER PRIMARY KEY REFERENCES models(id) ON DELETE CASCADE,
  document TEXT NOT NULL,
  revision INTEGER NOT NULL DEFAULT 1,
  updated_ms INTEGER NOT NULL
);
)sql",
    // 2 -> 3: technical prints (issue 14), each rendered by one job from one version.
    R"sql(
CREATE TABLE prints (
  id INTEGER PRIMARY KEY,
  model_id INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  version_id INTEGER NOT NULL REFERENCES versions(id),
  job_id INTEGER NOT NULL UNIQUE REFERENCES jobs(id),
  request TEXT NOT NULL,
  files TEXT NOT NULL DEFAULT '{}',
  created_ms INTEGER NOT NULL
);
CREATE INDEX prints_model ON prints(model_id, id);
)sql",
    // 3 -> 4: token lifecycle (expiry, last use, revocation) and the audit log of writes (issue 19).
    R"sql(
ALTER TABLE tokens ADD COLUMN expires_ms INTEGER;
ALTER TABLE tokens ADD COLUMN last_used_ms INTEGER;
ALTER TABLE tokens ADD COLUMN revoked_ms INTEGER;
CREATE TABLE audit (
  id INTEGER PRIMARY KEY,
  at_ms INTEGER NOT NULL,
  token_id INTEGER,
  token_label TEXT NOT NULL DEFAULT '',
  method TEXT NOT NULL,
  route TEXT NOT NULL,
  target TEXT NOT NULL DEFAULT '',
  status INTEGER NOT NULL
);
)sql",
    // 4 -> 5: model management (issue 19): the ids of deleted models, so that no later model gets
    // one (an INTEGER PRIMARY KEY reuses the highest id once its row is gone, and a browser may
    // hold a deleted model's immutable URLs).
    R"sql(
CREATE TABLE deleted_models (
  id INTEGER PRIMARY KEY,
  deleted_ms INTEGER NOT NULL
);
)sql",
    // 5 -> 6: sign-in sessions of the web pages, each of one token, and the client address of
    // an audited write (issue 19).
    R"sql(
CREATE TABLE sessions (
  id INTEGER PRIMARY KEY,
  hash TEXT NOT NULL UNIQUE,
  token_id INTEGER NOT NULL REFERENCES tokens(id),
  csrf_sha256 TEXT NOT NULL,
  created_ms INTEGER NOT NULL,
  expires_ms INTEGER NOT NULL
);
CREATE INDEX sessions_expiry ON sessions(expires_ms);
ALTER TABLE audit ADD COLUMN client TEXT NOT NULL DEFAULT '';
)sql",
};
static_assert(std::size(kMigrations) == kSchemaVersion, "one migration per schema version");

Status sqliteError(sqlite3* db, const std::string& what) {
  return protocol::ioError("catalog: " + what + ": " + sqlite3_errmsg(db));
}

std::string keyText(std::int64_t id) { return std::to_string(id); }
const std::string& keyText(const std::string& id) { return id; }

// Every remaining row of `s`, read by `read`; a step failure becomes `what`.
template <typename Row>
StatusOr<std::vector<Row>> allRows(Statement& s, const char* what) {
  std::vector<Row> out;
  while (s.step()) out.push_back(readRow<Row>(s));
  if (s.failed()) return s.error(what);
  return out;
}

// The one row of `table` whose id is `id`, read by `read`; kNotFound names "<noun> <id>".
template <typename Row, typename Key>
StatusOr<Row> rowById(sqlite3* db, const char* table, const char* columns, const char* noun, const Key& id) {
  Statement s(db, std::string("SELECT ") + columns + " FROM " + table + " WHERE id = ?");
  s.bind(1, id);
  if (!s.step()) {
    if (s.failed()) return s.error(std::string("cannot read ") + noun);
    return protocol::notFound(std::string(noun) + " " + keyText(id) + " not found");
  }
  return readRow<Row>(s);
}

}  // namespace

SqliteCatalog::SqliteCatalog(std::filesystem::path file, sqlite3* db) : file_(std::move(file)), db_(db) {}

SqliteCatalog::~SqliteCatalog() {
  if (db_ != nullptr) sqlite3_close_v2(db_);
}

StatusOr<std::unique_ptr<SqliteCatalog>> SqliteCatalog::open(const std::filesystem::path& file) {
  return openAtVersion(file, kSchemaVersion);
}

StatusOr<std::unique_ptr<SqliteCatalog>> SqliteCatalog::openAtVersion(const std::filesystem::path& file, int version) {
  if (version < 1 || version > kSchemaVersion) {
    return protocol::invalidArgument("catalog: no schema version " + std::to_string(version));
  }
  std::error_code ec;
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path(), ec);
  sqlite3* db = nullptr;
  int rc =
      sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string message = db ? sqlite3_errmsg(db) : "out of memory";
    if (db) sqlite3_close_v2(db);
    return protocol::ioError("catalog: cannot open " + file.string() + ": " + message);
  }
  std::unique_ptr<SqliteCatalog> catalog(new SqliteCatalog(file, db));
  sqlite3_busy_timeout(db, 10000);
  // journal_mode=WAL is persistent in the file; foreign keys are per connection.
  const char* pragmas = "PRAGMA journal_mode=WAL; PRAGMA foreign_keys=ON; PRAGMA synchronous=NORMAL;";
  if (sqlite3_exec(db, pragmas, nullptr, nullptr, nullptr) != SQLITE_OK) {
    return sqliteError(db, "cannot configure " + file.string());
  }
  PATINA_RETURN_IF_ERROR(catalog->migrate(version));
  catalog->schema_ = version;
  return catalog;
}

Status SqliteCatalog::migrate(int target_version) {
  std::lock_guard lock(mutex_);
  // BEGIN IMMEDIATE: two processes opening a fresh file at once migrate it exactly once.
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  Statement get(db_, "PRAGMA user_version");
  if (!get.ok() || !get.step()) return sqliteError(db_, "cannot read user_version");
  int current = static_cast<int>(get.int64(0));
  get.reset();
  if (current > kSchemaVersion) {
    return protocol::failedPrecondition("catalog: " + file_.string() + " has schema version " +
                                        std::to_string(current) + ", newer than this build's " +
                                        std::to_string(kSchemaVersion));
  }
  for (int v = current; v < target_version; ++v) {
    if (sqlite3_exec(db_, kMigrations[v], nullptr, nullptr, nullptr) != SQLITE_OK) {
      return sqliteError(db_, "migration to schema version " + std::to_string(v + 1) + " failed");
    }
  }
  if (target_version > current) {
    // PRAGMA takes no bound parameters; the value is an integer from this file, not input.
    std::string set = "PRAGMA user_version = " + std::to_string(target_version);
    if (sqlite3_exec(db_, set.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) {
      return sqliteError(db_, "cannot set user_version");
    }
  }
  return tx.commit();
}

int SqliteCatalog::schemaVersion() {
  std::lock_guard lock(mutex_);
  Statement get(db_, "PRAGMA user_version");
  if (!get.ok() || !get.step()) return -1;
  return static_cast<int>(get.int64(0));
}

// ---------------------------------------------------------------------------------------------
// models

StatusOr<Model> SqliteCatalog::createModel(const std::string& name, const std::string& scene_json, bool is_public) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  // The id past every model there is or was (deleted_models, from schema 5): ids are never reused.
  const char* const next_id = schema_ >= 5 ? "max(coalesce((SELECT max(id) FROM models), 0), "
                                             "coalesce((SELECT max(id) FROM deleted_models), 0)) + 1"
                                           : "coalesce((SELECT max(id) FROM models), 0) + 1";
  Statement s(db_, std::string("INSERT INTO models (id, name, scene, is_public, created_ms, updated_ms) VALUES (") +
                       next_id + ", ?, ?, ?, ?, ?) RETURNING " + kModelColumns);
  s.bind(1, name).bind(2, scene_json).bind(3, is_public ? 1 : 0).bind(4, now).bind(5, now);
  if (!s.step()) return s.error("cannot create model");
  return readRow<Model>(s);
}

StatusOr<Model> SqliteCatalog::model(std::int64_t id) {
  std::lock_guard lock(mutex_);
  return rowById<Model>(db_, "models", kModelColumns, "model", id);
}

StatusOr<std::vector<Model>> SqliteCatalog::listModels() {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kModelColumns + " FROM models ORDER BY id");
  return allRows<Model>(s, "cannot list models");
}

Status SqliteCatalog::setModelScene(std::int64_t id, const std::string& scene_json) {
  return setModelText(id, "UPDATE models SET scene = ?, updated_ms = ? WHERE id = ?", scene_json);
}

Status SqliteCatalog::setModelInputs(std::int64_t id, const std::string& inputs_json) {
  return setModelText(id, "UPDATE models SET inputs = ?, updated_ms = ? WHERE id = ?", inputs_json);
}

StatusOr<Model> SqliteCatalog::updateModel(std::int64_t id, const ModelPatch& patch) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("UPDATE models SET name = coalesce(?, name), is_public = coalesce(?, is_public), "
                               "updated_ms = ? WHERE id = ? RETURNING ") +
                       kModelColumns);
  if (patch.name) {
    s.bind(1, *patch.name);
  } else {
    s.bindNull(1);
  }
  s.bind(2, patch.is_public ? std::optional<std::int64_t>(*patch.is_public ? 1 : 0) : std::nullopt);
  s.bind(3, nowMs()).bind(4, id);
  if (s.step()) return readRow<Model>(s);
  if (s.failed()) return s.error("cannot update model");
  return protocol::notFound("model " + std::to_string(id) + " not found");
}

StatusOr<DeletedModel> SqliteCatalog::deleteModel(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  DeletedModel out;
  PATINA_ASSIGN_OR_RETURN(out.model, rowById<Model>(db_, "models", kModelColumns, "model", id));
  // The content hashes this model's inputs and jobs name, and those any other model's do.
  std::set<std::string> mine, others;
  for (const std::string& sha : contentHashesIn(out.model.inputs_json)) mine.insert(sha);
  {
    Statement jobs(db_, "SELECT inputs FROM jobs WHERE model_id = ?");
    jobs.bind(1, id);
    while (jobs.step()) {
      for (const std::string& sha : contentHashesIn(jobs.text(0))) mine.insert(sha);
    }
    if (jobs.failed()) return jobs.error("cannot read jobs");
    Statement other(db_,
                    "SELECT inputs FROM models WHERE id <> ?1 UNION ALL SELECT inputs FROM jobs WHERE model_id <> ?1");
    other.bind(1, id);
    while (other.step()) {
      for (const std::string& sha : contentHashesIn(other.text(0))) others.insert(sha);
    }
    if (other.failed()) return other.error("cannot read inputs");
  }
  {
    Statement versions(db_, "SELECT path FROM versions WHERE model_id = ? ORDER BY number");
    versions.bind(1, id);
    while (versions.step()) out.version_paths.push_back(versions.text(0));
    if (versions.failed()) return versions.error("cannot list versions");
    Statement prints(db_, "SELECT id FROM prints WHERE model_id = ? ORDER BY id");
    prints.bind(1, id);
    while (prints.step()) out.print_ids.push_back(prints.int64(0));
    if (prints.failed()) return prints.error("cannot list prints");
  }
  // The rows, children before parents (versions and jobs name each other).
  const char* const deletes[] = {
      "UPDATE models SET current_version = NULL WHERE id = ?",
      "DELETE FROM prints WHERE model_id = ?",
      "UPDATE jobs SET version_id = NULL WHERE model_id = ?",
      "DELETE FROM versions WHERE model_id = ?",
      "DELETE FROM jobs WHERE model_id = ?",
      "DELETE FROM hotspots WHERE model_id = ?",
      "DELETE FROM layouts WHERE model_id = ?",
      "DELETE FROM models WHERE id = ?",
  };
  for (const char* sql : deletes) {
    Statement d(db_, sql);
    d.bind(1, id);
    d.step();
    if (d.failed()) return d.error("cannot delete model " + std::to_string(id));
  }
  for (const std::string& sha : mine) {
    if (others.count(sha)) continue;
    Statement d(db_, "DELETE FROM uploads WHERE sha256 = ? AND state = 'complete' AND created_ms <= ?");
    d.bind(1, sha).bind(2, out.model.updated_ms);
    d.step();
    if (d.failed()) return d.error("cannot delete uploads");
    Statement left(db_, "SELECT 1 FROM uploads WHERE sha256 = ?");
    left.bind(1, sha);
    const bool kept = left.step();
    if (left.failed()) return left.error("cannot read uploads");
    if (!kept) out.freed_uploads.push_back(sha);
  }
  Statement tomb(db_, "INSERT OR REPLACE INTO deleted_models (id, deleted_ms) VALUES (?, ?)");
  tomb.bind(1, id).bind(2, nowMs());
  tomb.step();
  if (tomb.failed()) return tomb.error("cannot record deleted model");
  PATINA_RETURN_IF_ERROR(tx.commit());
  return out;
}

Status SqliteCatalog::setModelText(std::int64_t id, const char* update, const std::string& value) {
  std::lock_guard lock(mutex_);
  Statement s(db_, update);
  s.bind(1, value).bind(2, nowMs()).bind(3, id);
  s.step();
  if (s.failed()) return s.error("cannot update model");
  if (sqlite3_changes(db_) == 0) return protocol::notFound("model " + std::to_string(id) + " not found");
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// versions

StatusOr<Version> SqliteCatalog::version(std::int64_t version_id) {
  std::lock_guard lock(mutex_);
  return rowById<Version>(db_, "versions", kVersionColumns, "version", version_id);
}

StatusOr<Version> SqliteCatalog::versionByNumber(std::int64_t model_id, int number) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kVersionColumns + " FROM versions WHERE model_id = ? AND number = ?");
  s.bind(1, model_id).bind(2, number);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read version");
    return protocol::notFound("model " + std::to_string(model_id) + " has no version " + std::to_string(number));
  }
  return readRow<Version>(s);
}

StatusOr<std::vector<Version>> SqliteCatalog::listVersions(std::int64_t model_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kVersionColumns + " FROM versions WHERE model_id = ? ORDER BY number");
  s.bind(1, model_id);
  return allRows<Version>(s, "cannot list versions");
}

StatusOr<Model> SqliteCatalog::setCurrentVersion(std::int64_t model_id, int number) {
  std::lock_guard lock(mutex_);
  // One statement: the version is looked up and made current under the same write lock.
  Statement s(db_, std::string("UPDATE models SET current_version = (SELECT id FROM versions WHERE model_id = ?1 "
                               "AND number = ?2 AND state = 'published'), updated_ms = ?3 WHERE id = ?1 AND EXISTS "
                               "(SELECT 1 FROM versions WHERE model_id = ?1 AND number = ?2 AND state = 'published') "
                               "RETURNING ") +
                       kModelColumns);
  s.bind(1, model_id).bind(2, number).bind(3, nowMs());
  if (s.step()) return readRow<Model>(s);
  if (s.failed()) return s.error("cannot set current version");
  s.reset();
  // Nothing changed: say why.
  Statement model(db_, "SELECT 1 FROM models WHERE id = ?");
  model.bind(1, model_id);
  if (!model.step()) {
    if (model.failed()) return model.error("cannot read model");
    return protocol::notFound("model " + std::to_string(model_id) + " not found");
  }
  Statement version(db_, "SELECT state FROM versions WHERE model_id = ? AND number = ?");
  version.bind(1, model_id).bind(2, number);
  if (!version.step()) {
    if (version.failed()) return version.error("cannot read version");
    return protocol::notFound("model " + std::to_string(model_id) + " has no version " + std::to_string(number));
  }
  return protocol::failedPrecondition("model " + std::to_string(model_id) + " version " + std::to_string(number) +
                                      " is " + version.text(0));
}

// ---------------------------------------------------------------------------------------------
// uploads

StatusOr<Upload> SqliteCatalog::recordCompleteUpload(const std::string& sha256, std::int64_t size,
                                                     const std::string& filename) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  Statement s(db_, std::string("INSERT INTO uploads (id, state, length, offset, sha256, filename, "
                               "created_ms, updated_ms) VALUES (?, 'complete', ?, ?, ?, ?, ?, ?) "
                               "RETURNING ") +
                       kUploadColumns);
  s.bind(1, randomHex(16)).bind(2, size).bind(3, size).bind(4, sha256).bind(5, filename);
  s.bind(6, now).bind(7, now);
  if (!s.step()) return s.error("cannot record upload");
  return readRow<Upload>(s);
}

StatusOr<Upload> SqliteCatalog::createUpload(std::int64_t length, const std::string& filename,
                                             const std::string& metadata_json) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  Statement s(db_, std::string("INSERT INTO uploads (id, state, length, offset, filename, metadata, "
                               "created_ms, updated_ms) VALUES (?, 'partial', ?, 0, ?, ?, ?, ?) "
                               "RETURNING ") +
                       kUploadColumns);
  s.bind(1, randomHex(16)).bind(2, length).bind(3, filename).bind(4, metadata_json);
  s.bind(5, now).bind(6, now);
  if (!s.step()) return s.error("cannot create upload");
  return readRow<Upload>(s);
}

StatusOr<Upload> SqliteCatalog::upload(const std::string& id) {
  std::lock_guard lock(mutex_);
  return rowById<Upload>(db_, "uploads", kUploadColumns, "upload", id);
}

Status SqliteCatalog::advanceUpload(const std::string& id, std::int64_t expected_offset, std::int64_t new_offset) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE uploads SET offset = ?, updated_ms = ? "
                   "WHERE id = ? AND state = 'partial' AND offset = ?");
  s.bind(1, new_offset).bind(2, nowMs()).bind(3, id).bind(4, expected_offset);
  s.step();
  if (s.failed()) return s.error("cannot advance upload");
  if (sqlite3_changes(db_) == 1) return Status::ok();
  Statement get(db_, "SELECT offset, state FROM uploads WHERE id = ?");
  get.bind(1, id);
  if (!get.step()) return protocol::notFound("upload " + id + " not found");
  if (get.text(1) != "partial") return protocol::failedPrecondition("upload " + id + " is complete");
  return protocol::failedPrecondition("upload " + id + " is at offset " + std::to_string(get.int64(0)) + ", not " +
                                      std::to_string(expected_offset));
}

Status SqliteCatalog::completeUpload(const std::string& id, const std::string& sha256) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE uploads SET state = 'complete', sha256 = ?, updated_ms = ? "
                   "WHERE id = ? AND state = 'partial' AND offset = length");
  s.bind(1, sha256).bind(2, nowMs()).bind(3, id);
  s.step();
  if (s.failed()) return s.error("cannot complete upload");
  if (sqlite3_changes(db_) == 0) {
    return protocol::failedPrecondition("upload " + id + " is not a finished partial upload");
  }
  return Status::ok();
}

Status SqliteCatalog::deleteUpload(const std::string& id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM uploads WHERE id = ?");
  s.bind(1, id);
  s.step();
  if (s.failed()) return s.error("cannot delete upload");
  if (sqlite3_changes(db_) == 0) return protocol::notFound("upload " + id + " not found");
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// jobs

StatusOr<Job> SqliteCatalog::enqueueJob(std::int64_t model_id, const std::string& inputs_json, int max_attempts) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  Statement s(db_, std::string("INSERT INTO jobs (model_id, state, inputs, max_attempts, created_ms, "
                               "updated_ms) VALUES (?, 'queued', ?, ?, ?, ?) RETURNING ") +
                       kJobColumns);
  s.bind(1, model_id).bind(2, inputs_json).bind(3, max_attempts).bind(4, now).bind(5, now);
  if (!s.step()) return s.error("cannot enqueue job");
  return readRow<Job>(s);
}

StatusOr<Job> SqliteCatalog::job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  return rowById<Job>(db_, "jobs", kJobColumns, "job", id);
}

StatusOr<std::vector<Job>> SqliteCatalog::listJobs(std::int64_t model_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kJobColumns + " FROM jobs WHERE model_id = ? ORDER BY id");
  s.bind(1, model_id);
  return allRows<Job>(s, "cannot list jobs");
}

StatusOr<std::vector<Job>> SqliteCatalog::listRecentJobs(std::int64_t model_id, int limit) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kJobColumns + " FROM jobs WHERE model_id = ? ORDER BY id DESC LIMIT ?");
  s.bind(1, model_id).bind(2, static_cast<std::int64_t>(limit));
  return allRows<Job>(s, "cannot list jobs");
}

StatusOr<std::optional<Job>> SqliteCatalog::claimJob(const std::string& worker, std::int64_t lease_ms) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  // A dead worker's job whose attempts are used up fails with the reason.
  {
    Statement expire(db_, "UPDATE jobs SET state = 'failed', worker = '', updated_ms = ?, "
                          "error = CASE WHEN error = '' THEN 'worker lease expired' ELSE error END "
                          "|| ' (after ' || attempts || ' attempts)' "
                          "WHERE state = 'running' AND lease_until_ms < ? AND attempts >= max_attempts");
    expire.bind(1, now).bind(2, now);
    expire.step();
    if (expire.failed()) return expire.error("cannot expire jobs");
  }
  Statement pick(db_, "SELECT id, state FROM jobs WHERE state = 'queued' "
                      "OR (state = 'running' AND lease_until_ms < ?) ORDER BY id LIMIT 1");
  pick.bind(1, now);
  if (!pick.step()) {
    if (pick.failed()) return pick.error("cannot pick job");
    PATINA_RETURN_IF_ERROR(tx.commit());
    return std::optional<Job>();
  }
  std::int64_t id = pick.int64(0);
  bool was_running = pick.text(1) == "running";
  pick.reset();
  Statement claim(db_, std::string("UPDATE jobs SET state = 'running', worker = ?, lease_until_ms = ?, "
                                   "heartbeat_ms = ?, attempts = attempts + 1, updated_ms = ?, "
                                   "error = CASE WHEN ? THEN 'worker lease expired' ELSE error END "
                                   "WHERE id = ? RETURNING ") +
                           kJobColumns);
  claim.bind(1, worker).bind(2, now + lease_ms).bind(3, now).bind(4, now);
  claim.bind(5, was_running ? 1 : 0).bind(6, id);
  if (!claim.step()) return claim.error("cannot claim job");
  Job job = readRow<Job>(claim);
  claim.reset();
  PATINA_RETURN_IF_ERROR(tx.commit());
  return std::optional<Job>(std::move(job));
}

Status SqliteCatalog::heartbeat(std::int64_t job_id, const std::string& worker, std::int64_t lease_ms,
                                const std::string& stage, double progress, const std::string& stages_json) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  Statement s(db_, "UPDATE jobs SET lease_until_ms = ?, heartbeat_ms = ?, stage = ?, progress = ?, "
                   "stages = ?, updated_ms = ? WHERE id = ? AND state = 'running' AND worker = ?");
  s.bind(1, now + lease_ms).bind(2, now).bind(3, stage).bind(4, progress < 0 ? 0.0 : progress > 1 ? 1.0 : progress);
  s.bind(5, stages_json).bind(6, now).bind(7, job_id).bind(8, worker);
  s.step();
  if (s.failed()) return s.error("cannot record heartbeat");
  if (sqlite3_changes(db_) == 1) return Status::ok();
  Statement get(db_, "SELECT state FROM jobs WHERE id = ?");
  get.bind(1, job_id);
  if (!get.step()) return protocol::notFound("job " + std::to_string(job_id) + " not found");
  if (get.text(0) == "cancelled") {
    return protocol::failedPrecondition("job " + std::to_string(job_id) + " is cancelled");
  }
  return protocol::failedPrecondition("job " + std::to_string(job_id) + " is not leased by " + worker);
}

Status SqliteCatalog::failJob(std::int64_t job_id, const std::string& worker, const std::string& error,
                              bool retryable) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE jobs SET state = CASE WHEN ? AND attempts < max_attempts THEN 'queued' "
                   "ELSE 'failed' END, error = ?, worker = '', lease_until_ms = 0, updated_ms = ? "
                   "WHERE id = ? AND state = 'running' AND worker = ?");
  s.bind(1, retryable ? 1 : 0).bind(2, error).bind(3, nowMs()).bind(4, job_id).bind(5, worker);
  s.step();
  if (s.failed()) return s.error("cannot record job failure");
  if (sqlite3_changes(db_) == 0) {
    return protocol::failedPrecondition("job " + std::to_string(job_id) + " is not leased by " + worker);
  }
  return Status::ok();
}

Status SqliteCatalog::requeueJob(std::int64_t job_id, const std::string& worker, const std::string& reason) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE jobs SET state = 'queued', attempts = MAX(attempts - 1, 0), error = ?, worker = '', "
                   "lease_until_ms = 0, updated_ms = ? WHERE id = ? AND state = 'running' AND worker = ?");
  s.bind(1, reason).bind(2, nowMs()).bind(3, job_id).bind(4, worker);
  s.step();
  if (s.failed()) return s.error("cannot requeue job");
  if (sqlite3_changes(db_) == 0) {
    return protocol::failedPrecondition("job " + std::to_string(job_id) + " is not leased by " + worker);
  }
  return Status::ok();
}

Status SqliteCatalog::cancelJob(std::int64_t job_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE jobs SET state = 'cancelled', updated_ms = ? "
                   "WHERE id = ? AND state IN ('queued', 'running')");
  s.bind(1, nowMs()).bind(2, job_id);
  s.step();
  if (s.failed()) return s.error("cannot cancel job");
  if (sqlite3_changes(db_) == 1) return Status::ok();
  Statement get(db_, "SELECT state FROM jobs WHERE id = ?");
  get.bind(1, job_id);
  if (!get.step()) return protocol::notFound("job " + std::to_string(job_id) + " not found");
  return protocol::failedPrecondition("job " + std::to_string(job_id) + " is already " + get.text(0));
}

StatusOr<Version> SqliteCatalog::publishVersion(std::int64_t job_id, const std::string& worker,
                                                const std::filesystem::path& data_dir,
                                                const std::filesystem::path& staged_file,
                                                const std::string& stages_json) {
  std::lock_guard lock(mutex_);
  std::int64_t now = nowMs();
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  Statement get(db_, "SELECT model_id FROM jobs WHERE id = ? AND state = 'running' AND worker = ?");
  get.bind(1, job_id).bind(2, worker);
  if (!get.step()) {
    if (get.failed()) return get.error("cannot read job");
    return protocol::failedPrecondition("job " + std::to_string(job_id) + " is not leased by " + worker);
  }
  std::int64_t model_id = get.int64(0);
  get.reset();
  Statement next(db_, "SELECT coalesce(max(number), 0) + 1 FROM versions WHERE model_id = ?");
  next.bind(1, model_id);
  if (!next.step()) return next.error("cannot number version");
  int number = static_cast<int>(next.int64(0));
  next.reset();
  // In place (the blob store's publish, docs/blob_store.md): only rows change here, no file
  // operation happens inside the transaction.
  PATINA_ASSIGN_OR_RETURN(number, inPlaceVersionNumber(data_dir, model_id, number, staged_file));
  const std::string relative = versionRelativePath(data_dir, staged_file);
  Statement insert(db_, std::string("INSERT INTO versions (model_id, number, path, job_id, created_ms) "
                                    "VALUES (?, ?, ?, ?, ?) RETURNING ") +
                            kVersionColumns);
  insert.bind(1, model_id).bind(2, number).bind(3, relative).bind(4, job_id).bind(5, now);
  if (!insert.step()) return insert.error("cannot insert version");
  Version version = readRow<Version>(insert);
  insert.reset();
  Statement current(db_, "UPDATE models SET current_version = ?, updated_ms = ? WHERE id = ?");
  current.bind(1, version.id).bind(2, now).bind(3, model_id);
  current.step();
  if (current.failed()) return current.error("cannot set current version");
  Statement done(db_, "UPDATE jobs SET state = 'done', stage = 'publish', progress = 1, stages = ?, "
                      "version_id = ?, worker = '', lease_until_ms = 0, error = '', updated_ms = ? "
                      "WHERE id = ?");
  done.bind(1, stages_json).bind(2, version.id).bind(3, now).bind(4, job_id);
  done.step();
  if (done.failed()) return done.error("cannot finish job");
  PATINA_RETURN_IF_ERROR(tx.commit());
  return version;
}

StatusOr<int> SqliteCatalog::sweepOrphanFiles(blobstore::BlobStore& blobs, const std::filesystem::path& scratch_dir,
                                              std::int64_t grace_ms) {
  std::lock_guard lock(mutex_);
  // Under the write lock: publishVersion places files while holding it, so no placed file is
  // ever seen here without its row.
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  std::int64_t now = nowMs();
  auto named = [&](const std::string& relative) -> StatusOr<bool> {
    Statement s(db_, "SELECT 1 FROM versions WHERE path = ?");
    s.bind(1, relative);
    bool found = s.step();
    if (s.failed()) return s.error("cannot read versions");
    return found;
  };
  auto live = [&](std::int64_t job_id) -> StatusOr<bool> {
    Statement s(db_, "SELECT 1 FROM jobs WHERE id = ? AND state = 'running' AND lease_until_ms >= ?");
    s.bind(1, job_id).bind(2, now);
    bool found = s.step();
    if (s.failed()) return s.error("cannot read jobs");
    return found;
  };
  auto rowExists = [&](const char* sql, std::int64_t value) -> StatusOr<bool> {
    Statement s(db_, sql);
    s.bind(1, value);
    bool found = s.step();
    if (s.failed()) return s.error("cannot read rows");
    return found;
  };
  auto upload_query = [&](const char* sql, const std::string& value) -> StatusOr<bool> {
    Statement s(db_, sql);
    s.bind(1, value);
    bool found = s.step();
    if (s.failed()) return s.error("cannot read uploads");
    return found;
  };
  OrphanQueries queries{
      named,
      live,
      [&](const std::string& sha) { return upload_query("SELECT 1 FROM uploads WHERE sha256 = ?", sha); },
      [&](const std::string& id) {
        return upload_query("SELECT 1 FROM uploads WHERE id = ? AND state = 'partial'", id);
      },
      [&](std::int64_t model_id) { return rowExists("SELECT 1 FROM models WHERE id = ?", model_id); },
      [&](std::int64_t print_id) { return rowExists("SELECT 1 FROM prints WHERE id = ?", print_id); }};
  PATINA_ASSIGN_OR_RETURN(int removed, sweepOrphans(blobs, scratch_dir, queries, grace_ms));
  PATINA_RETURN_IF_ERROR(tx.commit());
  return removed;
}

std::unique_ptr<JobChangeFeed> SqliteCatalog::jobChangeFeed() { return nullptr; }

std::string SqliteCatalog::describe() const { return "sqlite:" + file_.string(); }

// ---------------------------------------------------------------------------------------------
// tokens

StatusOr<Token> SqliteCatalog::ensureToken(const std::string& secret, Role role, const std::string& label,
                                           std::optional<std::int64_t> expires_ms) {
  if (secret.size() < 16) return protocol::invalidArgument("token must have at least 16 characters");
  std::lock_guard lock(mutex_);
  std::string hash = sha256Hex(secret);
  Statement s(db_, "INSERT INTO tokens (hash, role, label, created_ms, expires_ms) VALUES (?, ?, ?, ?, ?) "
                   "ON CONFLICT (hash) DO UPDATE SET role = excluded.role "
                   "RETURNING " +
                       std::string(kTokenColumns));
  s.bind(1, hash).bind(2, roleName(role)).bind(3, label).bind(4, nowMs()).bind(5, expires_ms);
  if (!s.step()) return s.error("cannot store token");
  return readRow<Token>(s);
}

StatusOr<Token> SqliteCatalog::authenticate(const std::string& secret) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kTokenColumns + " FROM tokens WHERE hash = ?");
  s.bind(1, sha256Hex(secret));
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read tokens");
    return protocol::notFound("unknown token");
  }
  return readRow<Token>(s);
}

StatusOr<std::vector<Token>> SqliteCatalog::listTokens() {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kTokenColumns + " FROM tokens ORDER BY id");
  return allRows<Token>(s, "cannot list tokens");
}

StatusOr<Token> SqliteCatalog::revokeToken(std::int64_t id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE tokens SET revoked_ms = coalesce(revoked_ms, ?) WHERE id = ? RETURNING " +
                       std::string(kTokenColumns));
  s.bind(1, nowMs()).bind(2, id);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot revoke token");
    return protocol::notFound("token " + std::to_string(id) + " not found");
  }
  return readRow<Token>(s);
}

Status SqliteCatalog::touchToken(std::int64_t id, std::int64_t at_ms) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "UPDATE tokens SET last_used_ms = max(coalesce(last_used_ms, 0), ?) WHERE id = ?");
  s.bind(1, at_ms).bind(2, id);
  s.step();
  if (s.failed()) return s.error("cannot record token use");
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// sign-in sessions

StatusOr<Session> SqliteCatalog::insertSession(const std::string& secret_sha256, const std::string& csrf_sha256,
                                               std::int64_t token_id, std::int64_t expires_ms) {
  std::lock_guard lock(mutex_);
  const std::int64_t now = nowMs();
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  Statement prune(db_, "DELETE FROM sessions WHERE expires_ms <= ?");
  prune.bind(1, now);
  prune.step();
  if (prune.failed()) return prune.error("cannot remove ended sessions");
  Statement s(db_, "INSERT INTO sessions (hash, token_id, csrf_sha256, created_ms, expires_ms) "
                   "SELECT ?, id, ?, ?, ? FROM tokens WHERE id = ? RETURNING " +
                       std::string(kSessionColumns));
  s.bind(1, secret_sha256).bind(2, csrf_sha256).bind(3, now).bind(4, expires_ms).bind(5, token_id);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot store session");
    return protocol::notFound("token " + std::to_string(token_id) + " not found");
  }
  Session session = readRow<Session>(s);
  s.reset();
  PATINA_RETURN_IF_ERROR(tx.commit());
  return session;
}

StatusOr<std::pair<Session, Token>> SqliteCatalog::sessionBySecret(const std::string& secret) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kSessionColumns + " FROM sessions WHERE hash = ? AND expires_ms > ?");
  s.bind(1, sha256Hex(secret)).bind(2, nowMs());
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read sessions");
    return protocol::notFound("unknown session");
  }
  Session session = readRow<Session>(s);
  Statement t(db_, std::string("SELECT ") + kTokenColumns + " FROM tokens WHERE id = ?");
  t.bind(1, session.token_id);
  if (!t.step()) {
    if (t.failed()) return t.error("cannot read tokens");
    return protocol::notFound("unknown session");
  }
  return std::make_pair(session, readRow<Token>(t));
}

Status SqliteCatalog::endSession(const std::string& secret) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM sessions WHERE hash = ?");
  s.bind(1, sha256Hex(secret));
  s.step();
  if (s.failed()) return s.error("cannot end session");
  return Status::ok();
}

// ---------------------------------------------------------------------------------------------
// audit log

StatusOr<AuditEntry> SqliteCatalog::recordAudit(const AuditEntry& entry) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "INSERT INTO audit (at_ms, token_id, token_label, method, route, target, status, client) "
                   "VALUES (?, ?, ?, ?, ?, ?, ?, ?) RETURNING " +
                       std::string(kAuditColumns));
  s.bind(1, entry.at_ms != 0 ? entry.at_ms : nowMs())
      .bind(2, entry.token_id)
      .bind(3, entry.token_label)
      .bind(4, entry.method)
      .bind(5, entry.route)
      .bind(6, entry.target)
      .bind(7, static_cast<std::int64_t>(entry.status))
      .bind(8, entry.client);
  if (!s.step()) return s.error("cannot record audit entry");
  return readRow<AuditEntry>(s);
}

StatusOr<std::vector<AuditEntry>> SqliteCatalog::listAudit(int limit, std::optional<std::int64_t> before_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kAuditColumns + " FROM audit WHERE id < ? ORDER BY id DESC LIMIT ?");
  s.bind(1, before_id.value_or(std::numeric_limits<std::int64_t>::max())).bind(2, static_cast<std::int64_t>(limit));
  return allRows<AuditEntry>(s, "cannot read audit log");
}

// ---------------------------------------------------------------------------------------------
// hot spots

StatusOr<std::vector<Hotspot>> SqliteCatalog::listHotspots(std::int64_t model_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kHotspotColumns + " FROM hotspots WHERE model_id = ? ORDER BY ordinal, id");
  s.bind(1, model_id);
  return allRows<Hotspot>(s, "cannot list hotspots");
}

StatusOr<Hotspot> SqliteCatalog::hotspot(std::int64_t model_id, std::int64_t id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kHotspotColumns + " FROM hotspots WHERE model_id = ? AND id = ?");
  s.bind(1, model_id).bind(2, id);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read hotspot");
    return protocol::notFound("hotspot " + std::to_string(id) + " not found");
  }
  return readRow<Hotspot>(s);
}

StatusOr<Hotspot> SqliteCatalog::createHotspot(const Hotspot& h) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("INSERT INTO hotspots (model_id, ordinal, px, py, pz, nx, ny, nz, title, "
                               "body, kind, target, revision, updated_ms) "
                               "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 1, ?) RETURNING ") +
                       kHotspotColumns);
  s.bind(1, h.model_id).bind(2, h.ordinal);
  s.bind(3, h.position[0]).bind(4, h.position[1]).bind(5, h.position[2]);
  s.bind(6, h.normal[0]).bind(7, h.normal[1]).bind(8, h.normal[2]);
  s.bind(9, h.title).bind(10, h.body).bind(11, h.kind).bind(12, h.target).bind(13, nowMs());
  if (!s.step()) return s.error("cannot create hotspot");
  return readRow<Hotspot>(s);
}

StatusOr<Hotspot> SqliteCatalog::updateHotspot(const Hotspot& h, std::optional<std::int64_t> expected_revision) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("UPDATE hotspots SET ordinal = ?, px = ?, py = ?, pz = ?, nx = ?, ny = ?, "
                               "nz = ?, title = ?, body = ?, kind = ?, target = ?, revision = revision + 1, "
                               "updated_ms = ? WHERE model_id = ? AND id = ? AND (? IS NULL OR revision = ?) "
                               "RETURNING ") +
                       kHotspotColumns);
  s.bind(1, h.ordinal).bind(2, h.position[0]).bind(3, h.position[1]).bind(4, h.position[2]);
  s.bind(5, h.normal[0]).bind(6, h.normal[1]).bind(7, h.normal[2]);
  s.bind(8, h.title).bind(9, h.body).bind(10, h.kind).bind(11, h.target).bind(12, nowMs());
  s.bind(13, h.model_id).bind(14, h.id);
  if (expected_revision) {
    s.bind(15, *expected_revision).bind(16, *expected_revision);
  } else {
    s.bindNull(15).bindNull(16);
  }
  if (s.step()) return readRow<Hotspot>(s);
  if (s.failed()) return s.error("cannot update hotspot");
  s.reset();
  Statement get(db_, "SELECT revision FROM hotspots WHERE model_id = ? AND id = ?");
  get.bind(1, h.model_id).bind(2, h.id);
  if (!get.step()) return protocol::notFound("hotspot " + std::to_string(h.id) + " not found");
  return protocol::failedPrecondition("hotspot " + std::to_string(h.id) + " changed (revision " +
                                      std::to_string(get.int64(0)) + ")");
}

Status SqliteCatalog::deleteHotspot(std::int64_t model_id, std::int64_t id,
                                    std::optional<std::int64_t> expected_revision) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "DELETE FROM hotspots WHERE model_id = ? AND id = ? AND (? IS NULL OR revision = ?)");
  s.bind(1, model_id).bind(2, id);
  if (expected_revision) {
    s.bind(3, *expected_revision).bind(4, *expected_revision);
  } else {
    s.bindNull(3).bindNull(4);
  }
  s.step();
  if (s.failed()) return s.error("cannot delete hotspot");
  if (sqlite3_changes(db_) == 1) return Status::ok();
  Statement get(db_, "SELECT revision FROM hotspots WHERE model_id = ? AND id = ?");
  get.bind(1, model_id).bind(2, id);
  if (!get.step()) return protocol::notFound("hotspot " + std::to_string(id) + " not found");
  return protocol::failedPrecondition("hotspot " + std::to_string(id) + " changed (revision " +
                                      std::to_string(get.int64(0)) + ")");
}

// ---------------------------------------------------------------------------------------------
// layouts

// ---------------------------------------------------------------------------------------------
// prints

StatusOr<Print> SqliteCatalog::createPrint(std::int64_t model_id, std::int64_t version_id,
                                           const std::string& request_json, const std::string& inputs_json) {
  std::lock_guard lock(mutex_);
  const std::int64_t now = nowMs();
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  Statement job(db_, "INSERT INTO jobs (model_id, state, inputs, created_ms, updated_ms) "
                     "VALUES (?, 'queued', ?, ?, ?) RETURNING id");
  job.bind(1, model_id).bind(2, inputs_json).bind(3, now).bind(4, now);
  if (!job.step()) return job.error("cannot enqueue print job");
  const std::int64_t job_id = job.int64(0);
  job.reset();
  Statement insert(db_, std::string("INSERT INTO prints (model_id, version_id, job_id, request, created_ms) "
                                    "VALUES (?, ?, ?, ?, ?) RETURNING ") +
                            kPrintColumns);
  insert.bind(1, model_id).bind(2, version_id).bind(3, job_id).bind(4, request_json).bind(5, now);
  if (!insert.step()) return insert.error("cannot insert print");
  Print print = readRow<Print>(insert);
  insert.reset();
  PATINA_RETURN_IF_ERROR(tx.commit());
  return print;
}

StatusOr<Print> SqliteCatalog::print(std::int64_t id) {
  std::lock_guard lock(mutex_);
  return rowById<Print>(db_, "prints", kPrintColumns, "print", id);
}

StatusOr<Print> SqliteCatalog::printOfJob(std::int64_t job_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kPrintColumns + " FROM prints WHERE job_id = ?");
  s.bind(1, job_id);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read print");
    return protocol::notFound("job " + std::to_string(job_id) + " is not a print");
  }
  return readRow<Print>(s);
}

Status SqliteCatalog::completePrint(std::int64_t job_id, const std::string& worker, const std::string& files_json,
                                    const std::string& stages_json) {
  std::lock_guard lock(mutex_);
  const std::int64_t now = nowMs();
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  Statement done(db_,
                 "UPDATE jobs SET state = 'done', stage = 'print', progress = 1, stages = ?, worker = '', "
                 "lease_until_ms = 0, error = '', updated_ms = ? WHERE id = ? AND state = 'running' AND worker = ?");
  done.bind(1, stages_json).bind(2, now).bind(3, job_id).bind(4, worker);
  done.step();
  if (done.failed()) return done.error("cannot finish print job");
  if (sqlite3_changes(db_) != 1) {
    return protocol::failedPrecondition("job " + std::to_string(job_id) + " is not leased by " + worker);
  }
  done.reset();
  Statement files(db_, "UPDATE prints SET files = ? WHERE job_id = ?");
  files.bind(1, files_json).bind(2, job_id);
  files.step();
  if (files.failed()) return files.error("cannot record print files");
  if (sqlite3_changes(db_) != 1) return protocol::notFound("job " + std::to_string(job_id) + " is not a print");
  files.reset();
  return tx.commit();
}

Status SqliteCatalog::completeJob(std::int64_t job_id, const std::string& worker, const std::string& stage,
                                  const std::string& stages_json) {
  std::lock_guard lock(mutex_);
  Statement done(db_,
                 "UPDATE jobs SET state = 'done', stage = ?, progress = 1, stages = ?, worker = '', "
                 "lease_until_ms = 0, error = '', updated_ms = ? WHERE id = ? AND state = 'running' AND worker = ?");
  done.bind(1, stage).bind(2, stages_json).bind(3, nowMs()).bind(4, job_id).bind(5, worker);
  done.step();
  if (done.failed()) return done.error("cannot finish job");
  if (sqlite3_changes(db_) != 1) {
    return protocol::failedPrecondition("job " + std::to_string(job_id) + " is not leased by " + worker);
  }
  return Status::ok();
}

StatusOr<Layout> SqliteCatalog::layout(std::int64_t model_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, std::string("SELECT ") + kLayoutColumns + " FROM layouts WHERE model_id = ?");
  s.bind(1, model_id);
  Layout l;
  if (s.step()) {
    l = readRow<Layout>(s);
  } else if (s.failed()) {
    return s.error("cannot read layout");
  }
  l.model_id = model_id;
  return l;
}

StatusOr<Layout> SqliteCatalog::putLayout(std::int64_t model_id, const std::string& document_json,
                                          std::optional<std::int64_t> expected_revision) {
  std::lock_guard lock(mutex_);
  Transaction tx(db_);
  PATINA_RETURN_IF_ERROR(tx.begin());
  std::int64_t stored = 0;
  {
    Statement get(db_, "SELECT revision FROM layouts WHERE model_id = ?");
    get.bind(1, model_id);
    if (get.step()) stored = get.int64(0);
    if (get.failed()) return get.error("cannot read layout");
  }
  if (expected_revision && *expected_revision != stored) {
    return protocol::failedPrecondition("layout of model " + std::to_string(model_id) + " changed (revision " +
                                        std::to_string(stored) + ")");
  }
  std::int64_t now = nowMs();
  Statement s(db_, "INSERT INTO layouts (model_id, document, revision, updated_ms) VALUES (?, ?, 1, ?) "
                   "ON CONFLICT (model_id) DO UPDATE SET document = excluded.document, "
                   "revision = layouts.revision + 1, updated_ms = excluded.updated_ms "
                   "RETURNING revision, updated_ms");
  s.bind(1, model_id).bind(2, document_json).bind(3, now);
  if (!s.step()) return s.error("cannot store layout");
  Layout l{model_id, document_json, s.int64(0), s.int64(1)};
  s.reset();
  PATINA_RETURN_IF_ERROR(tx.commit());
  return l;
}

}  // namespace patina::catalog
