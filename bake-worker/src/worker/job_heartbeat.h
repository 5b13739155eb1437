// A claimed job's heartbeat: one thread that renews the job's lease every heartbeat_ms with the
// progress the runner reports (the bake's stages, a print's fraction), and notices when the
// catalog says the job is no longer this worker's (cancelled through the API, or its lease went
// to another worker after a stall). Shared by the bake and the print runners.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "patina/catalog/catalog.h"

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

}  // namespace patina::bake
