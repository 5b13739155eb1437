// JobWatcher: polls subscribed jobs and calls their subscribers on each change.
#include "job_watcher.h"

#include <malloc.h>

#include <chrono>
#include <set>

#include <nlohmann/json.hpp>

#include "routes.h"

namespace patina::server {

JobWatcher::JobWatcher(catalog::Catalog& catalog) : catalog_(catalog) {
  thread_ = std::thread([this] { run(); });
}

JobWatcher::~JobWatcher() { stop(); }

void JobWatcher::stop() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

std::uint64_t JobWatcher::subscribe(std::int64_t job_id, Callback callback) {
  std::lock_guard lock(mutex_);
  std::uint64_t id = next_id_++;
  subscriptions_[id] = Subscription{job_id, std::move(callback), {}};
  wake_.notify_all();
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
  std::unique_lock lock(mutex_);
  while (!stop_) {
    std::set<std::int64_t> jobs;
    for (const auto& [id, s] : subscriptions_) jobs.insert(s.job_id);
    lock.unlock();
    std::map<std::int64_t, std::string> current;
    for (std::int64_t job : jobs) {
      auto j = catalog_.job(job);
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
    wake_.wait_for(lock, std::chrono::milliseconds(200), [&] { return stop_; });
  }
}

}  // namespace patina::server
