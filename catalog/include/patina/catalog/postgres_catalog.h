// PostgresCatalog: the catalog and job queue in a PostgreSQL (15+) database, shared by any
// number of patina-server and patina-bake processes on any machines that reach it (DESIGN.md
// "Beyond one machine"). Opened with a libpq connection URI (`postgresql://user@host:port/db`).
//
// - Schema: forward-only migrations recorded in the table `schema_migrations` (one row per
//   applied version), applied under an advisory lock so concurrent openers migrate once.
// - Jobs are claimed with `SELECT ... FOR UPDATE SKIP LOCKED` and a lease, exactly like
//   SqliteCatalog's rules (catalog.h); every change to a job row sends `NOTIFY patina_jobs, '<id>'`
//   (a trigger), which jobChangeFeed() listens to.
// - publishVersion and sweepOrphanFiles hold one transaction-scoped advisory lock, so a sweep
//   never sees a placed version file without its row.
// - Connection loss (the server restarted, the network dropped): the call in progress fails with
//   ioError, and later calls reconnect, retried with exponential backoff (100 ms doubling to 5 s);
//   while the backoff runs calls fail at once with "catalog: PostgreSQL unavailable: ...".
// One connection per object, calls serialised by a mutex.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "patina/catalog/catalog.h"

struct pg_conn;
struct pg_result;

namespace patina::catalog {

class PostgresCatalog final : public Catalog {
 public:
  // Connects and migrates the database forward to kSchemaVersion. failedPrecondition when its
  // schema is newer than this build's; ioError when the server cannot be reached.
  static protocol::StatusOr<std::unique_ptr<PostgresCatalog>> open(const std::string& url);
  // Test hook: migrates only up to `version` (1..kSchemaVersion).
  static protocol::StatusOr<std::unique_ptr<PostgresCatalog>> openAtVersion(const std::string& url, int version);
  ~PostgresCatalog() override;

  int schemaVersion() override;
  std::string describe() const override;

  protocol::StatusOr<Model> createModel(const std::string& name, const std::string& scene_json,
                                        bool is_public) override;
  protocol::StatusOr<Model> model(std::int64_t id) override;
  protocol::StatusOr<std::vector<Model>> listModels() override;
  protocol::Status setModelScene(std::int64_t id, const std::string& scene_json) override;
  protocol::Status setModelInputs(std::int64_t id, const std::string& inputs_json) override;
  protocol::StatusOr<Model> updateModel(std::int64_t id, const ModelPatch& patch) override;
  protocol::StatusOr<DeletedModel> deleteModel(std::int64_t id) override;

  protocol::StatusOr<Version> version(std::int64_t version_id) override;
  protocol::StatusOr<Version> versionByNumber(std::int64_t model_id, int number) override;
  protocol::StatusOr<std::vector<Version>> listVersions(std::int64_t model_id) override;
  protocol::StatusOr<Model> setCurrentVersion(std::int64_t model_id, int number) override;

  protocol::StatusOr<Upload> recordCompleteUpload(const std::string& sha256, std::int64_t size,
                                                  const std::string& filename) override;
  protocol::StatusOr<Upload> createUpload(std::int64_t length, const std::string& filename,
                                          const std::string& metadata_json) override;
  protocol::StatusOr<Upload> upload(const std::string& id) override;
  protocol::Status advanceUpload(const std::string& id, std::int64_t expected_offset, std::int64_t new_offset) override;
  protocol::Status completeUpload(const std::string& id, const std::string& sha256) override;
  protocol::Status deleteUpload(const std::string& id) override;

  protocol::StatusOr<Job> enqueueJob(std::int64_t model_id, const std::string& inputs_json,
                                     int max_attempts = 3) override;
  protocol::StatusOr<Job> job(std::int64_t id) override;
  protocol::StatusOr<std::vector<Job>> listJobs(std::int64_t model_id) override;
  protocol::StatusOr<std::vector<Job>> listRecentJobs(std::int64_t model_id, int limit) override;
  protocol::StatusOr<std::optional<Job>> claimJob(const std::string& worker, std::int64_t lease_ms) override;
  protocol::Status heartbeat(std::int64_t job_id, const std::string& worker, std::int64_t lease_ms,
                             const std::string& stage, double progress, const std::string& stages_json) override;
  protocol::Status failJob(std::int64_t job_id, const std::string& worker, const std::string& error,
                           bool retryable) override;
  protocol::Status requeueJob(std::int64_t job_id, const std::string& worker, const std::string& reason) override;
  protocol::Status cancelJob(std::int64_t job_id) override;
  protocol::StatusOr<Version> publishVersion(std::int64_t job_id, const std::string& worker,
                                             const std::filesystem::path& data_dir,
                                             const std::filesystem::path& staged_file,
                                             const std::string& stages_json) override;
  using JobQueue::sweepOrphanFiles;
  protocol::StatusOr<int> sweepOrphanFiles(blobstore::BlobStore& blobs, const std::filesystem::path& scratch_dir,
                                           std::int64_t grace_ms) override;
  // A LISTEN patina_jobs connection of its own (reconnecting like this one).
  std::unique_ptr<JobChangeFeed> jobChangeFeed() override;

  protocol::StatusOr<Token> ensureToken(const std::string& secret, Role role, const std::string& label,
                                        std::optional<std::int64_t> expires_ms = std::nullopt) override;
  protocol::StatusOr<Token> authenticate(const std::string& secret) override;
  protocol::StatusOr<std::vector<Token>> listTokens() override;
  protocol::StatusOr<Token> revokeToken(std::int64_t id) override;
  protocol::Status touchToken(std::int64_t id, std::int64_t at_ms) override;
  protocol::StatusOr<std::pair<Session, Token>> sessionBySecret(const std::string& secret) override;
  protocol::Status endSession(const std::string& secret) override;
  protocol::StatusOr<AuditEntry> recordAudit(const AuditEntry& entry) override;
  protocol::StatusOr<std::vector<AuditEntry>> listAudit(int limit, std::optional<std::int64_t> before_id) override;

  protocol::StatusOr<std::vector<Hotspot>> listHotspots(std::int64_t model_id) override;
  protocol::StatusOr<Hotspot> hotspot(std::int64_t model_id, std::int64_t id) override;
  protocol::StatusOr<Hotspot> createHotspot(const Hotspot& hotspot) override;
  protocol::StatusOr<Hotspot> updateHotspot(const Hotspot& hotspot,
                                            std::optional<std::int64_t> expected_revision) override;
  protocol::Status deleteHotspot(std::int64_t model_id, std::int64_t id,
                                 std::optional<std::int64_t> expected_revision) override;

  protocol::StatusOr<Layout> layout(std::int64_t model_id) override;
  protocol::StatusOr<Print> createPrint(std::int64_t model_id, std::int64_t version_id, const std::string& request_json,
                                        const std::string& inputs_json) override;
  protocol::StatusOr<Print> print(std::int64_t id) override;
  protocol::StatusOr<Print> printOfJob(std::int64_t job_id) override;
  protocol::Status completePrint(std::int64_t job_id, const std::string& worker, const std::string& files_json,
                                 const std::string& stages_json) override;
  protocol::Status completeJob(std::int64_t job_id, const std::string& worker, const std::string& stage,
                               const std::string& stages_json) override;
  protocol::StatusOr<Layout> putLayout(std::int64_t model_id, const std::string& document_json,
                                       std::optional<std::int64_t> expected_revision) override;

 protected:
  protocol::StatusOr<Session> insertSession(const std::string& secret_sha256, const std::string& csrf_sha256,
                                            std::int64_t token_id, std::int64_t expires_ms) override;

 private:
  explicit PostgresCatalog(std::string url);
  protocol::Status migrate(int target_version);
  // UPDATE models SET <one text column> = value, updated_ms = now WHERE id = id (`update` binds them
  // in that order); notFound "model N not found" when no row has the id.
  protocol::Status setModelText(std::int64_t id, const char* update, const std::string& value);

  std::string url_;
  std::string described_;
  pg_conn* conn_ = nullptr;
  std::int64_t next_connect_ms_ = 0;  // steady-clock ms before which no reconnect is tried
  std::int64_t backoff_ms_ = 0;
  std::string last_connect_error_;
  std::mutex mutex_;

  friend class PgSession;
};

}  // namespace patina::catalog
