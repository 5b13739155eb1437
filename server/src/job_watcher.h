// Push of job changes to WebSocket subscribers (JobWatcher).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>

#include "patina/catalog/catalog.h"

namespace patina::server {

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

}  // namespace patina::server
