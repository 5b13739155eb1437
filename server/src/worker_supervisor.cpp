#include "worker_supervisor.h"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <iostream>

extern char** environ;

namespace patina::server {

using Clock = std::chrono::steady_clock;

WorkerSupervisor::WorkerSupervisor(std::filesystem::path binary, std::filesystem::path data_dir, int count,
                                   std::vector<std::string> extra_args)
    : binary_(std::move(binary)), data_dir_(std::move(data_dir)), count_(count), extra_args_(std::move(extra_args)) {}

WorkerSupervisor::~WorkerSupervisor() {
  stop();
  wait();
}

pid_t WorkerSupervisor::spawn() {
  std::vector<std::string> args = {binary_.string(), "--data", data_dir_.string(), "--exit-with-parent"};
  args.insert(args.end(), extra_args_.begin(), extra_args_.end());
  std::vector<char*> argv;
  argv.reserve(args.size() + 1);
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The server blocks SIGTERM/SIGINT (it sigwait()s for them); workers must not inherit that.
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);
  // Only stdio: every other descriptor (the listener, client sockets, catalog and upload files)
  // is closed in the child, whether or not it was marked close-on-exec (a socket accepted on
  // another thread may not be marked yet).
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  pid_t pid = 0;
  int rc = posix_spawn(&pid, binary_.c_str(), &actions, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) {
    std::cerr << "patina-server: cannot start " << binary_ << ": " << std::strerror(rc) << "\n";
    return -1;
  }
  return pid;
}

void WorkerSupervisor::start() {
  thread_ = std::thread([this] { run(); });
}

std::vector<pid_t> WorkerSupervisor::pids() {
  std::lock_guard lock(mutex_);
  return pids_;
}

void WorkerSupervisor::run() {
  struct Slot {
    pid_t pid = -1;
    Clock::time_point started;
    Clock::time_point next_start;
    std::chrono::milliseconds backoff{500};
  };
  std::vector<Slot> slots(static_cast<std::size_t>(count_));
  auto publish = [&] {
    std::lock_guard lock(mutex_);
    pids_.clear();
    for (auto& s : slots)
      if (s.pid > 0) pids_.push_back(s.pid);
  };
  for (;;) {
    {
      std::lock_guard lock(mutex_);
      if (stopping_) break;
    }
    auto now = Clock::now();
    for (auto& s : slots) {
      if (s.pid <= 0 && now >= s.next_start) {
        s.pid = spawn();
        s.started = now;
        if (s.pid <= 0) {
          s.next_start = now + s.backoff;
          s.backoff = std::min(s.backoff * 2, std::chrono::milliseconds(30000));
        }
      }
    }
    publish();
    // Reap exited workers.
    for (auto& s : slots) {
      if (s.pid <= 0) continue;
      int status = 0;
      pid_t r = ::waitpid(s.pid, &status, WNOHANG);
      if (r == s.pid) {
        bool ran_long = Clock::now() - s.started > std::chrono::seconds(60);
        if (ran_long) s.backoff = std::chrono::milliseconds(500);
        std::cerr << "patina-server: worker " << s.pid << " exited ("
                  << (WIFSIGNALED(status) ? "signal " + std::to_string(WTERMSIG(status))
                                          : "code " + std::to_string(WEXITSTATUS(status)))
                  << "), restarting in " << s.backoff.count() << " ms\n";
        s.pid = -1;
        s.next_start = Clock::now() + s.backoff;
        s.backoff = std::min(s.backoff * 2, std::chrono::milliseconds(30000));
        ++restarts_;
      }
    }
    publish();
    std::unique_lock lock(mutex_);
    wake_.wait_for(lock, std::chrono::milliseconds(100), [&] { return stopping_; });
  }
  // Shutdown: SIGTERM, then SIGKILL after 5 s.
  for (auto& s : slots)
    if (s.pid > 0) ::kill(s.pid, SIGTERM);
  auto deadline = Clock::now() + std::chrono::seconds(5);
  for (auto& s : slots) {
    while (s.pid > 0) {
      int status = 0;
      pid_t r = ::waitpid(s.pid, &status, WNOHANG);
      if (r == s.pid || r < 0) {
        s.pid = -1;
        break;
      }
      if (Clock::now() > deadline) {
        ::kill(s.pid, SIGKILL);
        ::waitpid(s.pid, &status, 0);
        s.pid = -1;
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  publish();
}

void WorkerSupervisor::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
}

void WorkerSupervisor::wait() {
  if (thread_.joinable()) thread_.join();
}

}  // namespace patina::server
