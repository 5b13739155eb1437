// The catalog: one SQLite file (DATA/patina.sqlite, DESIGN.md "Storage") shared by
// patina-server and every patina-bake worker process. It holds models, their published
// versions, uploads (complete and resumable), the job queue (claimed with a lease and kept
// alive by heartbeats, so a killed worker's job is retried), API tokens (hashed), hot spots and
// viewer layouts. The file runs in WAL mode with foreign keys on and a busy timeout, so several
// processes may read and write at once; its schema version is `PRAGMA user_version` and only
// moves forward (catalog/README.md). Every write that spans rows is one transaction and all SQL
// uses bound parameters, so names and ids from HTTP requests are never spliced into SQL.
//
// A Catalog object owns one connection and serialises its own calls with a mutex: it is safe to
// share between threads. Times are milliseconds since the Unix epoch (UTC).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "patina/protocol/status.h"

struct sqlite3;

namespace patina::catalog {

// The schema version a freshly opened catalog has (user_version after migrations).
inline constexpr int kSchemaVersion = 2;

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

struct Token {
  std::int64_t id = 0;
  Role role = Role::kViewer;
  std::string label;
  std::int64_t created_ms = 0;
};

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

class Catalog {
 public:
  // Opens (creating if needed) the catalog file and migrates it forward to kSchemaVersion.
  // Fails with failedPrecondition when the file's user_version is newer than this build's.
  static protocol::StatusOr<std::unique_ptr<Catalog>> open(const std::filesystem::path& file);
  // Test hook: opens and migrates only up to `version` (1..kSchemaVersion).
  static protocol::StatusOr<std::unique_ptr<Catalog>> openAtVersion(const std::filesystem::path& file, int version);
  ~Catalog();
  Catalog(const Catalog&) = delete;
  Catalog& operator=(const Catalog&) = delete;

  int schemaVersion();
  const std::filesystem::path& file() const { return file_; }
  // The clock used for leases and timestamps (tests replace it). Default: system_clock in ms.
  void setClock(std::function<std::int64_t()> now_ms);
  std::int64_t nowMs() const;

  // --- models ---
  protocol::StatusOr<Model> createModel(const std::string& name, const std::string& scene_json, bool is_public);
  protocol::StatusOr<Model> model(std::int64_t id);     // notFound "model 7 not found"
  protocol::StatusOr<std::vector<Model>> listModels();  // by id
  protocol::Status setModelScene(std::int64_t id, const std::string& scene_json);
  protocol::Status setModelInputs(std::int64_t id, const std::string& inputs_json);

  // --- versions ---
  protocol::StatusOr<Version> version(std::int64_t version_id);
  protocol::StatusOr<Version> versionByNumber(std::int64_t model_id, int number);
  protocol::StatusOr<std::vector<Version>> listVersions(std::int64_t model_id);

  // --- uploads ---
  // Records a complete upload (the file is already at DATA/uploads/<sha256>).
  protocol::StatusOr<Upload> recordCompleteUpload(const std::string& sha256, std::int64_t size,
                                                  const std::string& filename);
  // Starts a resumable upload of `length` bytes.
  protocol::StatusOr<Upload> createUpload(std::int64_t length, const std::string& filename,
                                          const std::string& metadata_json);
  protocol::StatusOr<Upload> upload(const std::string& id);  // notFound "upload X not found"
  // Moves a partial upload's offset from `expected_offset` to `new_offset`; failedPrecondition
  // "upload X is at offset N, not M" when another writer moved it first.
  protocol::Status advanceUpload(const std::string& id, std::int64_t expected_offset, std::int64_t new_offset);
  protocol::Status completeUpload(const std::string& id, const std::string& sha256);
  protocol::Status deleteUpload(const std::string& id);

  // --- jobs (the queue) ---
  protocol::StatusOr<Job> enqueueJob(std::int64_t model_id, const std::string& inputs_json, int max_attempts = 3);
  protocol::StatusOr<Job> job(std::int64_t id);
  protocol::StatusOr<std::vector<Job>> listJobs(std::int64_t model_id);
  // Claims the oldest queued job, or a running one whose lease expired (a dead worker's), for
  // `worker` until now + lease_ms; counts an attempt. A job whose lease expired after its last
  // allowed attempt becomes failed instead. Returns nullopt when nothing is claimable.
  protocol::StatusOr<std::optional<Job>> claimJob(const std::string& worker, std::int64_t lease_ms);
  // Renews the lease and records progress. failedPrecondition "job N is cancelled" when the job
  // was cancelled, "job N is not leased by W" when the lease was lost to another worker.
  protocol::Status heartbeat(std::int64_t job_id, const std::string& worker, std::int64_t lease_ms,
                             const std::string& stage, double progress, const std::string& stages_json);
  // Records a failure. retryable and attempts < max_attempts: back to queued; else failed.
  protocol::Status failJob(std::int64_t job_id, const std::string& worker, const std::string& error, bool retryable);
  // Gives a job back to the queue because its worker was told to stop (a server stop, SIGTERM)
  // before the bake ended: running and leased by `worker` → queued, with the attempt its claim
  // counted given back, so stopping the server never uses up a job's attempts. The reason is
  // kept as the job's error. failedPrecondition "job N is not leased by W" otherwise.
  protocol::Status requeueJob(std::int64_t job_id, const std::string& worker, const std::string& reason);
  // queued/running → cancelled; failedPrecondition "job N is already done" otherwise.
  protocol::Status cancelJob(std::int64_t job_id);
  // Publishes a baked file in one transaction: checks the lease, allocates the model's next
  // version number; when `staged_file` is already DATA/models/<model>/<number> (written there
  // through the blob store, docs/blob_store.md) only rows change, and a file in that folder under
  // another name fails with failedPrecondition "catalog: version 3 is the next version of model
  // 1, not 2". Otherwise it renames `staged_file` to DATA/models/<model>/<number>.sqlite (a
  // folder: to DATA/models/<model>/<number>) inside the transaction. Then it inserts the version,
  // makes it the model's current version and marks the job done. On any failure the rename is
  // undone and nothing changes.
  protocol::StatusOr<Version> publishVersion(std::int64_t job_id, const std::string& worker,
                                             const std::filesystem::path& data_dir,
                                             const std::filesystem::path& staged_file, const std::string& stages_json);
  // Deletes what no bake needs any more: files under DATA/models/<model>/ that no version row
  // names (a publisher killed between writing them and COMMIT) once older than `grace_ms`, and
  // DATA/staging/job<id>/ folders of jobs that are not running under a live lease (a killed
  // worker's partial bake). A live worker's own staging folder and every published file are
  // kept. Returns how many were removed.
  protocol::StatusOr<int> sweepOrphanFiles(const std::filesystem::path& data_dir, std::int64_t grace_ms = 0);

  // --- tokens (only SHA-256 hashes are stored) ---
  // Creates a token; returns the secret (shown once) and its row.
  protocol::StatusOr<std::pair<std::string, Token>> createToken(Role role, const std::string& label);
  // Stores a given secret (PATINA_ADMIN_TOKEN); idempotent.
  protocol::StatusOr<Token> ensureToken(const std::string& secret, Role role, const std::string& label);
  // The token whose hash matches `secret`; notFound "unknown token" otherwise.
  protocol::StatusOr<Token> authenticate(const std::string& secret);

  // --- hot spots ---
  protocol::StatusOr<std::vector<Hotspot>> listHotspots(std::int64_t model_id);  // by ordinal, id
  protocol::StatusOr<Hotspot> hotspot(std::int64_t model_id, std::int64_t id);
  protocol::StatusOr<Hotspot> createHotspot(const Hotspot& hotspot);  // id/revision assigned
  // Updates when the stored revision equals expected_revision (nullopt: unconditional);
  // failedPrecondition "hotspot N changed (revision R)" otherwise.
  protocol::StatusOr<Hotspot> updateHotspot(const Hotspot& hotspot, std::optional<std::int64_t> expected_revision);
  protocol::Status deleteHotspot(std::int64_t model_id, std::int64_t id, std::optional<std::int64_t> expected_revision);

  // --- layouts ---
  protocol::StatusOr<Layout> layout(std::int64_t model_id);  // revision 0 when none stored
  protocol::StatusOr<Layout> putLayout(std::int64_t model_id, const std::string& document_json,
                                       std::optional<std::int64_t> expected_revision);

 private:
  Catalog(std::filesystem::path file, sqlite3* db);
  protocol::Status migrate(int target_version);

  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
  std::mutex mutex_;
  std::function<std::int64_t()> now_ms_;
};

// SHA-256 of `bytes` as 64 lower-case hex characters.
std::string sha256Hex(std::string_view bytes);

}  // namespace patina::catalog
