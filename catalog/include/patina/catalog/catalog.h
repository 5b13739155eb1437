// The catalog (DESIGN.md "Storage", "Beyond one machine"): the one store that patina-server and
// every patina-bake worker process share. It holds models, their published versions, uploads
// (complete and resumable), the job queue (claimed with a lease and kept alive by heartbeats, so
// a killed worker's job is retried), API tokens (hashed), hot spots and viewer layouts.
//
// Two interfaces, one store: `JobQueue` (the bake queue) and `Catalog` (everything else, and the
// queue of the same database, because publishing commits a version row and its job's `done` in
// one transaction). Implementations: `SqliteCatalog` (sqlite_catalog.h, one file DATA/patina.sqlite,
// the embedded default) and `PostgresCatalog` (postgres_catalog.h, a PostgreSQL database shared
// by servers and workers on many machines). `openCatalog(url)` picks one from a URL. Every
// implementation migrates its schema forward only, runs each write that spans rows as one
// transaction and binds every value as a parameter, so names and ids from HTTP requests are never
// spliced into SQL (catalog/README.md).
//
// A Catalog object is safe to share between threads. Times are milliseconds since the Unix epoch
// (UTC).
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::blobstore {
class BlobStore;
}

namespace patina::catalog {

// The schema version a freshly opened catalog has (SQLite user_version / PostgreSQL
// patina_schema.version after migrations).
inline constexpr int kSchemaVersion = 6;

enum class Role { kViewer = 1, kStaff = 2, kAdmin = 3 };  // ordered: viewer < staff < admin
const char* roleName(Role role);                          // "viewer" | "staff" | "admin"
std::optional<Role> parseRole(std::string_view name);

enum class JobState { kQueued, kRunning, kDone, kFailed, kCancelled };
const char* jobStateName(JobState state);  // "queued" | "running" | "done" | "failed" | "cancelled"

struct Model {
  std::int64_t id = 0;
  std::string name;
  std::string scene_json;          // canonical scene JSON (protocol::sceneToJson)
  bool is_public = true;           // false: a viewer token is needed to read it
  std::string inputs_json = "{}";  // {"mesh":{"sha256","filename","size"},"photos":{name:sha256},"cameras":{...}}
  std::optional<std::int64_t> current_version;  // versions.id of the version being served
  std::int64_t created_ms = 0;
  std::int64_t updated_ms = 0;
};

// A published, immutable baked version: DATA/<path> is a patina-model/1 file.
struct Version {
  std::int64_t id = 0;
  std::int64_t model_id = 0;
  int number = 0;                   // 1, 2, ... per model
  std::string path;                 // relative to DATA: "models/<model>/<number>" (patina-model/2
                                    // folder) or "models/<model>/<number>.sqlite" (patina-model/1)
  std::string state = "published";  // "published" | "retired"
  std::int64_t job_id = 0;          // the job that baked it
  std::int64_t created_ms = 0;
};

// An upload. PUT uploads are recorded once complete; tus uploads (POST /api/uploads) start
// "partial" with a staging file and an offset that survives restarts.
struct Upload {
  std::string id;                    // 32 hex characters
  std::string state;                 // "partial" | "complete"
  std::int64_t length = 0;           // declared total size in bytes
  std::int64_t offset = 0;           // bytes stored so far (== length when complete)
  std::string sha256;                // hex, set when complete; the file is DATA/uploads/<sha256>
  std::string filename;              // client's file name (metadata), for format detection
  std::string metadata_json = "{}";  // tus Upload-Metadata, decoded
  std::int64_t created_ms = 0;
  std::int64_t updated_ms = 0;
};

struct Job {
  std::int64_t id = 0;
  std::int64_t model_id = 0;
  JobState state = JobState::kQueued;
  std::string inputs_json = "{}";  // what to bake: {"mesh":{"sha256","filename"},"scene":{...},...}
  std::string stage;               // current stage name ("" before the first)
  double progress = 0;             // 0..1 over the whole job
  std::string stages_json = "[]";  // [{"name","seconds","metrics","fraction"}], per-stage progress
  std::string error;               // last error (kept across retries)
  int attempts = 0;                // claims so far
  int max_attempts = 3;
  std::string worker;  // who holds the lease ("" when none)
  std::int64_t lease_until_ms = 0;
  std::int64_t heartbeat_ms = 0;
  std::optional<std::int64_t> version_id;  // the version it published (state done)
  std::int64_t created_ms = 0;
  std::int64_t updated_ms = 0;
};

// A technical print (DESIGN.md "Inspection tools"): rendered by job `job_id` from the published
// version `version_id` of `model_id`. `files_json` is "{}" until the job is done, then
// {"tiff": key, "preview": key, "json": key, "sections": [key, ...]}: blob-store keys under
// "prints/<id>/".
struct Print {
  std::int64_t id = 0;
  std::int64_t model_id = 0;
  std::int64_t version_id = 0;
  std::int64_t job_id = 0;
  std::string request_json;  // protocol::PrintRequest::toJson, canonical
  std::string files_json = "{}";
  std::int64_t created_ms = 0;
};

struct Token {
  std::int64_t id = 0;
  Role role = Role::kViewer;
  std::string label;
  std::int64_t created_ms = 0;
  std::optional<std::int64_t> expires_ms;    // it stops authenticating at this time; nullopt: never
  std::optional<std::int64_t> last_used_ms;  // coalesced by the server (at most one write a minute)
  std::optional<std::int64_t> revoked_ms;    // set by revokeToken; a revoked token never authenticates
  // Why the token no longer authenticates at `now_ms` ("token revoked", "token expired"), or
  // nullopt while it does.
  std::optional<std::string> refusalAt(std::int64_t now_ms) const;
};

// A sign-in session of the web pages (DESIGN.md "Staff and admin"): a token exchanged for a
// cookie. Only SHA-256 hashes of its secret (the cookie) and its CSRF token are stored; it belongs
// to one token, so revoking or expiring that token ends it (sessionBySecret returns the token,
// whose Token::refusalAt tells). It ends itself at `expires_ms`.
struct Session {
  std::int64_t id = 0;
  std::int64_t token_id = 0;
  std::string csrf_sha256;  // SHA-256 hex of the CSRF token writes must carry
  std::int64_t created_ms = 0;
  std::int64_t expires_ms = 0;
};

// One audited write (DESIGN.md "Staff and admin"): who (the token, or none for anonymous), when,
// the method and route pattern, the resource the route's parameters name, and the status answered.
struct AuditEntry {
  std::int64_t id = 0;
  std::int64_t at_ms = 0;
  std::optional<std::int64_t> token_id;  // nullopt: anonymous
  std::string token_label;
  std::string method;  // "POST"
  std::string route;   // "/api/models/{id}/bake"
  std::string target;  // the route's parameters joined by '/', e.g. "7"
  int status = 0;
  std::string client;  // the client's address ("" when not known)
};

// What PATCH /api/models/{id} changes (DESIGN.md "Staff and admin"); an absent member is kept.
struct ModelPatch {
  std::optional<std::string> name;
  std::optional<bool> is_public;
};

// What Catalog::deleteModel removed from the catalog, so the caller can remove the files after
// the transaction (catalog first, then files: an interrupted delete leaves only files no row
// names, which sweepOrphanFiles removes).
struct DeletedModel {
  Model model;                             // the row as it was
  std::vector<std::string> version_paths;  // versions.path of every version (relative to DATA)
  std::vector<std::int64_t> print_ids;     // its prints (files under prints/<id>/)
  std::vector<std::string> freed_uploads;  // sha256 of uploads no upload row has any more
};

// The content hashes (64 lower-case hex characters in quotes) an inputs JSON text names: the
// uploads a model or a job refers to (mesh, photos, cameras, probes, colour images).
std::vector<std::string> contentHashesIn(std::string_view inputs_json);

struct Hotspot {
  std::int64_t id = 0;
  std::int64_t model_id = 0;
  int ordinal = 0;  // display order within the model
  std::array<double, 3> position{0, 0, 0};
  std::array<double, 3> normal{0, 0, 1};
  std::string title;
  std::string body;
  std::string kind = "text";  // "text" | "image" | "link" | "model"
  std::string target;         // URL or model id, "" for text
  std::int64_t revision = 1;  // +1 per update; the ETag is derived from it
  std::int64_t updated_ms = 0;
};

struct Layout {
  std::int64_t model_id = 0;
  std::string document_json;  // the viewer layout JSON (validated by the server)
  std::int64_t revision = 0;  // 0: no layout stored yet
  std::int64_t updated_ms = 0;
};

// Pushed job changes (PostgreSQL LISTEN/NOTIFY): a connection of its own that waits for the ids
// of jobs that changed. Backends without push (SQLite) have none, and their watchers poll.
struct JobChanges {
  std::vector<std::int64_t> job_ids;  // jobs whose row changed (inserted or updated), in order
  bool resync = false;                // the feed (re)connected: changes may have been missed
};
class JobChangeFeed {
 public:
  virtual ~JobChangeFeed() = default;
  // Waits up to `timeout` for changes (empty on a timeout or interrupt()). ioError while the
  // database cannot be reached; the feed reconnects with backoff on later calls, and the first
  // wait after a (re)connect returns resync.
  virtual protocol::StatusOr<JobChanges> wait(std::chrono::milliseconds timeout) = 0;
  // Makes a wait() in progress (or the next one) return at once; callable from any thread.
  virtual void interrupt() = 0;
};

// The bake queue. Every state change below also bumps the job's updated_ms.
class JobQueue {
 public:
  virtual ~JobQueue() = default;

  virtual protocol::StatusOr<Job> enqueueJob(std::int64_t model_id, const std::string& inputs_json,
                                             int max_attempts = 3) = 0;
  virtual protocol::StatusOr<Job> job(std::int64_t id) = 0;  // notFound "job 7 not found"
  virtual protocol::StatusOr<std::vector<Job>> listJobs(std::int64_t model_id) = 0;
  // The model's newest `limit` jobs, newest first: what a model's state needs, read in time that
  // does not grow with the model's history (listJobs does: every re-bake adds a row).
  virtual protocol::StatusOr<std::vector<Job>> listRecentJobs(std::int64_t model_id, int limit) = 0;
  // Claims the oldest queued job, or a running one whose lease expired (a dead worker's), for
  // `worker` until now + lease_ms; counts an attempt. A job whose lease expired after its last
  // allowed attempt becomes failed instead. Returns nullopt when nothing is claimable. Two
  // claimers, in any processes, never get the same job.
  virtual protocol::StatusOr<std::optional<Job>> claimJob(const std::string& worker, std::int64_t lease_ms) = 0;
  // Renews the lease and records progress. failedPrecondition "job N is cancelled" when the job
  // was cancelled, "job N is not leased by W" when the lease was lost to another worker.
  virtual protocol::Status heartbeat(std::int64_t job_id, const std::string& worker, std::int64_t lease_ms,
                                     const std::string& stage, double progress, const std::string& stages_json) = 0;
  // Records a failure. retryable and attempts < max_attempts: back to queued; else failed.
  virtual protocol::Status failJob(std::int64_t job_id, const std::string& worker, const std::string& error,
                                   bool retryable) = 0;
  // Gives a job back to the queue because its worker was told to stop (a server stop, SIGTERM)
  // before the bake ended: running and leased by `worker` → queued, with the attempt its claim
  // counted given back, so stopping the server never uses up a job's attempts. The reason is
  // kept as the job's error. failedPrecondition "job N is not leased by W" otherwise.
  virtual protocol::Status requeueJob(std::int64_t job_id, const std::string& worker, const std::string& reason) = 0;
  // queued/running → cancelled; failedPrecondition "job N is already done" otherwise.
  virtual protocol::Status cancelJob(std::int64_t job_id) = 0;
  // Publishes a version whose files are already in place at DATA/models/<model>/<n> (a
  // patina-model/2 folder) or <n>.sqlite (a patina-model/1 file), written there through the blob
  // store (docs/blob_store.md) or moved there by publishStagedVersion: checks the lease, takes n
  // as the version's number when it is not below the model's next one (else failedPrecondition
  // "catalog: version 3 is the next version of model 1, not 2"; a path anywhere else is
  // failedPrecondition too), inserts the version, makes it current and marks the job done, all
  // or nothing. Only rows change: no file operation happens inside the transaction.
  virtual protocol::StatusOr<Version> publishVersion(std::int64_t job_id, const std::string& worker,
                                                     const std::filesystem::path& data_dir,
                                                     const std::filesystem::path& staged_file,
                                                     const std::string& stages_json) = 0;
  // Deletes what no row or running job needs any more (docs/blob_store.md "Sweeping"), each
  // once last written more than `grace_ms` ago (a live publisher, uploader or bake writes before
  // its row exists or names it):
  //  - blobs under models/<model>/<entry> that no version row names (a publisher killed between
  //    writing them and COMMIT);
  //  - blobs uploads/<sha256> that no upload row has (a server killed between storing the bytes
  //    and recording them), and pending blobs uploads/partial/<name> that are not a partial
  //    upload row's (a PUT cut off by a crash; a tus upload deleted or never recorded);
  //  - blobs cache/model<id>/..., images/<id>/... and exports/<id>/... of models that no longer exist, and
  //    prints/<id>/... of prints that no longer exist (a delete interrupted between its
  //    transaction and its file removals);
  //  - the store's abandoned writes (BlobStore::sweepAbandonedWrites);
  //  - folders <scratch_dir>/job<id> of jobs that are not running under a live lease (a killed
  //    worker's partial bake; the worker's local scratch, docs/blob_store.md "Staging").
  // A live worker's scratch, a partial upload and every published file are kept. Returns how
  // many were removed. Never runs at the same time as a publishVersion of the same store.
  virtual protocol::StatusOr<int> sweepOrphanFiles(blobstore::BlobStore& blobs,
                                                   const std::filesystem::path& scratch_dir, std::int64_t grace_ms) = 0;
  // The same over the data directory: a LocalBlobStore at `data_dir`, scratch DATA/staging.
  protocol::StatusOr<int> sweepOrphanFiles(const std::filesystem::path& data_dir, std::int64_t grace_ms = 0);
  // A feed of job changes, or nullptr when this backend cannot push them (poll job() instead).
  virtual std::unique_ptr<JobChangeFeed> jobChangeFeed() = 0;
};

class Catalog : public JobQueue {
 public:
  // Opens (creating if needed) the SQLite catalog file and migrates it forward to
  // kSchemaVersion: SqliteCatalog::open, kept here for the many callers that only know a file.
  static protocol::StatusOr<std::unique_ptr<Catalog>> open(const std::filesystem::path& file);
  ~Catalog() override = default;
  Catalog(const Catalog&) = delete;
  Catalog& operator=(const Catalog&) = delete;

  // The schema version after migrations (kSchemaVersion), or -1 when it cannot be read.
  virtual int schemaVersion() = 0;
  // What this catalog is, for logs and errors: "sqlite:/data/patina.sqlite",
  // "postgresql://host:5432/patina" (never a password).
  virtual std::string describe() const = 0;
  // The clock used for leases and timestamps (tests replace it). Default: system_clock in ms.
  void setClock(std::function<std::int64_t()> now_ms);
  std::int64_t nowMs() const;

  // --- models ---
  virtual protocol::StatusOr<Model> createModel(const std::string& name, const std::string& scene_json,
                                                bool is_public) = 0;
  virtual protocol::StatusOr<Model> model(std::int64_t id) = 0;     // notFound "model 7 not found"
  virtual protocol::StatusOr<std::vector<Model>> listModels() = 0;  // by id
  virtual protocol::Status setModelScene(std::int64_t id, const std::string& scene_json) = 0;
  virtual protocol::Status setModelInputs(std::int64_t id, const std::string& inputs_json) = 0;
  // Renames and/or changes the visibility of model `id` (bumps updated_ms); notFound "model 7 not
  // found". The name's rules are the table's (1 to 200 characters; the server checks more).
  virtual protocol::StatusOr<Model> updateModel(std::int64_t id, const ModelPatch& patch) = 0;
  // Deletes model `id` and every row that is only its, in one transaction: its versions, jobs,
  // prints, hot spots and layout, and the upload rows of the content hashes its inputs (and its
  // jobs' inputs) name that no other model's inputs or jobs name — except rows recorded after the
  // model was last updated (another upload of the same bytes, on its way into another model).
  // The model's id is never given to a later model (ids are not reused: a browser may keep a
  // deleted model's immutable URLs). No file is touched: the caller removes the files DeletedModel
  // lists. notFound "model 7 not found".
  virtual protocol::StatusOr<DeletedModel> deleteModel(std::int64_t id) = 0;

  // --- versions ---
  virtual protocol::StatusOr<Version> version(std::int64_t version_id) = 0;
  virtual protocol::StatusOr<Version> versionByNumber(std::int64_t model_id, int number) = 0;
  virtual protocol::StatusOr<std::vector<Version>> listVersions(std::int64_t model_id) = 0;
  // Makes published version `number` the model's current one (roll back or forward; the next
  // bake still gets the next number after the highest). Returns the updated model. notFound
  // "model 7 not found" / "model 7 has no version 3"; failedPrecondition "model 7 version 3 is
  // retired" for a version that is no longer served. One statement: a concurrent publish either
  // lands before (and is replaced) or after (and becomes current), never half of each.
  virtual protocol::StatusOr<Model> setCurrentVersion(std::int64_t model_id, int number) = 0;

  // --- uploads ---
  // Records a complete upload (the file is already at DATA/uploads/<sha256>).
  virtual protocol::StatusOr<Upload> recordCompleteUpload(const std::string& sha256, std::int64_t size,
                                                          const std::string& filename) = 0;
  // Starts a resumable upload of `length` bytes.
  virtual protocol::StatusOr<Upload> createUpload(std::int64_t length, const std::string& filename,
                                                  const std::string& metadata_json) = 0;
  virtual protocol::StatusOr<Upload> upload(const std::string& id) = 0;  // notFound "upload X not found"
  // Moves a partial upload's offset from `expected_offset` to `new_offset`; failedPrecondition
  // "upload X is at offset N, not M" when another writer moved it first.
  virtual protocol::Status advanceUpload(const std::string& id, std::int64_t expected_offset,
                                         std::int64_t new_offset) = 0;
  virtual protocol::Status completeUpload(const std::string& id, const std::string& sha256) = 0;
  virtual protocol::Status deleteUpload(const std::string& id) = 0;

  // --- tokens (only SHA-256 hashes are stored) ---
  // Creates a token; returns the secret (shown once) and its row. `expires_ms`: when it stops
  // authenticating (nullopt: never).
  protocol::StatusOr<std::pair<std::string, Token>> createToken(Role role, const std::string& label,
                                                                std::optional<std::int64_t> expires_ms = std::nullopt);
  // Stores a given secret (PATINA_ADMIN_TOKEN); idempotent (a second call keeps the row, its
  // revocation and expiry, and sets the role).
  virtual protocol::StatusOr<Token> ensureToken(const std::string& secret, Role role, const std::string& label,
                                                std::optional<std::int64_t> expires_ms = std::nullopt) = 0;
  // The token whose hash matches `secret`, revoked or expired ones included (Token::refusalAt
  // tells); notFound "unknown token" otherwise.
  virtual protocol::StatusOr<Token> authenticate(const std::string& secret) = 0;
  // Every token, by id (never a secret or hash).
  virtual protocol::StatusOr<std::vector<Token>> listTokens() = 0;
  // Revokes token `id` (a second revocation keeps the first time); notFound "token 7 not found".
  virtual protocol::StatusOr<Token> revokeToken(std::int64_t id) = 0;
  // Records that token `id` was used at `at_ms` (the server coalesces calls).
  virtual protocol::Status touchToken(std::int64_t id, std::int64_t at_ms) = 0;

  // --- sign-in sessions (only SHA-256 hashes of the secret and the CSRF token are stored) ---
  struct NewSession {
    std::string secret;  // the cookie's value, shown once
    std::string csrf;    // the CSRF token cookie-authenticated writes carry
    Session session;
  };
  // Starts a session for token `token_id` that ends at `expires_ms`; removes sessions that have
  // ended. notFound "token 7 not found" when there is no such token.
  protocol::StatusOr<NewSession> createSession(std::int64_t token_id, std::int64_t expires_ms);
  // The session whose hash matches `secret` and its token (which may be revoked or expired:
  // Token::refusalAt tells); notFound "unknown session" when there is none or it has ended.
  virtual protocol::StatusOr<std::pair<Session, Token>> sessionBySecret(const std::string& secret) = 0;
  // Ends the session whose hash matches `secret` (logout); ok when there was none.
  virtual protocol::Status endSession(const std::string& secret) = 0;

  // --- audit log ---
  // Appends `entry` (its id is assigned; at_ms 0 means now). Returns the stored row.
  virtual protocol::StatusOr<AuditEntry> recordAudit(const AuditEntry& entry) = 0;
  // At most `limit` entries, newest first, with id < `before_id` when given (paging).
  virtual protocol::StatusOr<std::vector<AuditEntry>> listAudit(int limit, std::optional<std::int64_t> before_id) = 0;

  // --- hot spots ---
  virtual protocol::StatusOr<std::vector<Hotspot>> listHotspots(std::int64_t model_id) = 0;  // by ordinal, id
  virtual protocol::StatusOr<Hotspot> hotspot(std::int64_t model_id, std::int64_t id) = 0;
  virtual protocol::StatusOr<Hotspot> createHotspot(const Hotspot& hotspot) = 0;  // id/revision assigned
  // Updates when the stored revision equals expected_revision (nullopt: unconditional);
  // failedPrecondition "hotspot N changed (revision R)" otherwise.
  virtual protocol::StatusOr<Hotspot> updateHotspot(const Hotspot& hotspot,
                                                    std::optional<std::int64_t> expected_revision) = 0;
  virtual protocol::Status deleteHotspot(std::int64_t model_id, std::int64_t id,
                                         std::optional<std::int64_t> expected_revision) = 0;

  // --- prints ---
  // Queues the print's job (`inputs_json`, a print job's inputs: protocol/print_request.h
  // PrintJobInputs) and records the print, in one transaction. Returns the print (its job_id set).
  virtual protocol::StatusOr<Print> createPrint(std::int64_t model_id, std::int64_t version_id,
                                                const std::string& request_json, const std::string& inputs_json) = 0;
  virtual protocol::StatusOr<Print> print(std::int64_t id) = 0;  // notFound "print 7 not found"
  // The print job `job_id` renders; notFound "job 7 is not a print" when it is another job.
  virtual protocol::StatusOr<Print> printOfJob(std::int64_t job_id) = 0;
  // The worker holding job `job_id`'s lease finishes it: the job done (no version), the print's
  // files recorded, in one transaction; failedPrecondition "job 7 is not leased by W" otherwise.
  virtual protocol::Status completePrint(std::int64_t job_id, const std::string& worker, const std::string& files_json,
                                         const std::string& stages_json) = 0;

  // --- jobs that publish nothing and have no row of their own ---
  // The worker holding job `job_id`'s lease finishes it: done at `stage` (no version), in one
  // statement. An export (protocol/model_export.h) is one: its inputs name the files it wrote.
  // failedPrecondition "job 7 is not leased by W" otherwise.
  virtual protocol::Status completeJob(std::int64_t job_id, const std::string& worker, const std::string& stage,
                                       const std::string& stages_json) = 0;

  // --- layouts ---
  virtual protocol::StatusOr<Layout> layout(std::int64_t model_id) = 0;  // revision 0 when none stored
  virtual protocol::StatusOr<Layout> putLayout(std::int64_t model_id, const std::string& document_json,
                                               std::optional<std::int64_t> expected_revision) = 0;

 protected:
  Catalog();
  // Stores a session by the hashes of its secret and CSRF token (createSession makes them).
  virtual protocol::StatusOr<Session> insertSession(const std::string& secret_sha256, const std::string& csrf_sha256,
                                                    std::int64_t token_id, std::int64_t expires_ms) = 0;

 private:
  std::function<std::int64_t()> now_ms_;
};

// Opens the catalog a URL names, creating and migrating it as needed:
//   "sqlite:PATH"              SqliteCatalog on the file PATH (relative to the working directory)
//   "postgresql://..." / "postgres://..."  PostgresCatalog (a libpq connection URI)
// invalidArgument "catalog: unsupported URL X (want sqlite:PATH or postgresql://...)" otherwise.
protocol::StatusOr<std::unique_ptr<Catalog>> openCatalog(const std::string& url);
// The URL of the default catalog under a data directory: "sqlite:DATA/patina.sqlite".
std::string defaultCatalogUrl(const std::filesystem::path& data_dir);
// SHA-256 of `bytes` as 64 lower-case hex characters.
std::string sha256Hex(std::string_view bytes);

// Publishes a version file written outside DATA/models (a CLI bake's output, a test fixture):
// moves `staged_file` to DATA/models/<model>/<n>[.sqlite] — n the model's next free number, the
// move never replacing anything and refreshing the file's time so an orphan sweep's grace covers
// it — and then publishes it in place (Catalog::publishVersion). If publishing fails the file is
// moved back and the catalog is unchanged. The move happens before and outside the catalog's
// transaction. ioError naming both paths when the move fails (e.g. `staged_file` is missing).
protocol::StatusOr<Version> publishStagedVersion(Catalog& catalog, std::int64_t job_id, const std::string& worker,
                                                 const std::filesystem::path& data_dir,
                                                 const std::filesystem::path& staged_file,
                                                 const std::string& stages_json);

}  // namespace patina::catalog
