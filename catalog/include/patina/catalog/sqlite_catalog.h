// SqliteCatalog: the embedded catalog, one SQLite file (DATA/patina.sqlite, DESIGN.md "Storage")
// shared by patina-server and every patina-bake worker process on one machine. The file runs in
// WAL mode with foreign keys on and a busy timeout, so several processes may read and write at
// once; its schema version is `PRAGMA user_version` and only moves forward (catalog/README.md).
// One connection per object, calls serialised by a mutex.
#pragma once

#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "patina/catalog/catalog.h"

struct sqlite3;

namespace patina::catalog {

class SqliteCatalog final : public Catalog {
 public:
  // Opens (creating if needed) the catalog file and migrates it forward to kSchemaVersion.
  // Fails with failedPrecondition when the file's user_version is newer than this build's.
  static protocol::StatusOr<std::unique_ptr<SqliteCatalog>> open(const std::filesystem::path& file);
  // Test hook: opens and migrates only up to `version` (1..kSchemaVersion).
  static protocol::StatusOr<std::unique_ptr<SqliteCatalog>> openAtVersion(const std::filesystem::path& file,
                                                                          int version);
  ~SqliteCatalog() override;

  const std::filesystem::path& file() const { return file_; }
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
  // SQLite cannot push changes: nullptr (watchers poll).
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
  SqliteCatalog(std::filesystem::path file, sqlite3* db);
  protocol::Status migrate(int target_version);
  // UPDATE models SET <one text column> = value, updated_ms = now WHERE id = id (`update` binds them
  // in that order); notFound "model N not found" when no row has the id.
  protocol::Status setModelText(std::int64_t id, const char* update, const std::string& value);

  std::filesystem::path file_;
  sqlite3* db_ = nullptr;
  int schema_ = kSchemaVersion;  // the version it was opened at (openAtVersion: an older one)
  std::mutex mutex_;
};

}  // namespace patina::catalog
