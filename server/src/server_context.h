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

// Whole answers to GET requests for immutable URLs (a published version's index and its chunks),
// ready to write: the serialized status line and header fields, and the body, shared with the
// version cache where it is a chunk. An entry is made from what the route itself answered
// (finalized, keep-alive), so the bytes are exactly the route's; only 200 answers to requests
// without a token, Range or conditional header are kept, looked up by decoded path and by
// whether the client accepts gzip (the only request header those answers depend on). Published
// versions never change and a model's visibility is fixed, so an entry never goes stale; a
// version published later has other URLs. Past the byte budget nothing more is kept (those
// requests take the route as before). Thread-safe.
class ImmutableResponseCache {
 public:
  struct Entry {
    std::string head;                          // status line, header fields, empty line
    std::shared_ptr<const std::string> body;   // the whole body
  };
  explicit ImmutableResponseCache(std::size_t budget_bytes) : budget_(budget_bytes) {}
  std::shared_ptr<const Entry> find(std::string_view path, bool gzip) const;
  // Keeps `response` (already finalized) under (path, gzip); `body` holds its body bytes.
  void insert(std::string_view path, bool gzip, const Response& response, std::shared_ptr<const std::string> body);

 private:
  struct KeyHash {
    using is_transparent = void;
    std::size_t operator()(std::string_view key) const { return std::hash<std::string_view>{}(key); }
  };
  mutable std::shared_mutex mutex_;
  std::unordered_map<std::string, std::shared_ptr<const Entry>, KeyHash, std::equal_to<>> entries_;
  std::size_t budget_;
  std::size_t bytes_ = 0;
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
  std::unique_ptr<ImmutableResponseCache> responses;
  // The routes whose GET answers may be kept in `responses` (index.json and chunks).
  const Route* index_route = nullptr;
  const Route* chunk_route = nullptr;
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
