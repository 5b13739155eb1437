// The catalog on real stores (catalog/include/patina/catalog/catalog.h): every test runs on a
// SQLite file and on a PostgreSQL 15 server started by the test binary (tests/support).
#include "patina/catalog/catalog.h"

#include <gtest/gtest.h>
#include <libpq-fe.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "patina/blobstore/blob_store.h"
#include "patina/catalog/postgres_catalog.h"
#include "patina/catalog/sqlite_catalog.h"
#include "postgres_fixture.h"

namespace fs = std::filesystem;
using patina::catalog::Catalog;
using patina::catalog::JobState;
using patina::catalog::Role;
using patina::protocol::StatusCode;

namespace {

// ---------------------------------------------------------------------------------------------
// SQLite helpers: the file's logical content and pragmas, read with the plain C API.

// Every row of every table, in a stable order: the logical content of the file.
std::string dumpSqlite(const fs::path& file) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  std::string out;
  std::vector<std::string> tables;
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "SELECT name, sql FROM sqlite_master ORDER BY name", -1, &s, nullptr);
  while (sqlite3_step(s) == SQLITE_ROW) {
    std::string name = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
    const unsigned char* sql = sqlite3_column_text(s, 1);
    out += name + ": " + (sql ? reinterpret_cast<const char*>(sql) : "") + "\n";
    if (sql && std::string(reinterpret_cast<const char*>(sql)).starts_with("CREATE TABLE")) tables.push_back(name);
  }
  sqlite3_finalize(s);
  for (const std::string& t : tables) {
    sqlite3_prepare_v2(db, ("SELECT * FROM \"" + t + "\" ORDER BY rowid").c_str(), -1, &s, nullptr);
    while (sqlite3_step(s) == SQLITE_ROW) {
      out += t + ":";
      for (int c = 0; c < sqlite3_column_count(s); ++c) {
        const unsigned char* v = sqlite3_column_text(s, c);
        out += " " + std::string(v ? reinterpret_cast<const char*>(v) : "NULL");
      }
      out += "\n";
    }
    sqlite3_finalize(s);
  }
  sqlite3_close_v2(db);
  return out;
}

std::string pragmaText(const fs::path& file, const char* pragma) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, pragma, -1, &s, nullptr);
  std::string out;
  if (sqlite3_step(s) == SQLITE_ROW) out = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  sqlite3_finalize(s);
  sqlite3_close_v2(db);
  return out;
}

// ---------------------------------------------------------------------------------------------
// PostgreSQL helpers over a plain libpq connection.

// Runs `sql` (no parameters: constant test SQL) and returns its rows, one line each.
std::string pgQuery(const std::string& url, const std::string& sql) {
  PGconn* conn = PQconnectdb(url.c_str());
  std::string out;
  PGresult* r = PQexec(conn, sql.c_str());
  if (PQresultStatus(r) != PGRES_TUPLES_OK && PQresultStatus(r) != PGRES_COMMAND_OK) {
    out = std::string("ERROR ") + PQresultErrorMessage(r);
  }
  for (int i = 0; i < PQntuples(r); ++i) {
    for (int c = 0; c < PQnfields(r); ++c) {
      out += (c ? " " : "") + std::string(PQgetisnull(r, i, c) ? "NULL" : PQgetvalue(r, i, c));
    }
    out += "\n";
  }
  PQclear(r);
  PQfinish(conn);
  return out;
}

// Every row of every table of the public schema, in a stable order.
std::string dumpPostgres(const std::string& url) {
  std::string tables = pgQuery(url, "SELECT table_name FROM information_schema.tables WHERE table_schema = 'public' "
                                    "ORDER BY table_name");
  std::string out = tables;
  std::istringstream lines(tables);
  for (std::string t; std::getline(lines, t);) {
    std::string rows = pgQuery(url, "SELECT * FROM \"" + t + "\" ORDER BY 1");
    std::istringstream row_lines(rows);
    for (std::string row; std::getline(row_lines, row);) out.append(t).append(": ").append(row).append("\n");
  }
  return out;
}

// One PostgreSQL server per test process, a database per test (tests/support/postgres_fixture.h).
using patina::testsupport::freshDatabase;
using patina::testsupport::sharedPostgres;

enum class Backend { kSqlite, kPostgres };

std::string backendName(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "sqlite" : "postgresql";
}

// Every test runs against both catalogs: a fresh SQLite file, or a fresh PostgreSQL database.
class CatalogTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::string safe;
    for (char c : test) safe += std::isalnum(static_cast<unsigned char>(c)) ? static_cast<char>(std::tolower(c)) : '_';
    dir_ = fs::temp_directory_path() / ("patina-catalog-" + std::to_string(::getpid()) + "-" + safe);
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    file_ = dir_ / "patina.sqlite";
    if (GetParam() == Backend::kSqlite) {
      url_ = "sqlite:" + file_.string();
    } else {
      url_ = freshDatabase("t");
      ASSERT_FALSE(url_.empty()) << "no PostgreSQL database: " << sharedPostgres().error();
    }
  }
  void TearDown() override { fs::remove_all(dir_); }

  bool onPostgres() const { return GetParam() == Backend::kPostgres; }

  std::unique_ptr<Catalog> openCatalog() {
    auto opened = patina::catalog::openCatalog(url_);
    EXPECT_TRUE(opened.isOk()) << opened.status().toString();
    return std::move(opened).value();
  }
  // Opens and migrates only up to `version`.
  patina::protocol::StatusOr<std::unique_ptr<Catalog>> openAtVersion(int version) {
    if (onPostgres()) {
      PATINA_ASSIGN_OR_RETURN(auto opened, patina::catalog::PostgresCatalog::openAtVersion(url_, version));
      return std::unique_ptr<Catalog>(std::move(opened));
    }
    PATINA_ASSIGN_OR_RETURN(auto opened, patina::catalog::SqliteCatalog::openAtVersion(file_, version));
    return std::unique_ptr<Catalog>(std::move(opened));
  }
  // Every row of the catalog: equal dumps mean equal logical content.
  std::string dump() { return onPostgres() ? dumpPostgres(url_) : dumpSqlite(file_); }
  // Drops every table (an empty store, like a deleted file).
  void wipe() {
    if (onPostgres()) {
      pgQuery(url_, "DROP SCHEMA public CASCADE; CREATE SCHEMA public;");
    } else {
      fs::remove(file_);
      fs::remove(fs::path(file_.string() + "-wal"));
      fs::remove(fs::path(file_.string() + "-shm"));
    }
  }

  fs::path dir_;
  fs::path file_;
  std::string url_;
};

INSTANTIATE_TEST_SUITE_P(Backends, CatalogTest, ::testing::Values(Backend::kSqlite, Backend::kPostgres), backendName);

}  // namespace

TEST_P(CatalogTest, opensEmptyStoreAtLatestSchema) {
  auto catalog = openCatalog();
  EXPECT_EQ(catalog->schemaVersion(), patina::catalog::kSchemaVersion);
  std::string dump = this->dump();
  if (onPostgres()) {
    EXPECT_EQ(pgQuery(url_, "SELECT version FROM schema_migrations ORDER BY version"), "1\n2\n3\n4\n5\n6\n");
    for (const char* table : {"models", "versions", "uploads", "jobs", "tokens", "hotspots", "layouts", "prints",
                              "audit", "deleted_models", "sessions"}) {
      EXPECT_NE(dump.find(std::string(table) + "\n"), std::string::npos) << table;
    }
  } else {
    EXPECT_EQ(pragmaText(file_, "PRAGMA user_version"), std::to_string(patina::catalog::kSchemaVersion));
    EXPECT_EQ(pragmaText(file_, "PRAGMA journal_mode"), "wal");
    for (const char* table :
         {"models", "versions", "uploads", "jobs", "tokens", "hotspots", "layouts", "prints", "deleted_models"}) {
      EXPECT_NE(dump.find(std::string(table) + ": CREATE TABLE"), std::string::npos) << table;
    }
  }
  EXPECT_EQ(catalog->describe(), url_);
}

TEST_P(CatalogTest, migratesForwardFromEveryOlderVersionKeepingRows) {
  for (int from = 1; from < patina::catalog::kSchemaVersion; ++from) {
    wipe();
    {
      auto old = openAtVersion(from);
      ASSERT_TRUE(old.isOk()) << old.status().toString();
      EXPECT_EQ(old.value()->schemaVersion(), from);
      ASSERT_TRUE(old.value()->createModel("igea", "{}", true).isOk());
    }
    auto catalog = openCatalog();
    EXPECT_EQ(catalog->schemaVersion(), patina::catalog::kSchemaVersion) << "from " << from;
    auto model = catalog->model(1);
    ASSERT_TRUE(model.isOk());
    EXPECT_EQ(model->name, "igea");
    patina::catalog::Hotspot h;
    h.model_id = 1;
    h.title = "nose";
    EXPECT_TRUE(catalog->createHotspot(h).isOk()) << "from " << from;
    // Opening again is a no-op.
    std::string before = dump();
    catalog.reset();
    catalog = openCatalog();
    EXPECT_EQ(dump(), before);
  }
}

TEST_P(CatalogTest, rejectsStoreFromNewerBuild) {
  std::string described;
  {
    auto catalog = openCatalog();
    described = catalog->describe();
  }
  if (onPostgres()) {
    pgQuery(url_, "INSERT INTO schema_migrations (version, applied_ms) VALUES (99, 0)");
  } else {
    sqlite3* db = nullptr;
    sqlite3_open(file_.c_str(), &db);
    sqlite3_exec(db, "PRAGMA user_version = 99", nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  auto opened = patina::catalog::openCatalog(url_);
  ASSERT_FALSE(opened.isOk());
  EXPECT_EQ(opened.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(opened.status().message(), "catalog: " + (onPostgres() ? described : file_.string()) +
                                           " has schema version 99, newer than this build's " +
                                           std::to_string(patina::catalog::kSchemaVersion));
}

TEST_P(CatalogTest, enforcesForeignKeys) {
  auto catalog = openCatalog();
  patina::catalog::Hotspot h;
  h.model_id = 42;
  h.title = "orphan";
  auto created = catalog->createHotspot(h);
  ASSERT_FALSE(created.isOk());
  EXPECT_EQ(created.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(created.status().message(), "catalog: cannot create hotspot: FOREIGN KEY constraint failed");
  auto job = catalog->enqueueJob(42, "{}");
  ASSERT_FALSE(job.isOk());
  EXPECT_EQ(job.status().message(), "catalog: cannot enqueue job: FOREIGN KEY constraint failed");
}

TEST_P(CatalogTest, failedPublishLeavesFileUnchanged) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("igea", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  auto claimed = catalog->claimJob("w1", 60000);
  ASSERT_TRUE(claimed.isOk() && claimed->has_value());
  std::string before = dump();
  // The staged file does not exist: the move into DATA/models fails before any transaction.
  auto published = publishStagedVersion(*catalog, 1, "w1", dir_, dir_ / "missing.job1.tmp", "[]");
  ASSERT_FALSE(published.isOk());
  EXPECT_EQ(published.status().code(), StatusCode::kIoError);
  EXPECT_EQ(dump(), before);
  // Another worker cannot publish it either.
  std::ofstream(dir_ / "staged.job1.tmp") << "model";
  auto stolen = publishStagedVersion(*catalog, 1, "w2", dir_, dir_ / "staged.job1.tmp", "[]");
  ASSERT_FALSE(stolen.isOk());
  EXPECT_EQ(stolen.status().message(), "job 1 is not leased by w2");
  EXPECT_EQ(dump(), before);
  EXPECT_TRUE(fs::exists(dir_ / "staged.job1.tmp"));
  // The lease holder can.
  auto ok = publishStagedVersion(*catalog, 1, "w1", dir_, dir_ / "staged.job1.tmp", "[{\"name\":\"ingest\"}]");
  ASSERT_TRUE(ok.isOk()) << ok.status().toString();
  EXPECT_EQ(ok->number, 1);
  EXPECT_EQ(ok->path, "models/1/1.sqlite");
  EXPECT_TRUE(fs::exists(dir_ / "models/1/1.sqlite"));
  EXPECT_FALSE(fs::exists(dir_ / "staged.job1.tmp"));
  EXPECT_EQ(catalog->model(1)->current_version, ok->id);
  auto job = catalog->job(1);
  EXPECT_EQ(job->state, JobState::kDone);
  EXPECT_EQ(job->version_id, ok->id);
  EXPECT_EQ(job->stages_json, "[{\"name\":\"ingest\"}]");
}

// Issue 13: the catalog moves no file. A version outside DATA/models/<model>/ is refused naming
// where it is (publishStagedVersion moves it there first, outside the transaction); nothing
// changes, the file stays.
TEST_P(CatalogTest, publishVersionMovesNoFileAndRefusesOneOutOfPlace) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  std::ofstream(dir_ / "staged.tmp") << "model";
  const std::string before = dump();
  auto published = catalog->publishVersion(1, "w", dir_, dir_ / "staged.tmp", "[]");
  ASSERT_FALSE(published.isOk());
  EXPECT_EQ(published.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(published.status().message(), "catalog: a version is published in place, under " +
                                              (dir_ / "models/1").lexically_normal().string() +
                                              "/<number> (through the blob store, or publishStagedVersion), not at " +
                                              (dir_ / "staged.tmp").lexically_normal().string());
  EXPECT_EQ(dump(), before);
  EXPECT_TRUE(fs::exists(dir_ / "staged.tmp"));
  EXPECT_FALSE(fs::exists(dir_ / "models/1"));
  // In place as a patina-model/1 file: rows only, under its own name.
  fs::create_directories(dir_ / "models/1");
  std::ofstream(dir_ / "models/1/1.sqlite") << "model";
  auto in_place = catalog->publishVersion(1, "w", dir_, dir_ / "models/1/1.sqlite", "[]");
  ASSERT_TRUE(in_place.isOk()) << in_place.status().message();
  EXPECT_EQ(in_place->number, 1);
  EXPECT_EQ(in_place->path, "models/1/1.sqlite");
}

// publishStagedVersion never replaces what a number already holds (an unswept orphan): it takes
// the next free number.
TEST_P(CatalogTest, publishStagedVersionSkipsANumberAnOrphanHolds) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "models/1");
  std::ofstream(dir_ / "models/1/1.sqlite") << "orphan";
  std::ofstream(dir_ / "staged.tmp") << "model";
  auto v = publishStagedVersion(*catalog, 1, "w", dir_, dir_ / "staged.tmp", "[]");
  ASSERT_TRUE(v.isOk()) << v.status().message();
  EXPECT_EQ(v->number, 2);
  EXPECT_EQ(v->path, "models/1/2.sqlite");
  std::ifstream orphan(dir_ / "models/1/1.sqlite");
  std::string text;
  orphan >> text;
  EXPECT_EQ(text, "orphan") << "the orphan is not replaced";
}

TEST_P(CatalogTest, twoProcessesWritingAtOnceLoseNoRows) {
  {
    auto catalog = openCatalog();
    ASSERT_TRUE(catalog->createModel("shared", "{}", true).isOk());
  }
  constexpr int kPerProcess = 150;
  pid_t children[2];
  for (int p = 0; p < 2; ++p) {
    pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      auto catalog = patina::catalog::openCatalog(url_);
      if (!catalog.isOk()) ::_exit(10);
      for (int i = 0; i < kPerProcess; ++i) {
        if (!catalog.value()->enqueueJob(1, "{\"writer\":" + std::to_string(p) + "}").isOk()) ::_exit(11);
        patina::catalog::Hotspot h;
        h.model_id = 1;
        h.title = "p" + std::to_string(p) + "-" + std::to_string(i);
        if (!catalog.value()->createHotspot(h).isOk()) ::_exit(12);
      }
      ::_exit(0);
    }
    children[p] = pid;
  }
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
  auto catalog = openCatalog();
  EXPECT_EQ(catalog->listJobs(1)->size(), 2u * kPerProcess);
  auto hotspots = catalog->listHotspots(1);
  ASSERT_TRUE(hotspots.isOk());
  std::set<std::string> titles;
  for (const auto& h : *hotspots) titles.insert(h.title);
  EXPECT_EQ(titles.size(), 2u * kPerProcess);
}

TEST_P(CatalogTest, twoProcessesClaimingNeverShareAJob) {
  {
    auto catalog = openCatalog();
    ASSERT_TRUE(catalog->createModel("queue", "{}", true).isOk());
    for (int i = 0; i < 60; ++i) ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  }
  pid_t children[2];
  for (int p = 0; p < 2; ++p) {
    pid_t pid = ::fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      auto catalog = patina::catalog::openCatalog(url_);
      if (!catalog.isOk()) ::_exit(10);
      std::string worker = "w" + std::to_string(p);
      for (;;) {
        auto job = catalog.value()->claimJob(worker, 60000);
        if (!job.isOk()) ::_exit(11);
        if (!job->has_value()) break;
        auto st = catalog.value()->heartbeat((*job)->id, worker, 60000, "ingest", 0.5, "[]");
        if (!st.isOk()) ::_exit(12);
        if (!catalog.value()->failJob((*job)->id, worker, "done by " + worker, false).isOk()) ::_exit(13);
      }
      ::_exit(0);
    }
    children[p] = pid;
  }
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    EXPECT_EQ(WEXITSTATUS(status), 0);
  }
  auto catalog = openCatalog();
  auto jobs = catalog->listJobs(1);
  ASSERT_EQ(jobs->size(), 60u);
  for (const auto& j : *jobs) {
    EXPECT_EQ(j.state, JobState::kFailed);
    EXPECT_EQ(j.attempts, 1) << "job " << j.id << " was claimed twice";
  }
}

// A model's state reads only its newest jobs (server/src/route_helpers.cpp modelState): newest
// first, at most `limit`, another model's never.
TEST_P(CatalogTest, listRecentJobsGivesTheNewestFirstUpToTheLimit) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->createModel("other", "{}", true).isOk());
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 5; ++i) {
    ids.push_back(catalog->enqueueJob(1, "{}")->id);
    ASSERT_TRUE(catalog->enqueueJob(2, "{}").isOk());
  }
  auto recent = catalog->listRecentJobs(1, 3);
  ASSERT_TRUE(recent.isOk()) << recent.status().toString();
  ASSERT_EQ(recent->size(), 3u);
  EXPECT_EQ((*recent)[0].id, ids[4]);
  EXPECT_EQ((*recent)[1].id, ids[3]);
  EXPECT_EQ((*recent)[2].id, ids[2]);
  EXPECT_EQ(catalog->listRecentJobs(1, 10)->size(), 5u);
  EXPECT_TRUE(catalog->listRecentJobs(3, 10)->empty());
}

TEST_P(CatalogTest, expiredLeaseIsRetriedThenFailsAfterMaxAttempts) {
  auto catalog = openCatalog();
  std::int64_t now = 1'000'000;
  catalog->setClock([&] { return now; });
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}", 2).isOk());
  auto first = catalog->claimJob("w1", 1000);
  ASSERT_TRUE(first->has_value());
  EXPECT_EQ((*first)->attempts, 1);
  EXPECT_EQ((*first)->lease_until_ms, now + 1000);
  // Lease alive: nobody else can claim it.
  now += 500;
  EXPECT_FALSE(catalog->claimJob("w2", 1000)->has_value());
  ASSERT_TRUE(catalog->heartbeat(1, "w1", 1000, "buildHierarchy", 0.25, "[]").isOk());
  now += 900;  // still inside the renewed lease
  EXPECT_FALSE(catalog->claimJob("w2", 1000)->has_value());
  now += 200;  // w1 is dead: lease expired
  auto second = catalog->claimJob("w2", 1000);
  ASSERT_TRUE(second->has_value());
  EXPECT_EQ((*second)->attempts, 2);
  EXPECT_EQ((*second)->worker, "w2");
  EXPECT_EQ((*second)->error, "worker lease expired");
  // The dead worker's late heartbeat is refused.
  auto late = catalog->heartbeat(1, "w1", 1000, "x", 0.5, "[]");
  EXPECT_EQ(late.message(), "job 1 is not leased by w1");
  now += 5000;  // w2 dies too: attempts used up
  EXPECT_FALSE(catalog->claimJob("w3", 1000)->has_value());
  auto job = catalog->job(1);
  EXPECT_EQ(job->state, JobState::kFailed);
  EXPECT_EQ(job->error, "worker lease expired (after 2 attempts)");
}

TEST_P(CatalogTest, failJobRetriesOnlyRetryableErrors) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 1000)->has_value());
  ASSERT_TRUE(catalog->failJob(1, "w", "disk full", true).isOk());
  EXPECT_EQ(catalog->job(1)->state, JobState::kQueued);
  EXPECT_EQ(catalog->job(1)->error, "disk full");
  auto again = catalog->claimJob("w", 1000);
  EXPECT_EQ((*again)->id, 1);
  ASSERT_TRUE(catalog->failJob(1, "w", "igea.ply: vertex 3: coordinate is NaN", false).isOk());
  EXPECT_EQ(catalog->job(1)->state, JobState::kFailed);
  EXPECT_EQ(catalog->job(1)->error, "igea.ply: vertex 3: coordinate is NaN");
}

TEST_P(CatalogTest, requeueJobGivesBackTheAttemptOfAStoppedWorker) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  auto job = catalog->enqueueJob(1, "{}", 1);
  ASSERT_TRUE(job.isOk());
  // A job with a single attempt is stopped three times and still runs to the end.
  for (int stop = 0; stop < 3; ++stop) {
    auto claimed = catalog->claimJob("w", 1000);
    ASSERT_TRUE(claimed.isOk() && claimed->has_value());
    EXPECT_EQ((*claimed)->attempts, 1);
    EXPECT_EQ(catalog->requeueJob(job->id, "other", "worker stopped").message(), "job 1 is not leased by other");
    ASSERT_TRUE(catalog->requeueJob(job->id, "w", "worker stopped before the bake finished").isOk());
    auto requeued = catalog->job(job->id);
    EXPECT_EQ(requeued->state, JobState::kQueued);
    EXPECT_EQ(requeued->attempts, 0);
    EXPECT_EQ(requeued->worker, "");
    EXPECT_EQ(requeued->error, "worker stopped before the bake finished");
  }
  EXPECT_EQ(catalog->requeueJob(job->id, "w", "again").message(), "job 1 is not leased by w");
  auto last = catalog->claimJob("w", 1000);
  ASSERT_TRUE(last.isOk() && last->has_value());
  ASSERT_TRUE(catalog->failJob(job->id, "w", "disk full", true).isOk());
  EXPECT_EQ(catalog->job(job->id)->state, JobState::kFailed) << "a real failure still uses the attempt";
}

TEST_P(CatalogTest, cancelStopsHeartbeatsAndIsFinal) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  ASSERT_TRUE(catalog->cancelJob(1).isOk());
  EXPECT_EQ(catalog->heartbeat(1, "w", 60000, "ingest", 0.1, "[]").message(), "job 1 is cancelled");
  EXPECT_EQ(catalog->cancelJob(1).message(), "job 1 is already cancelled");
  EXPECT_EQ(catalog->cancelJob(9).message(), "job 9 not found");
  EXPECT_FALSE(catalog->claimJob("w", 60000)->has_value());
}

TEST_P(CatalogTest, tokensAreStoredHashedAndAuthenticate) {
  auto catalog = openCatalog();
  auto created = catalog->createToken(Role::kStaff, "archive desk");
  ASSERT_TRUE(created.isOk());
  const std::string& secret = created->first;
  EXPECT_EQ(dump().find(secret), std::string::npos) << "secret stored in clear";
  EXPECT_NE(dump().find(patina::catalog::sha256Hex(secret)), std::string::npos);
  auto token = catalog->authenticate(secret);
  ASSERT_TRUE(token.isOk());
  EXPECT_EQ(token->role, Role::kStaff);
  EXPECT_EQ(token->label, "archive desk");
  EXPECT_EQ(catalog->authenticate(secret + "x").status().message(), "unknown token");
  EXPECT_EQ(catalog->ensureToken("short", Role::kAdmin, "").status().message(),
            "token must have at least 16 characters");
}

TEST_P(CatalogTest, sessionsAreStoredHashedBelongToTheirTokenAndEnd) {
  auto catalog = openCatalog();
  std::int64_t now = 1'000'000;
  catalog->setClock([&] { return now; });
  auto token = catalog->createToken(Role::kStaff, "desk");
  ASSERT_TRUE(token.isOk());
  auto created = catalog->createSession(token->second.id, now + 5000);
  ASSERT_TRUE(created.isOk()) << created.status().toString();
  EXPECT_EQ(created->secret.size(), 64u);
  EXPECT_EQ(created->csrf.size(), 48u);
  EXPECT_EQ(created->session.csrf_sha256, patina::catalog::sha256Hex(created->csrf));
  EXPECT_EQ(created->session.expires_ms, now + 5000);
  std::string dump = this->dump();
  EXPECT_EQ(dump.find(created->secret), std::string::npos) << "only hashes are stored";
  EXPECT_EQ(dump.find(created->csrf), std::string::npos) << "only hashes are stored";
  auto found = catalog->sessionBySecret(created->secret);
  ASSERT_TRUE(found.isOk()) << found.status().toString();
  EXPECT_EQ(found->first.id, created->session.id);
  EXPECT_EQ(found->second.label, "desk");
  EXPECT_EQ(catalog->sessionBySecret(created->secret + "x").status().message(), "unknown session");
  // Revoking the token shows in the session's token (the server refuses it then).
  ASSERT_TRUE(catalog->revokeToken(token->second.id).isOk());
  EXPECT_EQ(catalog->sessionBySecret(created->secret)->second.refusalAt(now), "token revoked");
  // Logout ends it; ending an unknown session is no error.
  ASSERT_TRUE(catalog->endSession(created->secret).isOk());
  EXPECT_EQ(catalog->sessionBySecret(created->secret).status().message(), "unknown session");
  EXPECT_TRUE(catalog->endSession("nothing").isOk());
  // A session ends at its expiry; a session of no token is refused.
  auto other = catalog->createToken(Role::kViewer, "visitor");
  auto brief = catalog->createSession(other->second.id, now + 100);
  ASSERT_TRUE(brief.isOk());
  now += 100;
  EXPECT_EQ(catalog->sessionBySecret(brief->secret).status().message(), "unknown session");
  EXPECT_EQ(catalog->createSession(424242, now + 1000).status().message(), "token 424242 not found");
}

TEST_P(CatalogTest, namesWithSqlMetacharactersAreStoredVerbatim) {
  auto catalog = openCatalog();
  std::string evil = "x'); DROP TABLE models; --";
  auto model = catalog->createModel(evil, "{}", true);
  ASSERT_TRUE(model.isOk());
  EXPECT_EQ(catalog->model(model->id)->name, evil);
  EXPECT_EQ(catalog->listModels()->size(), 1u);
}

TEST_P(CatalogTest, hotspotUpdatesNeedTheCurrentRevision) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  patina::catalog::Hotspot h;
  h.model_id = 1;
  h.title = "eye";
  auto created = catalog->createHotspot(h);
  ASSERT_TRUE(created.isOk());
  EXPECT_EQ(created->revision, 1);
  patina::catalog::Hotspot edit = *created;
  edit.title = "left eye";
  auto first = catalog->updateHotspot(edit, 1);
  ASSERT_TRUE(first.isOk());
  EXPECT_EQ(first->revision, 2);
  edit.title = "right eye";
  auto stale = catalog->updateHotspot(edit, 1);
  ASSERT_FALSE(stale.isOk());
  EXPECT_EQ(stale.status().message(), "hotspot 1 changed (revision 2)");
  EXPECT_EQ(catalog->hotspot(1, 1)->title, "left eye");
  EXPECT_EQ(catalog->deleteHotspot(1, 1, 1).message(), "hotspot 1 changed (revision 2)");
  EXPECT_TRUE(catalog->deleteHotspot(1, 1, 2).isOk());
  EXPECT_EQ(catalog->hotspot(1, 1).status().message(), "hotspot 1 not found");
}

TEST_P(CatalogTest, layoutRevisionsGuardAgainstLostUpdates) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  EXPECT_EQ(catalog->layout(1)->revision, 0);
  auto first = catalog->putLayout(1, "{\"panels\":[]}", 0);
  ASSERT_TRUE(first.isOk());
  EXPECT_EQ(first->revision, 1);
  auto stale = catalog->putLayout(1, "{\"panels\":[1]}", 0);
  EXPECT_EQ(stale.status().message(), "layout of model 1 changed (revision 1)");
  EXPECT_EQ(catalog->putLayout(1, "{\"panels\":[2]}", 1)->revision, 2);
  EXPECT_EQ(catalog->layout(1)->document_json, "{\"panels\":[2]}");
}

// Issue 19 item 3: PATCH /api/models/{id}'s catalog side.
TEST_P(CatalogTest, updateModelRenamesAndChangesVisibilityKeepingWhatItIsNotGiven) {
  auto catalog = openCatalog();
  auto model = catalog->createModel("Minerva", "{}", true);
  ASSERT_TRUE(model.isOk());
  auto renamed = catalog->updateModel(model->id, {.name = "Minerva (Arezzo)", .is_public = std::nullopt});
  ASSERT_TRUE(renamed.isOk()) << renamed.status().toString();
  EXPECT_EQ(renamed->name, "Minerva (Arezzo)");
  EXPECT_TRUE(renamed->is_public);
  auto hidden = catalog->updateModel(model->id, {.name = std::nullopt, .is_public = false});
  ASSERT_TRUE(hidden.isOk());
  EXPECT_EQ(hidden->name, "Minerva (Arezzo)");
  EXPECT_FALSE(hidden->is_public);
  EXPECT_FALSE(catalog->model(model->id)->is_public);
  EXPECT_EQ(catalog->updateModel(999, {.name = "x", .is_public = std::nullopt}).status().message(),
            "model 999 not found");
}

// Issue 19 item 3: DELETE /api/models/{id}'s catalog side: every row of the model in one
// transaction, the uploads only it names, and its id never given again.
TEST_P(CatalogTest, deleteModelRemovesItsRowsAndTheUploadsOnlyItNamesAndNeverReusesItsId) {
  auto catalog = openCatalog();
  const std::string shared(64, 'a'), own(64, 'b'), in_flight(64, 'c');
  auto keep = catalog->createModel("keep", "{}", true);
  auto gone = catalog->createModel("gone", "{}", false);
  ASSERT_TRUE(keep.isOk() && gone.isOk());
  ASSERT_TRUE(catalog->recordCompleteUpload(shared, 4, "shared.ply").isOk());
  ASSERT_TRUE(catalog->recordCompleteUpload(own, 4, "own.ply").isOk());
  ASSERT_TRUE(catalog->setModelInputs(keep->id, R"({"mesh":{"sha256":")" + shared + R"("}})").isOk());
  ASSERT_TRUE(catalog->setModelInputs(gone->id, R"({"mesh":{"sha256":")" + own + R"("}})").isOk());
  // An older job of the doomed model named the shared upload, a hot spot and a layout are its.
  auto job = catalog->enqueueJob(gone->id, R"({"mesh":{"sha256":")" + shared + R"("}})");
  ASSERT_TRUE(job.isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "models" / std::to_string(gone->id) / "1");
  ASSERT_TRUE(
      catalog->publishVersion(job->id, "w", dir_, dir_ / "models" / std::to_string(gone->id) / "1", "[]").isOk());
  auto version = catalog->listVersions(gone->id)->at(0);
  ASSERT_TRUE(catalog->createPrint(gone->id, version.id, "{}", R"({"print":{}})").isOk());
  patina::catalog::Hotspot spot;
  spot.model_id = gone->id;
  spot.title = "nose";
  ASSERT_TRUE(catalog->createHotspot(spot).isOk());
  ASSERT_TRUE(catalog->putLayout(gone->id, "{}", std::nullopt).isOk());
  // Another upload of the doomed model's bytes, recorded after its last update: on its way into
  // some other model, so its row stays.
  catalog->setClock([] { return std::int64_t(4102444800000); });  // 2100-01-01
  ASSERT_TRUE(catalog->recordCompleteUpload(own, 4, "again.ply").isOk());
  ASSERT_TRUE(catalog->recordCompleteUpload(in_flight, 4, "unrelated.ply").isOk());

  auto deleted = catalog->deleteModel(gone->id);
  ASSERT_TRUE(deleted.isOk()) << deleted.status().toString();
  EXPECT_EQ(deleted->model.name, "gone");
  EXPECT_EQ(deleted->version_paths, std::vector<std::string>{"models/" + std::to_string(gone->id) + "/1"});
  EXPECT_EQ(deleted->print_ids.size(), 1u);
  EXPECT_TRUE(deleted->freed_uploads.empty()) << "the later row of the same bytes keeps them";
  EXPECT_EQ(catalog->model(gone->id).status().code(), patina::protocol::StatusCode::kNotFound);
  EXPECT_TRUE(catalog->listVersions(gone->id)->empty());
  EXPECT_TRUE(catalog->listJobs(gone->id)->empty());
  EXPECT_TRUE(catalog->listHotspots(gone->id)->empty());
  EXPECT_EQ(catalog->layout(gone->id)->revision, 0);
  EXPECT_EQ(catalog->print(deleted->print_ids[0]).status().code(), patina::protocol::StatusCode::kNotFound);
  EXPECT_TRUE(catalog->model(keep->id).isOk());
  EXPECT_EQ(catalog->deleteModel(gone->id).status().message(), "model " + std::to_string(gone->id) + " not found");

  // Deleting the kept model frees the shared upload (no one else names it now).
  auto second = catalog->deleteModel(keep->id);
  ASSERT_TRUE(second.isOk());
  EXPECT_EQ(second->freed_uploads, std::vector<std::string>{shared});
  // The highest id was deleted; the next model still gets a new one.
  auto next = catalog->createModel("next", "{}", true);
  ASSERT_TRUE(next.isOk());
  EXPECT_GT(next->id, gone->id);
  EXPECT_GT(next->id, keep->id);
}

TEST(ContentHashes, areTheQuoted64HexStringsOfAnInputsText) {
  const std::string a(64, 'a'), b = std::string(63, '0') + "f";
  EXPECT_EQ(patina::catalog::contentHashesIn(R"({"mesh":{"sha256":")" + a + R"("},"photos":{"p.jpg":")" + b +
                                             R"(","q.jpg":")" + a + R"("}})"),
            (std::vector<std::string>{b, a}));
  EXPECT_TRUE(patina::catalog::contentHashesIn(R"({"x":")" + std::string(64, 'A') + R"("})").empty());
  EXPECT_TRUE(patina::catalog::contentHashesIn(R"({"x":")" + std::string(65, 'a') + R"("})").empty());
  EXPECT_TRUE(patina::catalog::contentHashesIn("").empty());
}

TEST_P(CatalogTest, resumableUploadOffsetsMoveOnlyFromTheStoredOffset) {
  auto catalog = openCatalog();
  auto upload = catalog->createUpload(100, "igea.ply", "{}");
  ASSERT_TRUE(upload.isOk());
  EXPECT_EQ(upload->id.size(), 32u);
  ASSERT_TRUE(catalog->advanceUpload(upload->id, 0, 40).isOk());
  EXPECT_EQ(catalog->advanceUpload(upload->id, 0, 80).message(), "upload " + upload->id + " is at offset 40, not 0");
  EXPECT_FALSE(catalog->advanceUpload(upload->id, 40, 101).isOk()) << "past the declared length";
  EXPECT_EQ(catalog->completeUpload(upload->id, std::string(64, 'a')).message(),
            "upload " + upload->id + " is not a finished partial upload");
  ASSERT_TRUE(catalog->advanceUpload(upload->id, 40, 100).isOk());
  ASSERT_TRUE(catalog->completeUpload(upload->id, std::string(64, 'a')).isOk());
  EXPECT_EQ(catalog->upload(upload->id)->state, "complete");
  EXPECT_EQ(catalog->upload("nope").status().message(), "upload nope not found");
}

// docs/blob_store.md: the worker writes DATA/models/<model>/<n>/ first; publishVersion then only
// writes rows, numbers the version n (skipping what an orphan holds) and refuses an n already
// passed.
TEST_P(CatalogTest, publishingAFolderAlreadyInPlaceWritesRowsOnlyUnderItsNumber) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "models/1/2");
  std::ofstream(dir_ / "models/1/2/index.json") << "{}";
  auto second = catalog->publishVersion(1, "w", dir_, dir_ / "models/1/2", "[]");
  ASSERT_TRUE(second.isOk()) << second.status().message();
  EXPECT_EQ(second->number, 2);
  EXPECT_EQ(second->path, "models/1/2");
  EXPECT_TRUE(fs::exists(dir_ / "models/1/2/index.json"));
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "models/1/1");
  auto stale = catalog->publishVersion(2, "w", dir_, dir_ / "models/1/1", "[]");
  EXPECT_EQ(stale.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(stale.status().message(), "catalog: version 3 is the next version of model 1, not 1");
  EXPECT_EQ(catalog->listVersions(1)->size(), 1u);
  EXPECT_TRUE(fs::exists(dir_ / "models/1/1")) << "nothing is moved or removed";
}

// Technical prints (issue 14): the print and its job in one transaction, claimed like any job,
// finished by the worker holding the lease with the files recorded and no version published.
TEST_P(CatalogTest, aPrintIsQueuedWithItsJobAndCompletedByTheLeaseHolder) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "models/1/1");
  auto version = catalog->publishVersion(1, "w", dir_, dir_ / "models/1/1", "[]");
  ASSERT_TRUE(version.isOk()) << version.status().message();
  auto print = catalog->createPrint(1, version->id, R"({"style":"ao"})", R"({"print":{}})");
  ASSERT_TRUE(print.isOk()) << print.status().message();
  EXPECT_EQ(print->id, 1);
  EXPECT_EQ(print->job_id, 2);
  EXPECT_EQ(print->files_json, "{}");
  EXPECT_EQ(catalog->job(2)->inputs_json, R"({"print":{}})");
  EXPECT_EQ(catalog->printOfJob(2)->id, 1);
  EXPECT_EQ(catalog->printOfJob(1).status().message(), "job 1 is not a print");
  EXPECT_EQ(catalog->print(7).status().message(), "print 7 not found");
  EXPECT_EQ(catalog->completePrint(2, "w", "{}", "[]").message(), "job 2 is not leased by w");
  auto claimed = catalog->claimJob("w", 60000);
  ASSERT_TRUE(claimed.isOk() && claimed->has_value());
  EXPECT_EQ((*claimed)->id, 2);
  EXPECT_EQ(catalog->completePrint(2, "other", "{}", "[]").message(), "job 2 is not leased by other");
  ASSERT_TRUE(catalog->completePrint(2, "w", R"({"tiff":"prints/1/print.tif"})", R"([{"name":"print"}])").isOk());
  EXPECT_EQ(catalog->print(1)->files_json, R"({"tiff":"prints/1/print.tif"})");
  auto job = catalog->job(2);
  EXPECT_EQ(job->state, JobState::kDone);
  EXPECT_FALSE(job->version_id.has_value());
  EXPECT_EQ(catalog->listVersions(1)->size(), 1u);
  EXPECT_EQ(catalog->model(1)->current_version, version->id);
}

// Exports (issue 16): a job that publishes nothing and has no row of its own, finished by the
// worker holding its lease at the stage it names.
TEST_P(CatalogTest, aJobIsCompletedWithoutAVersionByTheLeaseHolder) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, R"({"export":{"format":"3dtiles"}})").isOk());
  EXPECT_EQ(catalog->completeJob(1, "w", "export", "[]").message(), "job 1 is not leased by w");
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  EXPECT_EQ(catalog->completeJob(1, "other", "export", "[]").message(), "job 1 is not leased by other");
  ASSERT_TRUE(catalog->completeJob(1, "w", "export", R"([{"name":"export"}])").isOk());
  auto job = catalog->job(1);
  EXPECT_EQ(job->state, JobState::kDone);
  EXPECT_EQ(job->stage, "export");
  EXPECT_EQ(job->progress, 1);
  EXPECT_EQ(job->stages_json, R"([{"name":"export"}])");
  EXPECT_EQ(job->worker, "");
  EXPECT_FALSE(job->version_id.has_value());
  EXPECT_FALSE(catalog->model(1)->current_version.has_value());
  EXPECT_EQ(catalog->completeJob(1, "w", "export", "[]").message(), "job 1 is not leased by w");
}

TEST_P(CatalogTest, sweepLeavesUnnamedFilesYoungerThanTheGraceAlone) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  fs::create_directories(dir_ / "models/1/1");
  std::ofstream(dir_ / "models/1/1/chunks.pack") << "a publish in flight";
  EXPECT_EQ(catalog->sweepOrphanFiles(dir_, 60000).value(), 0);
  EXPECT_TRUE(fs::exists(dir_ / "models/1/1/chunks.pack"));
  EXPECT_EQ(catalog->sweepOrphanFiles(dir_, 0).value(), 1);
  EXPECT_FALSE(fs::exists(dir_ / "models/1/1"));
}

TEST_P(CatalogTest, sweepRemovesOnlyFilesNoVersionOrLiveJobOwns) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "staging/job1");
  std::ofstream(dir_ / "staging/job1/model.sqlite") << "a";
  ASSERT_TRUE(publishStagedVersion(*catalog, 1, "w", dir_, dir_ / "staging/job1/model.sqlite", "[]").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  fs::create_directories(dir_ / "staging/job2");
  fs::create_directories(dir_ / "staging/job7");
  std::ofstream(dir_ / "staging/job2/model.sqlite") << "live";
  std::ofstream(dir_ / "staging/job7/model.sqlite") << "dead job";
  std::ofstream(dir_ / "models/1/9.sqlite") << "orphan";
  auto removed = catalog->sweepOrphanFiles(dir_);
  ASSERT_TRUE(removed.isOk());
  EXPECT_EQ(*removed, 3);  // models/1/9.sqlite, staging/job1 (done), staging/job7 (unknown)
  EXPECT_TRUE(fs::exists(dir_ / "models/1/1.sqlite"));
  EXPECT_TRUE(fs::exists(dir_ / "staging/job2/model.sqlite"));
  EXPECT_FALSE(fs::exists(dir_ / "models/1/9.sqlite"));
  EXPECT_FALSE(fs::exists(dir_ / "staging/job7"));
  EXPECT_FALSE(fs::exists(dir_ / "staging/job1"));
}

// Uploads through the blob store: bytes no upload row has (a server killed between storing and
// recording them), and pending blobs that are no partial upload's (a PUT cut off by a crash), are
// swept once past the grace period; a partial upload's bytes never are.
TEST_P(CatalogTest, sweepRemovesUploadBlobsNoRowHasAndPendingBlobsOfNoPartialUpload) {
  auto catalog = openCatalog();
  patina::blobstore::LocalBlobStore blobs(dir_);
  const std::string recorded(64, 'a'), unrecorded(64, 'b');
  ASSERT_TRUE(catalog->recordCompleteUpload(recorded, 4, "mesh.ply").isOk());
  ASSERT_TRUE(blobs.putBytes("uploads/" + recorded, "mesh").isOk());
  ASSERT_TRUE(blobs.putBytes("uploads/" + unrecorded, "lost").isOk());
  auto partial = catalog->createUpload(100, "big.ply", "{}");
  ASSERT_TRUE(partial.isOk());
  ASSERT_TRUE(blobs.createPending("uploads/partial/" + partial->id).isOk());
  ASSERT_TRUE(blobs.createPending("uploads/partial/put-0123").isOk());
  EXPECT_EQ(catalog->sweepOrphanFiles(blobs, dir_ / "staging", 60000).value(), 0) << "all young";
  EXPECT_EQ(catalog->sweepOrphanFiles(blobs, dir_ / "staging", 0).value(), 2);
  std::vector<std::string> kept;
  const auto listed = blobs.list("uploads/").value();
  kept.reserve(listed.size());
  for (const auto& b : listed) kept.push_back(b.key);
  EXPECT_EQ(kept, std::vector<std::string>{"uploads/" + recorded});
  std::vector<std::string> pending;
  const auto listed_pending = blobs.listPending("").value();
  pending.reserve(listed_pending.size());
  for (const auto& b : listed_pending) pending.push_back(b.key);
  EXPECT_EQ(pending, std::vector<std::string>{"uploads/partial/" + partial->id});
  ASSERT_TRUE(catalog->deleteUpload(partial->id).isOk());
  EXPECT_EQ(catalog->sweepOrphanFiles(blobs, dir_ / "staging", 0).value(), 1) << "a deleted upload's bytes go";
  EXPECT_TRUE(blobs.listPending("").value().empty());
}

// ---------------------------------------------------------------------------------------------
// PostgreSQL only: the connection, its loss, and pushed job changes.

class PostgresCatalogTest : public ::testing::Test {
 protected:
  void SetUp() override {
    url_ = freshDatabase("p");
    ASSERT_FALSE(url_.empty()) << "no PostgreSQL database: " << sharedPostgres().error();
  }
  // Calls `call` until it succeeds (at most ~20 s); every failure on the way must be a clean
  // ioError. Returns whether it succeeded.
  template <typename Call>
  bool eventually(Call call) {
    for (int i = 0; i < 200; ++i) {
      patina::protocol::Status st = call();
      if (st.isOk()) return true;
      EXPECT_EQ(st.code(), StatusCode::kIoError) << st.toString();
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  std::string url_;
};

TEST_F(PostgresCatalogTest, describeNeverShowsThePassword) {
  std::string with_password = url_;
  with_password.replace(with_password.find("patina@"), 7, "patina:s3cret@");
  auto opened = patina::catalog::openCatalog(with_password);
  ASSERT_TRUE(opened.isOk()) << opened.status().toString();
  EXPECT_EQ(opened.value()->describe(), url_);
}

TEST_F(PostgresCatalogTest, unreachableServerFailsToOpenWithIoError) {
  auto opened = patina::catalog::openCatalog("postgresql://patina@127.0.0.1:1/nowhere");
  ASSERT_FALSE(opened.isOk());
  EXPECT_EQ(opened.status().code(), StatusCode::kIoError);
  EXPECT_TRUE(opened.status().message().starts_with("catalog: PostgreSQL unavailable: ")) << opened.status().message();
}

TEST_F(PostgresCatalogTest, reconnectsAfterTheServerRestartsMidUse) {
  auto opened = patina::catalog::openCatalog(url_);
  ASSERT_TRUE(opened.isOk()) << opened.status().toString();
  auto& catalog = *opened.value();
  ASSERT_TRUE(catalog.createModel("igea", "{}", true).isOk());
  ASSERT_TRUE(catalog.enqueueJob(1, "{}").isOk());
  auto claimed = catalog.claimJob("w1", 60000);
  ASSERT_TRUE(claimed.isOk() && claimed->has_value());
  ASSERT_TRUE(sharedPostgres().restart()) << sharedPostgres().error();
  // The connection was cut: calls fail cleanly or reconnect, and the worker's heartbeat goes on.
  EXPECT_TRUE(eventually([&] { return catalog.heartbeat(1, "w1", 60000, "ingest", 0.5, "[]"); }));
  EXPECT_EQ(catalog.job(1)->stage, "ingest");
  EXPECT_EQ(catalog.job(1)->worker, "w1");
  ASSERT_TRUE(catalog.enqueueJob(1, "{}").isOk());
  auto second = catalog.claimJob("w2", 60000);
  ASSERT_TRUE(second.isOk() && second->has_value()) << second.status().toString();
  EXPECT_EQ((*second)->id, 2);
}

TEST_F(PostgresCatalogTest, callsFailCleanlyWhileTheServerIsDownThenRecover) {
  auto opened = patina::catalog::openCatalog(url_);
  ASSERT_TRUE(opened.isOk()) << opened.status().toString();
  auto& catalog = *opened.value();
  ASSERT_TRUE(catalog.createModel("igea", "{}", true).isOk());
  ASSERT_TRUE(sharedPostgres().stopServer()) << sharedPostgres().error();
  for (int i = 0; i < 5; ++i) {
    auto model = catalog.model(1);
    ASSERT_FALSE(model.isOk());
    EXPECT_EQ(model.status().code(), StatusCode::kIoError);
    EXPECT_TRUE(model.status().message().starts_with("catalog: ")) << model.status().message();
  }
  EXPECT_EQ(catalog.schemaVersion(), -1);
  ASSERT_TRUE(sharedPostgres().startServer()) << sharedPostgres().error();
  EXPECT_TRUE(eventually([&] { return catalog.model(1).status(); }));
  EXPECT_EQ(catalog.model(1)->name, "igea");
}

TEST_F(PostgresCatalogTest, jobChangesArePushedToTheFeedAcrossARestart) {
  auto opened = patina::catalog::openCatalog(url_);
  ASSERT_TRUE(opened.isOk()) << opened.status().toString();
  auto& catalog = *opened.value();
  auto feed = catalog.jobChangeFeed();
  ASSERT_NE(feed, nullptr);
  auto first = feed->wait(std::chrono::milliseconds(0));
  ASSERT_TRUE(first.isOk()) << first.status().toString();
  EXPECT_TRUE(first->resync) << "the first wait connects";
  ASSERT_TRUE(catalog.createModel("igea", "{}", true).isOk());
  ASSERT_TRUE(catalog.enqueueJob(1, "{}").isOk());
  // Waits until the feed reports `job` (notifications arrive after COMMIT, in order).
  auto reported = [&](std::int64_t job) {
    for (int i = 0; i < 100; ++i) {
      auto changes = feed->wait(std::chrono::milliseconds(200));
      if (!changes.isOk()) continue;
      for (std::int64_t id : changes->job_ids) {
        if (id == job) return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(reported(1));
  ASSERT_TRUE(catalog.claimJob("w", 60000)->has_value());
  EXPECT_TRUE(reported(1)) << "the claim is a change too";
  ASSERT_TRUE(sharedPostgres().restart()) << sharedPostgres().error();
  bool resynced = false;
  for (int i = 0; i < 100 && !resynced; ++i) {
    auto changes = feed->wait(std::chrono::milliseconds(200));
    resynced = changes.isOk() && changes->resync;
  }
  EXPECT_TRUE(resynced) << "the feed reconnects and says changes may have been missed";
  EXPECT_TRUE(eventually([&] { return catalog.enqueueJob(1, "{}").status(); }));
  EXPECT_TRUE(reported(2));
}

TEST(SqliteCatalogFeedTest, sqliteHasNoPushFeedSoWatchersPoll) {
  fs::path file = fs::temp_directory_path() / ("patina-catalog-feed-" + std::to_string(::getpid()) + ".sqlite");
  {
    auto catalog = patina::catalog::openCatalog("sqlite:" + file.string());
    ASSERT_TRUE(catalog.isOk());
    EXPECT_EQ(catalog.value()->jobChangeFeed(), nullptr);
  }
  fs::remove(file);
  fs::remove(fs::path(file.string() + "-wal"));
  fs::remove(fs::path(file.string() + "-shm"));
}

TEST(OpenCatalogTest, rejectsUnknownUrls) {
  auto opened = patina::catalog::openCatalog("mysql://db/patina");
  ASSERT_FALSE(opened.isOk());
  EXPECT_EQ(opened.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(opened.status().message(),
            "catalog: unsupported URL mysql://db/patina (want sqlite:PATH or postgresql://...)");
  EXPECT_EQ(patina::catalog::defaultCatalogUrl("/srv/data"), "sqlite:/srv/data/patina.sqlite");
}

// Issue 15 item 3: roll back and forward between published versions; the next bake still takes
// the number after the highest and becomes current.
TEST_P(CatalogTest, setCurrentVersionRollsBackAndForwardAndNextPublishTakesTheNextNumber) {
  auto catalog = openCatalog();
  std::int64_t now = 1000;
  catalog->setClock([&now] { return now; });
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  auto publish = [&](int job) {
    EXPECT_TRUE(catalog->enqueueJob(1, "{}").isOk());
    EXPECT_TRUE(catalog->claimJob("w", 60000)->has_value());
    std::ofstream(dir_ / "staged.tmp") << "version of job " << job;
    auto v = publishStagedVersion(*catalog, job, "w", dir_, dir_ / "staged.tmp", "[]");
    EXPECT_TRUE(v.isOk()) << v.status().toString();
    return v.value();
  };
  auto first = publish(1);
  auto second = publish(2);
  EXPECT_EQ(catalog->model(1)->current_version, second.id);
  now = 2000;
  auto back = catalog->setCurrentVersion(1, 1);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_EQ(back->current_version, first.id);
  EXPECT_EQ(back->updated_ms, 2000);
  EXPECT_EQ(catalog->model(1)->current_version, first.id);
  // Setting the version that is already current is not an error.
  EXPECT_EQ(catalog->setCurrentVersion(1, 1)->current_version, first.id);
  auto forward = catalog->setCurrentVersion(1, 2);
  ASSERT_TRUE(forward.isOk());
  EXPECT_EQ(forward->current_version, second.id);
  ASSERT_TRUE(catalog->setCurrentVersion(1, 1).isOk());
  auto third = publish(3);
  EXPECT_EQ(third.number, 3);
  EXPECT_EQ(catalog->model(1)->current_version, third.id);
  EXPECT_EQ(catalog->listVersions(1)->size(), 3u);
}

TEST_P(CatalogTest, setCurrentVersionRejectsMissingModelMissingVersionAndRetiredVersion) {
  auto catalog = openCatalog();
  ASSERT_TRUE(catalog->createModel("m", "{}", true).isOk());
  ASSERT_TRUE(catalog->enqueueJob(1, "{}").isOk());
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  std::ofstream(dir_ / "staged.tmp") << "v1";
  auto v1 = publishStagedVersion(*catalog, 1, "w", dir_, dir_ / "staged.tmp", "[]");
  ASSERT_TRUE(v1.isOk());
  std::string before = dump();
  auto no_model = catalog->setCurrentVersion(2, 1);
  EXPECT_EQ(no_model.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(no_model.status().message(), "model 2 not found");
  auto no_version = catalog->setCurrentVersion(1, 7);
  EXPECT_EQ(no_version.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(no_version.status().message(), "model 1 has no version 7");
  EXPECT_EQ(dump(), before);
  const char* retire = "UPDATE models SET current_version = NULL; UPDATE versions SET state = 'retired'";
  if (onPostgres()) {
    pgQuery(url_, retire);
  } else {
    sqlite3* db = nullptr;
    sqlite3_open(file_.c_str(), &db);
    sqlite3_exec(db, retire, nullptr, nullptr, nullptr);
    sqlite3_close(db);
  }
  auto retired = catalog->setCurrentVersion(1, 1);
  EXPECT_EQ(retired.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(retired.status().message(), "model 1 version 1 is retired");
  EXPECT_FALSE(catalog->model(1)->current_version.has_value());
}
