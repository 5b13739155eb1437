// A claimed job's heartbeat: one thread that renews the job's lease every heartbeat_ms with the
// progress the runner reports (the bake's stages, a print's fraction), and notices when the
// catalog says the job is no longer this worker's (cancelled through the API, or its lease went
// to another worker after a stall). Shared by the bake, print and export runners, with the rest
// of their common skeleton: endJob (how a run's end becomes the job's state) and SingleStageJob
// (the staging folder, heartbeat, uploads and end of a one-stage job: a print, an export).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct JobBeat {
  std::string stage;
  double progress = 0;      // [0, 1)
  std::string stages_json;  // protocol::stageRecordsToJson
};

class JobHeartbeat {
 public:
  // Starts beating at once: every `interval_ms`, catalog.heartbeat(job, worker, lease_ms, beat()).
  JobHeartbeat(catalog::JobQueue& queue, std::int64_t job_id, std::string worker, std::int64_t lease_ms,
               std::int64_t interval_ms, std::function<JobBeat()> beat);
  ~JobHeartbeat();  // stop()
  JobHeartbeat(const JobHeartbeat&) = delete;
  JobHeartbeat& operator=(const JobHeartbeat&) = delete;

  // Ends the thread (no beat after it returns); idempotent.
  void stop();
  // True once a heartbeat was refused (failedPrecondition / notFound): stop working on the job
  // and leave it alone. Thread-safe.
  bool lost() const { return lost_.load(); }

 private:
  catalog::JobQueue& queue_;
  const std::int64_t job_id_;
  const std::string worker_;
  const std::int64_t lease_ms_, interval_ms_;
  std::function<JobBeat()> beat_;
  std::atomic<bool> lost_{false};
  std::mutex mutex_;
  std::condition_variable wake_;
  bool finished_ = false;
  std::thread thread_;
};

struct WorkerOptions;  // worker/job_runner.h

// How the end of a claimed job's work becomes the job's state, the same rule for the bake, the
// print and the export runners: work that succeeded while the job was neither lost nor stopped
// is published (`publish`, whose answer is the outcome); a lost job (cancelled through the API,
// or its lease gone to another worker) is left alone; a stopped worker gives the job back
// ("worker stopped before the <what> finished": no attempt spent); otherwise the job fails with
// `result`'s message, retryable when it is an I/O error. Returns an error only when the catalog
// itself failed: a failedPrecondition (the lease went elsewhere: that worker owns the job now) is
// not one.
protocol::Status endJob(catalog::JobQueue& queue, const catalog::Job& job, const std::string& worker,
                        std::string_view what, const protocol::Status& result, bool lost, bool stopped,
                        const std::function<protocol::Status()>& publish);

// The frame of a job with one stage (a print: "print", an export: "export"): its staging folder
// (stagingDir) emptied for it, a heartbeat that reports the stage's fraction and seconds, the
// files it made put through the blob store, and its end (endJob).
class SingleStageJob {
 public:
  SingleStageJob(catalog::Catalog& catalog, const WorkerOptions& options, const catalog::Job& job, std::string stage,
                 const std::atomic<bool>& stop);

  // Empties the staging folder (a killed attempt's leftovers), then starts the clock and the
  // heartbeat. nullopt when it did; otherwise the folder could not be made, the job was failed
  // (retryable) saying so, and the catalog's answer is what the runner returns.
  std::optional<protocol::Status> start();

  const std::filesystem::path& staging() const { return staging_; }
  // The stage's fraction done, as the next heartbeats report it. Thread-safe.
  void progress(double fraction) { fraction_ = fraction; }
  // Cancelled through the API, or the lease lost (a heartbeat was refused). Thread-safe.
  bool lost() const { return heartbeat_ && heartbeat_->lost(); }
  // lost() or the worker told to stop: the work should end. Thread-safe.
  bool cancelled() const { return lost() || stop_.load(); }
  // Seconds since start().
  double seconds() const;
  // The job's stages JSON: the one stage's record, with `metrics` unless they are null.
  std::string stagesJson(double fraction, double seconds, const nlohmann::json& metrics) const;

  // Puts `files` ((key, local file), in this order) through `blobs`, then `complete()`s the job
  // (the catalog transaction that names them). On any failure the files already put are removed:
  // a store failure (disk full, a quota) fails the job ("<stage>: <reason>", retryable when an
  // I/O error) and that is the answer; otherwise `complete`'s answer is.
  protocol::Status putThenComplete(blobstore::BlobStore& blobs,
                                   const std::vector<std::pair<std::string, std::filesystem::path>>& files,
                                   const std::function<protocol::Status()>& complete);

  // Stops the heartbeat, ends the job (endJob with `result`, whose message is the failure's, and
  // `publish`) and removes the staging folder. What the runner returns.
  protocol::Status finish(const protocol::Status& result, const std::function<protocol::Status()>& publish);

 private:
  catalog::Catalog& catalog_;
  const WorkerOptions& options_;
  const catalog::Job& job_;
  const std::string stage_;
  const std::atomic<bool>& stop_;
  const std::filesystem::path staging_;
  std::chrono::steady_clock::time_point started_;
  std::atomic<double> fraction_{0.0};
  std::optional<JobHeartbeat> heartbeat_;
};

}  // namespace patina::bake
