// Push of job changes to WebSocket subscribers (JobWatcher).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "patina/catalog/catalog.h"

namespace patina::server {

// Watches the jobs that WebSocket clients subscribed to and calls each subscriber with the job's
// JSON when it changes (state, stage, progress). On a catalog that pushes changes (PostgreSQL
// LISTEN/NOTIFY, JobQueue::jobChangeFeed) it waits on the notifications and re-reads only the
// jobs they name (all of them after the feed reconnects); on SQLite, and while the feed's
// database is unreachable, it polls every 200 ms. Either way a change reaches the client within
// one heartbeat of the worker plus the wait.
class JobWatcher {
 public:
  using Callback = std::function<void(const std::string& job_json)>;
  explicit JobWatcher(catalog::JobQueue& jobs);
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
  catalog::JobQueue& jobs_;
  std::unique_ptr<catalog::JobChangeFeed> feed_;  // nullptr: poll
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
