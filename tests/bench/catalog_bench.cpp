// Job claims per second with 3 concurrent worker processes, on SQLite and on PostgreSQL, in one
// run (issue 13; results in docs/benchmarks.md). Each worker process opens its own catalog and
// loops claim → heartbeat → finish (failJob, not retryable: the cheapest final state) until the
// queue is empty, like patina-bake's loop without the bake. PostgreSQL is a real server started
// in a temp dir by tests/support/postgres_fixture.h.
//
//   build/bench/catalog_bench [jobs=3000] [workers=3]
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "patina/catalog/catalog.h"
#include "postgres_fixture.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Result {
  double seconds = 0;
  int claimed = 0;
  bool ok = false;
};

// Runs one worker's loop in this (child) process; exit code = claims made (capped) or 255.
[[noreturn]] void workerProcess(const std::string& url, int index, int write_fd) {
  auto opened = patina::catalog::openCatalog(url);
  if (!opened.isOk()) {
    std::fprintf(stderr, "worker %d: %s\n", index, opened.status().toString().c_str());
    ::_exit(255);
  }
  auto& catalog = *opened.value();
  std::string worker = "bench-" + std::to_string(index);
  int claims = 0;
  for (;;) {
    auto job = catalog.claimJob(worker, 60000);
    if (!job.isOk()) {
      std::fprintf(stderr, "worker %d: %s\n", index, job.status().toString().c_str());
      ::_exit(255);
    }
    if (!job->has_value()) break;
    ++claims;
    if (!catalog.heartbeat((*job)->id, worker, 60000, "bench", 0.5, "[]").isOk()) ::_exit(255);
    if (!catalog.failJob((*job)->id, worker, "bench done", false).isOk()) ::_exit(255);
  }
  [[maybe_unused]] auto n = ::write(write_fd, &claims, sizeof(claims));
  ::_exit(0);
}

Result run(const std::string& url, int jobs, int workers) {
  Result result;
  {
    auto opened = patina::catalog::openCatalog(url);
    if (!opened.isOk()) {
      std::fprintf(stderr, "%s\n", opened.status().toString().c_str());
      return result;
    }
    auto& catalog = *opened.value();
    if (!catalog.createModel("bench", "{}", true).isOk()) return result;
    for (int i = 0; i < jobs; ++i) {
      if (!catalog.enqueueJob(1, "{}").isOk()) return result;
    }
  }
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) return result;
  auto start = Clock::now();
  std::vector<pid_t> children;
  for (int w = 0; w < workers; ++w) {
    pid_t pid = ::fork();
    if (pid == 0) workerProcess(url, w, pipe_fds[1]);
    children.push_back(pid);
  }
  result.ok = true;
  for (pid_t pid : children) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) result.ok = false;
  }
  result.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  ::close(pipe_fds[1]);
  int claims = 0;
  while (::read(pipe_fds[0], &claims, sizeof(claims)) == sizeof(claims)) result.claimed += claims;
  ::close(pipe_fds[0]);
  return result;
}

}  // namespace

int main(int argc, char** argv) {
  int jobs = argc > 1 ? std::atoi(argv[1]) : 3000;
  int workers = argc > 2 ? std::atoi(argv[2]) : 3;
  fs::path dir = fs::temp_directory_path() / ("patina-catalog-bench-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  patina::testsupport::PostgresFixture pg;
  std::string pg_url = pg.start();
  if (pg_url.empty()) {
    std::fprintf(stderr, "PostgreSQL did not start: %s\n", pg.error().c_str());
    return 1;
  }
  std::string pg_db = pg.createDatabase("bench");
  struct Row {
    const char* name;
    std::string url;
  };
  std::vector<Row> rows = {{"sqlite (WAL, one file)", "sqlite:" + (dir / "patina.sqlite").string()},
                           {"postgresql 15 (loopback TCP)", pg_db}};
  std::printf("%d jobs, %d worker processes; each claim = claimJob + heartbeat + failJob\n", jobs, workers);
  std::printf("| catalog | jobs claimed | seconds | claims/s |\n|---|---:|---:|---:|\n");
  int rc = 0;
  for (const Row& row : rows) {
    Result r = run(row.url, jobs, workers);
    if (!r.ok || r.claimed != jobs) {
      std::fprintf(stderr, "%s: failed (claimed %d of %d)\n", row.name, r.claimed, jobs);
      rc = 1;
    }
    std::printf("| %s | %d | %.2f | %.0f |\n", row.name, r.claimed, r.seconds, r.claimed / r.seconds);
  }
  pg.stop();
  fs::remove_all(dir);
  return rc;
}
