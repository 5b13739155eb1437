// What every session and route shares: options, the catalog, the cache of open published
// versions, the job watcher that feeds WebSocket subscribers, and connection bookkeeping.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <shared_mutex>
#include <string>
#include <thread>
#include <unordered_map>

#include "patina/catalog/catalog.h"
#include "patina/catalog/model_file.h"
#include "routes.h"
#include "server.h"

namespace patina::server {

// One published version, opened once and kept: index (and its gzip), ETag, and chunks cached
// in memory up to a byte budget shared by all versions.
struct OpenVersion {
  std::int64_t model_id = 0;
  int number = 0;
  bool is_public = true;  // the model's visibility (not changeable through the API)
  std::unique_ptr<catalog::ModelFile> file;
  std::string index_etag;
  std::string index_gzip;
  std::shared_mutex chunks_mutex;
  std::unordered_map<std::int64_t, catalog::Chunk> chunks;
};

class VersionCache {
 public:
  explicit VersionCache(std::size_t chunk_budget_bytes) : budget_(chunk_budget_bytes) {}
  // The version `number` of `model_id`, opened from DATA/<path>.
  protocol::StatusOr<std::shared_ptr<OpenVersion>> get(catalog::Catalog& catalog,
                                                       const std::filesystem::path& data_dir,
                                                       std::int64_t model_id, int number);
  protocol::StatusOr<catalog::Chunk> chunk(OpenVersion& version, std::int64_t node_id);

 private:
  std::mutex mutex_;
  std::map<std::pair<std::int64_t, int>, std::shared_ptr<OpenVersion>> versions_;
  std::size_t budget_;
  std::atomic<std::size_t> cached_bytes_{0};
};

// Polls the catalog for jobs that WebSocket clients subscribed to and calls each subscriber
// with the job's JSON when it changes (state, stage, progress): a change reaches the client
// within the poll interval (200 ms) plus one heartbeat of the worker.
class JobWatcher {
 public:
  using Callback = std::function<void(const std::string& job_json)>;
  explicit JobWatcher(catalog::Catalog& catalog);
  ~JobWatcher();
  // Returns a subscription id; the callback runs on the watcher's thread.
  std::uint64_t subscribe(std::int64_t job_id, Callback callback);
  void unsubscribe(std::uint64_t subscription);
  void stop();
  std::size_t subscriptionCount();
  // Asks the watcher thread to hand freed heap back to the OS (malloc_trim) on its next round:
  // called when sessions end, so memory returns to baseline after a burst of clients.
  void requestTrim() { trim_ = true; }

 private:
  void run();
  catalog::Catalog& catalog_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false;
  std::uint64_t next_id_ = 1;
  struct Subscription {
    std::int64_t job_id;
    Callback callback;
    std::string last_sent;
  };
  std::map<std::uint64_t, Subscription> subscriptions_;
  std::atomic<bool> trim_{false};
  std::thread thread_;
};

struct ServerContext {
  ServerOptions options;
  std::unique_ptr<catalog::Catalog> catalog;
  std::unique_ptr<VersionCache> versions;
  std::unique_ptr<JobWatcher> jobs;
  Router router;
  std::filesystem::path web_root;  // canonical, may be empty when absent
  std::atomic<int> connections{0};
  std::atomic<bool> shutting_down{false};
  // Sessions register a closer so shutdown can end idle keep-alive connections.
  std::mutex sessions_mutex;
  std::uint64_t next_session = 1;
  std::map<std::uint64_t, std::function<void()>> idle_closers;
};

// The job as the API shows it (GET /api/jobs/{job}, WebSocket "job" messages).
nlohmann::json jobJson(const catalog::Job& job);

}  // namespace patina::server
