// `patina-server --workers N`: keeps N `patina-bake --data DIR` processes running. A worker
// that exits or crashes is restarted after a backoff (0.5 s doubling to 30 s, reset once a
// worker has run for a minute). Jobs need no hand-over: a dead worker's lease expires in the
// catalog and any worker retries the job. stop() sends SIGTERM, then SIGKILL after 5 s.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace patina::server {

class WorkerSupervisor {
 public:
  WorkerSupervisor(std::filesystem::path binary, std::filesystem::path data_dir, int count,
                   std::vector<std::string> extra_args);
  ~WorkerSupervisor();
  void start();
  void stop();
  void wait();
  std::vector<pid_t> pids();  // the live workers (tests kill them)
  int restarts() const { return restarts_.load(); }

 private:
  pid_t spawn();
  void run();

  std::filesystem::path binary_;
  std::filesystem::path data_dir_;
  int count_;
  std::vector<std::string> extra_args_;
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stopping_ = false;
  std::vector<pid_t> pids_;
  std::atomic<int> restarts_{0};
  std::thread thread_;
};

}  // namespace patina::server
