// The server's JobWatcher on both catalogs (server/src/job_watcher.h): on SQLite it polls, on
// PostgreSQL it waits on LISTEN/NOTIFY; either way each subscriber sees every state it waits
// for, and on PostgreSQL it keeps doing so after the database restarts.
#include "job_watcher.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/catalog/catalog.h"
#include "postgres_fixture.h"

namespace fs = std::filesystem;
using patina::catalog::Catalog;

namespace {

// One PostgreSQL server per test process, a database per test (tests/support/postgres_fixture.h).
using patina::testsupport::freshDatabase;
using patina::testsupport::sharedPostgres;

// What a subscriber has been sent, and a wait for a message that satisfies a predicate.
class Inbox {
 public:
  void push(const std::string& job_json) {
    std::lock_guard lock(mutex_);
    messages_.push_back(nlohmann::json::parse(job_json));
    arrived_.notify_all();
  }
  // True once some message satisfies `want` (waiting at most `limit`, generous: no timing is
  // asserted, the bound only keeps a broken watcher from hanging the test).
  template <typename Want>
  bool waitFor(Want want, std::chrono::seconds limit = std::chrono::seconds(30)) {
    std::unique_lock lock(mutex_);
    return arrived_.wait_for(lock, limit, [&] {
      for (const auto& m : messages_) {
        if (want(m)) return true;
      }
      return false;
    });
  }

 private:
  std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<nlohmann::json> messages_;
};

class JobWatcherTest : public ::testing::TestWithParam<bool> {
 protected:
  void SetUp() override {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    if (GetParam()) {
      url_ = freshDatabase("w");
      ASSERT_FALSE(url_.empty()) << "no PostgreSQL database: " << sharedPostgres().error();
    } else {
      file_ = fs::temp_directory_path() / ("patina-watcher-" + std::to_string(::getpid()) + ".sqlite");
      url_ = "sqlite:" + file_.string();
    }
  }
  void TearDown() override {
    if (!file_.empty()) {
      fs::remove(file_);
      fs::remove(fs::path(file_.string() + "-wal"));
      fs::remove(fs::path(file_.string() + "-shm"));
    }
  }
  std::unique_ptr<Catalog> open() {
    auto opened = patina::catalog::openCatalog(url_);
    EXPECT_TRUE(opened.isOk()) << opened.status().toString();
    return std::move(opened).value();
  }
  // A model and a queued job in `catalog`, with `watcher` sending the job's changes to `inbox`;
  // the job's id once the inbox has seen it queued, 0 when it did not.
  static std::int64_t watchNewJob(Catalog& catalog, patina::server::JobWatcher& watcher, Inbox& inbox) {
    EXPECT_TRUE(catalog.createModel("igea", "{}", true).isOk());
    auto job = catalog.enqueueJob(1, "{}");
    if (!job.isOk()) return 0;
    watcher.subscribe(job->id, [&inbox](const std::string& json) { inbox.push(json); });
    return inbox.waitFor([](const auto& m) { return m["state"] == "queued"; }) ? job->id : 0;
  }
  std::string url_;
  fs::path file_;
};

INSTANTIATE_TEST_SUITE_P(Backends, JobWatcherTest, ::testing::Values(false, true),
                         [](const ::testing::TestParamInfo<bool>& info) {
                           return info.param ? "postgresql" : "sqlite";
                         });

TEST_P(JobWatcherTest, subscriberSeesEveryChangeAWorkerWrites) {
  auto server_side = open();
  auto worker_side = open();  // another connection, as a patina-bake process has
  patina::server::JobWatcher watcher(*server_side);
  Inbox inbox;
  std::int64_t job = watchNewJob(*server_side, watcher, inbox);
  ASSERT_NE(job, 0) << "the subscriber did not see the job queued";
  ASSERT_TRUE(worker_side->claimJob("w", 60000)->has_value());
  for (double progress : {0.25, 0.5, 0.75}) {
    ASSERT_TRUE(worker_side->heartbeat(job, "w", 60000, "buildHierarchy", progress, "[]").isOk());
    EXPECT_TRUE(inbox.waitFor([&](const auto& m) { return m["progress"] == progress; })) << progress;
  }
  ASSERT_TRUE(worker_side->failJob(job, "w", "done", false).isOk());
  EXPECT_TRUE(inbox.waitFor([](const auto& m) { return m["state"] == "failed"; }));
  watcher.stop();
}

class JobWatcherPostgresTest : public JobWatcherTest {};
INSTANTIATE_TEST_SUITE_P(Postgres, JobWatcherPostgresTest, ::testing::Values(true),
                         [](const ::testing::TestParamInfo<bool>&) { return "postgresql"; });

TEST_P(JobWatcherPostgresTest, keepsPushingAfterTheDatabaseRestarts) {
  auto server_side = open();
  patina::server::JobWatcher watcher(*server_side);
  Inbox inbox;
  std::int64_t job = watchNewJob(*server_side, watcher, inbox);
  ASSERT_NE(job, 0) << "the subscriber did not see the job queued";
  ASSERT_TRUE(sharedPostgres().restart()) << sharedPostgres().error();
  // A worker that reconnects after the restart and cancels: the watcher, reconnected, sees it.
  patina::protocol::Status cancelled = patina::protocol::ioError("not tried");
  for (int i = 0; i < 200 && !cancelled.isOk(); ++i) {
    auto worker_side = patina::catalog::openCatalog(url_);
    if (worker_side.isOk()) cancelled = worker_side.value()->cancelJob(job);
    if (!cancelled.isOk()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(cancelled.isOk()) << cancelled.toString();
  EXPECT_TRUE(inbox.waitFor([](const auto& m) { return m["state"] == "cancelled"; }));
  watcher.stop();
}

}  // namespace
