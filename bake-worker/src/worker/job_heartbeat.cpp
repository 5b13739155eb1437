// JobHeartbeat, endJob, SingleStageJob: see job_heartbeat.h.
#include "worker/job_heartbeat.h"

#include <algorithm>
#include <chrono>
#include <utility>

#include "patina/protocol/stage_report.h"
#include "worker/job_runner.h"

namespace patina::bake {

using protocol::Status;
namespace fs = std::filesystem;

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

Status endJob(catalog::JobQueue& queue, const catalog::Job& job, const std::string& worker, std::string_view what,
              const Status& result, bool lost, bool stopped, const std::function<Status()>& publish) {
  Status outcome = Status::ok();
  if (result.isOk() && !lost && !stopped) {
    outcome = publish();
  } else if (lost) {
    // Cancelled, or another worker owns it now: leave the job alone.
  } else if (stopped) {
    // Told to stop (a server stop): not the job's fault, so it does not cost an attempt.
    std::string reason = "worker stopped before the ";
    reason.append(what).append(" finished");
    outcome = queue.requeueJob(job.id, worker, reason);
  } else {
    outcome = queue.failJob(job.id, worker, result.message(), result.code() == protocol::StatusCode::kIoError);
  }
  if (!outcome.isOk() && outcome.code() != protocol::StatusCode::kFailedPrecondition) return outcome;
  return Status::ok();
}

SingleStageJob::SingleStageJob(catalog::Catalog& catalog, const WorkerOptions& options, const catalog::Job& job,
                               std::string stage, const std::atomic<bool>& stop)
    : catalog_(catalog), options_(options), job_(job), stage_(std::move(stage)), stop_(stop),
      staging_(stagingDir(job, options)) {}

std::optional<Status> SingleStageJob::start() {
  std::error_code ec;
  fs::remove_all(staging_, ec);  // a killed attempt's leftovers
  fs::create_directories(staging_, ec);
  if (ec) {
    return catalog_.failJob(job_.id, options_.worker_id,
                            "job " + std::to_string(job_.id) + ": cannot create " + staging_.string(), true);
  }
  started_ = std::chrono::steady_clock::now();
  heartbeat_.emplace(catalog_, job_.id, options_.worker_id, options_.lease_ms, options_.heartbeat_ms, [this] {
    const double f = fraction_.load();
    return JobBeat{stage_, std::min(f, 0.999), stagesJson(f, seconds(), nlohmann::json())};
  });
  return std::nullopt;
}

double SingleStageJob::seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count();
}

std::string SingleStageJob::stagesJson(double fraction, double seconds, const nlohmann::json& metrics) const {
  std::vector<protocol::StageRecord> records = {{stage_, fraction, seconds, std::nullopt, std::nullopt}};
  if (!metrics.is_null()) records[0].metrics = metrics;
  return protocol::stageRecordsToJson(records).dump();
}

Status SingleStageJob::putThenComplete(blobstore::BlobStore& blobs,
                                       const std::vector<std::pair<std::string, fs::path>>& files,
                                       const std::function<Status()>& complete) {
  std::vector<std::string> put;
  Status stored = Status::ok();
  for (const auto& [key, file] : files) {
    stored = blobs.putFile(key, file);
    if (!stored.isOk()) break;
    put.push_back(key);
  }
  Status completed = stored.isOk() ? complete() : stored;
  if (completed.isOk()) return completed;
  for (const std::string& key : put) (void)blobs.remove(key);
  // A store failure fails the job with the reason; a catalog answer (the lease went elsewhere:
  // that worker owns the job now) is passed on.
  if (!stored.isOk()) {
    return catalog_.failJob(job_.id, options_.worker_id, stage_ + ": " + stored.message(),
                            stored.code() == protocol::StatusCode::kIoError);
  }
  return completed;
}

Status SingleStageJob::finish(const Status& result, const std::function<Status()>& publish) {
  if (heartbeat_) heartbeat_->stop();
  Status outcome = endJob(catalog_, job_, options_.worker_id, stage_, result, lost(), stop_.load(), publish);
  std::error_code ec;
  fs::remove_all(staging_, ec);
  return outcome;
}

}  // namespace patina::bake
