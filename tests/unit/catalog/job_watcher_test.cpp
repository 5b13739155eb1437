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

patina::testsupport::PostgresFixture& postgres() {
  static patina::testsupport::PostgresFixture* server = [] {
    auto* pg = new patina::testsupport::PostgresFixture();
    pg->start();
    return pg;
  }();
  return *server;
}

class StopPostgres : public ::testing::Environment {
 public:
  void TearDown() override { postgres().stop(); }
};
const auto* const kStopPostgres = ::testing::AddGlobalTestEnvironment(new StopPostgres);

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
      ASSERT_FALSE(postgres().url().empty()) << "PostgreSQL did not start: " << postgres().error();
      static int counter = 0;
      url_ = postgres().createDatabase("w" + std::to_string(::getpid()) + "_" + std::to_string(++counter));
      ASSERT_FALSE(url_.empty()) << postgres().error();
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
  ASSERT_TRUE(server_side->createModel("igea", "{}", true).isOk());
  auto job = server_side->enqueueJob(1, "{}");
  ASSERT_TRUE(job.isOk());
  patina::server::JobWatcher watcher(*server_side);
  Inbox inbox;
  watcher.subscribe(job->id, [&](const std::string& json) { inbox.push(json); });
  EXPECT_TRUE(inbox.waitFor([](const auto& m) { return m["state"] == "queued"; }));
  ASSERT_TRUE(worker_side->claimJob("w", 60000)->has_value());
  for (double progress : {0.25, 0.5, 0.75}) {
    ASSERT_TRUE(worker_side->heartbeat(job->id, "w", 60000, "buildHierarchy", progress, "[]").isOk());
    EXPECT_TRUE(inbox.waitFor([&](const auto& m) { return m["progress"] == progress; })) << progress;
  }
  ASSERT_TRUE(worker_side->failJob(job->id, "w", "done", false).isOk());
  EXPECT_TRUE(inbox.waitFor([](const auto& m) { return m["state"] == "failed"; }));
  watcher.stop();
}

class JobWatcherPostgresTest : public JobWatcherTest {};
INSTANTIATE_TEST_SUITE_P(Postgres, JobWatcherPostgresTest, ::testing::Values(true),
                         [](const ::testing::TestParamInfo<bool>&) { return "postgresql"; });

TEST_P(JobWatcherPostgresTest, keepsPushingAfterTheDatabaseRestarts) {
  auto server_side = open();
  ASSERT_TRUE(server_side->createModel("igea", "{}", true).isOk());
  auto job = server_side->enqueueJob(1, "{}");
  ASSERT_TRUE(job.isOk());
  patina::server::JobWatcher watcher(*server_side);
  Inbox inbox;
  watcher.subscribe(job->id, [&](const std::string& json) { inbox.push(json); });
  ASSERT_TRUE(inbox.waitFor([](const auto& m) { return m["state"] == "queued"; }));
  ASSERT_TRUE(postgres().restart()) << postgres().error();
  // A worker that reconnects after the restart and cancels: the watcher, reconnected, sees it.
  patina::protocol::Status cancelled = patina::protocol::ioError("not tried");
  for (int i = 0; i < 200 && !cancelled.isOk(); ++i) {
    auto worker_side = patina::catalog::openCatalog(url_);
    if (worker_side.isOk()) cancelled = worker_side.value()->cancelJob(job->id);
    if (!cancelled.isOk()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  ASSERT_TRUE(cancelled.isOk()) << cancelled.toString();
  EXPECT_TRUE(inbox.waitFor([](const auto& m) { return m["state"] == "cancelled"; }));
  watcher.stop();
}

}  // namespace
