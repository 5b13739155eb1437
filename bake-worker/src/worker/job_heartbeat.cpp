// JobHeartbeat: see job_heartbeat.h.
#include "worker/job_heartbeat.h"

#include <chrono>
#include <utility>

namespace patina::bake {

JobHeartbeat::JobHeartbeat(catalog::JobQueue& queue, std::int64_t job_id, std::string worker, std::int64_t lease_ms,
                           std::int64_t interval_ms, std::function<JobBeat()> beat)
    : queue_(queue), job_id_(job_id), worker_(std::move(worker)), lease_ms_(lease_ms), interval_ms_(interval_ms),
      beat_(std::move(beat)) {
  thread_ = std::thread([this] {
    std::unique_lock lock(mutex_);
    while (!finished_) {
      wake_.wait_for(lock, std::chrono::milliseconds(interval_ms_), [this] { return finished_; });
      if (finished_) break;
      const JobBeat b = beat_();
      const protocol::Status status = queue_.heartbeat(job_id_, worker_, lease_ms_, b.stage, b.progress, b.stages_json);
      if (status.code() == protocol::StatusCode::kFailedPrecondition ||
          status.code() == protocol::StatusCode::kNotFound) {
        lost_ = true;
      }
    }
  });
}

JobHeartbeat::~JobHeartbeat() { stop(); }

void JobHeartbeat::stop() {
  {
    std::lock_guard lock(mutex_);
    finished_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

}  // namespace patina::bake
