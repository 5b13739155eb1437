// JobWatcher: re-reads subscribed jobs when the catalog says they changed (or every 200 ms when
// it cannot say) and calls their subscribers on each change.
#include "job_watcher.h"

#include <malloc.h>

#include <chrono>
#include <set>

#include <nlohmann/json.hpp>

#include "routes.h"

namespace patina::server {

JobWatcher::JobWatcher(catalog::JobQueue& jobs) : jobs_(jobs), feed_(jobs.jobChangeFeed()) {
  thread_ = std::thread([this] { run(); });
}

JobWatcher::~JobWatcher() { stop(); }

void JobWatcher::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (feed_) feed_->interrupt();
  if (thread_.joinable()) thread_.join();
}

std::uint64_t JobWatcher::subscribe(std::int64_t job_id, Callback callback) {
  std::lock_guard lock(mutex_);
  std::uint64_t id = next_id_++;
  subscriptions_[id] = Subscription{job_id, std::move(callback), {}};
  wake_.notify_all();
  if (feed_) feed_->interrupt();  // its first state goes out now, not at the next change
  return id;
}

void JobWatcher::unsubscribe(std::uint64_t subscription) {
  std::lock_guard lock(mutex_);
  subscriptions_.erase(subscription);
}

std::size_t JobWatcher::subscriptionCount() {
  std::lock_guard lock(mutex_);
  return subscriptions_.size();
}

void JobWatcher::run() {
  constexpr auto kPollInterval = std::chrono::milliseconds(200);
  constexpr auto kFeedWait = std::chrono::milliseconds(1000);
  std::set<std::int64_t> changed;  // named by the feed since the last round
  bool read_all = true;            // polling, or the feed (re)connected or failed
  std::unique_lock lock(mutex_);
  while (!stop_) {
    std::set<std::int64_t> jobs;
    for (const auto& [id, s] : subscriptions_) {
      // A subscriber that has seen nothing yet gets the current state whatever the feed says.
      if (read_all || changed.contains(s.job_id) || s.last_sent.empty()) jobs.insert(s.job_id);
    }
    changed.clear();
    lock.unlock();
    std::map<std::int64_t, std::string> current;
    for (std::int64_t job : jobs) {
      auto j = jobs_.job(job);
      if (j.isOk()) current[job] = jobJson(*j).dump();
    }
    if (trim_.exchange(false)) ::malloc_trim(0);
    lock.lock();
    for (auto& [id, s] : subscriptions_) {
      auto it = current.find(s.job_id);
      if (it == current.end() || it->second == s.last_sent) continue;
      s.last_sent = it->second;
      s.callback(it->second);
    }
    if (stop_) break;
    if (!feed_) {
      wake_.wait_for(lock, kPollInterval, [&] { return stop_; });
      continue;
    }
    lock.unlock();
    auto changes = feed_->wait(kFeedWait);
    lock.lock();
    if (changes.isOk()) {
      changed.insert(changes->job_ids.begin(), changes->job_ids.end());
      read_all = changes->resync;
    } else {
      // The database is unreachable: poll (each read fails cleanly) until the feed is back.
      read_all = true;
      wake_.wait_for(lock, kPollInterval, [&] { return stop_; });
    }
  }
}

}  // namespace patina::server
