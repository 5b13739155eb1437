// Random kills (issue 19 item 6): SIGKILL of patina-server and of its patina-bake workers at
// random points of an upload (tus PATCH, whole-file PUT), of a bake (each stage) and of its
// publish, many times over one data directory. After each kill the server is restarted (the
// supervisor respawns a killed worker by itself) and the work finishes; then:
//  - the catalog is consistent with the files (checkDataDir: every version's index and pack
//    whole, every upload's blob there and hashing to its name, no job with two versions);
//  - once a worker has claimed a job since (its sweep runs at each claim; the workers here use
//    --orphan-grace-ms 0, safe because this test never writes while a worker claims), no orphan
//    and no temporary is left in the data directory;
//  - each killed bake was published exactly once (done, one version row naming its job) or not at
//    all (failed, no row);
//  - each tus upload is complete with the hash of the bytes sent, or partial at an offset no
//    larger than what was sent and resumable: the run resumes every one and checks its hash.
//
// ctest runs 16 kills; `kill_test --kills 60` is the run recorded in docs/benchmarks.md.
#include <gtest/gtest.h>

#include <iostream>
#include <optional>
#include <random>

#include "soak_support.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using namespace patina::soak;

namespace {

int g_kills = 16;
unsigned g_seed = 19;

struct TusUpload {
  std::string id;
  std::string bytes;
};

class KillTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "kill staff")->first;
    start();
  }

  // A graceful stop: the server stops its workers before it exits, so none writes into the data
  // directory after TempDir removed it.
  void TearDown() override { server_.stop(SIGTERM); }

  void start() { startFaultServer(server_, dir_.path()); }

  pid_t waitForWorker() {
    for (int i = 0; i < 1000; ++i) {
      auto workers = workerPids(server_);
      if (workers.size() == 1) return workers[0];
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

  void killServer(bool with_workers) {
    std::vector<pid_t> workers = workerPids(server_);
    if (with_workers) {
      for (pid_t w : workers) {
        if (::kill(w, SIGKILL) == 0) ++kills_;
      }
    }
    server_.stop(SIGKILL);
    ++kills_;
    // A worker left behind stops on its parent's death (SIGTERM) and gives its job back; wait
    // until it is gone so the next server's worker is the only one.
    for (pid_t w : workers) {
      for (int i = 0; i < 1000 && ::kill(w, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    start();
  }

  std::int64_t createModel(const std::string& name) { return patina::soak::createModel(server_, staff_, name); }

  std::string randomBytes(std::size_t n) {
    std::string s(n, '\0');
    for (auto& c : s) c = static_cast<char>(rng_());
    return s;
  }

  std::size_t uploadRows() { return queryRows(dir_.path(), "SELECT id FROM uploads").size(); }

  // A raw request that sent its head and `part` of its body and stays open.
  std::unique_ptr<tcp::socket> sendPart(const std::string& head, const std::string& part) {
    auto socket = std::make_unique<tcp::socket>(ioc_);
    socket->connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
    boost::system::error_code ec;
    net::write(*socket, net::buffer(head + part), ec);
    return socket;
  }

  // The server killed while a tus PATCH streams (a random part sent, a random pause); after the
  // restart the upload is partial at an offset no larger than what was sent, or complete.
  void serverKilledMidTusPatch() {
    TusUpload upload;
    upload.bytes = randomBytes((1u << 20) + rng_() % (9u << 20));
    auto created = httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                               tusHeaders(staff_, {{"Upload-Length", std::to_string(upload.bytes.size())}}));
    ASSERT_EQ(created.status, 201) << created.body;
    upload.id = created.json()["id"];
    const std::size_t part = 1 + rng_() % (upload.bytes.size() - 1);
    auto socket =
        sendPart("PATCH /api/uploads/" + upload.id + " HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
                     "\r\nTus-Resumable: 1.0.0\r\nUpload-Offset: 0\r\nContent-Type: "
                     "application/offset+octet-stream\r\nContent-Length: " +
                     std::to_string(upload.bytes.size()) + "\r\n\r\n",
                 upload.bytes.substr(0, part));
    std::this_thread::sleep_for(std::chrono::milliseconds(rng_() % 200));
    killServer(rng_() % 2 == 0);
    socket.reset();
    auto head = httpRequest(server_.port(), http::verb::head, "/api/uploads/" + upload.id, "", tusHeaders(staff_));
    ASSERT_EQ(head.status, 200);
    EXPECT_LE(std::stoull(head.header("upload-offset")), part) << "more recorded than was sent";
    // Half are resumed now, the others at the end of the run.
    if (rng_() % 2) resume(upload);
    tus_.push_back(std::move(upload));
  }

  // Resumes a tus upload from its stored offset to the end and checks the result's hash.
  void resume(const TusUpload& upload) {
    auto head = httpRequest(server_.port(), http::verb::head, "/api/uploads/" + upload.id, "", tusHeaders(staff_));
    ASSERT_EQ(head.status, 200) << upload.id;
    const std::size_t offset = std::stoull(head.header("upload-offset"));
    ASSERT_LE(offset, upload.bytes.size());
    if (offset < upload.bytes.size()) {
      auto rest = httpRequest(
          server_.port(), http::verb::patch, "/api/uploads/" + upload.id, upload.bytes.substr(offset),
          tusHeaders(staff_,
                     {{"Upload-Offset", std::to_string(offset)}, {"Content-Type", "application/offset+octet-stream"}}));
      ASSERT_EQ(rest.status, 204) << upload.id << ": " << rest.body;
    }
    const auto row = queryRows(dir_.path(), "SELECT state, sha256 FROM uploads WHERE id = '" + upload.id + "'");
    ASSERT_EQ(row.size(), 1u) << upload.id;
    ASSERT_EQ(row[0][0], "complete") << upload.id;
    EXPECT_EQ(row[0][1], patina::catalog::sha256Hex(upload.bytes)) << "upload " << upload.id;
    EXPECT_EQ(readFile(dir_.path() / "uploads" / row[0][1]), upload.bytes) << "upload " << upload.id;
  }

  // The server killed while a whole-file PUT streams: no upload is recorded, no job queued.
  void serverKilledMidPut() {
    const std::int64_t model = createModel("put " + std::to_string(iteration_));
    const std::size_t rows = uploadRows();
    const std::string body = randomBytes((512u << 10) + rng_() % (4u << 20));
    auto socket = sendPart(
        "PUT /api/models/" + std::to_string(model) +
            "/mesh?filename=cut.ply HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
            "\r\nContent-Type: application/octet-stream\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n",
        body.substr(0, rng_() % body.size()));
    std::this_thread::sleep_for(std::chrono::milliseconds(rng_() % 200));
    killServer(rng_() % 2 == 0);
    socket.reset();
    EXPECT_EQ(uploadRows(), rows) << "a cut-off PUT was recorded";
    auto m = httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model), "", bearer(staff_));
    EXPECT_TRUE(m.json()["job"].is_null()) << "a cut-off PUT queued a bake: " << m.body;
  }

  // A bake killed at a random point: `victim` 0 the worker, 1 the server (its worker stops on
  // the parent's death), 2 both. The kill lands at a random time between the job's start and
  // the expected end of its bake (the last bake's duration), so in any stage, publish included;
  // a bake that ends first is not a kill and is not counted.
  void bakeKilled(int victim) {
    const auto [model, job] = queueBake();
    const auto started = waitUntilRunning(job);
    if (!started) {
      finishBake(model, job);
      return;
    }
    const auto at = *started + std::chrono::milliseconds(rng_() % std::max<long long>(1, last_bake_ms_));
    std::string stage;
    while (std::chrono::steady_clock::now() < at) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    json state =
        httpRequest(server_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", bearer(staff_)).json();
    if (state.value("state", "") != "running") {
      ++missed_;
    } else {
      stage = state.value("stage", "");
      if (victim == 0) {
        pid_t worker = waitForWorker();
        if (worker > 0 && ::kill(worker, SIGKILL) == 0) ++kills_;
      } else {
        killServer(victim == 2);
      }
      ++killed_stage_[stage.empty() ? "claimed" : stage];
    }
    const auto took = finishBake(model, job);
    if (stage.empty() && took > 0) last_bake_ms_ = took;  // a bake left alone: how long one takes
  }

  // A worker that dies by itself (PATINA_FAILPOINT: SIGKILL) between the publish's steps or
  // halfway through writing a bake-cache entry; the server, started with the failpoint armed, is
  // then killed too and restarted without it, so the retry runs to the end.
  void workerDiesAtFailpoint() {
    static const char* kPoints[] = {"publish.afterBlobs", "publish.afterCommit", "bakeCache.midWrite"};
    const std::string point = kPoints[rng_() % 3];
    server_.stop(SIGKILL);
    ::setenv("PATINA_FAILPOINT", point.c_str(), 1);
    start();
    ::unsetenv("PATINA_FAILPOINT");
    const pid_t first = waitForWorker();
    const auto [model, job] = queueBake();
    // The worker dies at the failpoint (after the commit the job is already done then).
    bool died = false;
    std::optional<std::chrono::steady_clock::time_point> ended;
    for (int i = 0; i < 6000 && !died; ++i) {
      auto workers = workerPids(server_);
      died = ::kill(first, 0) != 0 || (workers.size() == 1 && workers[0] != first);
      if (died) break;
      json state =
          httpRequest(server_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", bearer(staff_)).json();
      const std::string s = state.value("state", "");
      if (!ended && s != "running" && s != "queued") ended = std::chrono::steady_clock::now();
      if (ended && std::chrono::steady_clock::now() - *ended > std::chrono::seconds(3)) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_TRUE(died) << "the worker did not die at " << point;
    if (died) {
      ++kills_;
      ++killed_stage_["failpoint " + point];
    }
    killServer(false);
    // Killed after its commit, the worker leaves a done job and its scratch: no retry claims the
    // job, so the sweep of the next claim removes the scratch (checked after the next bake).
    finishBake(model, job, point != "publish.afterCommit");
  }

  // A new model with a generated relief PUT: the model and its bake job.
  std::pair<std::int64_t, std::int64_t> queueBake() {
    const std::int64_t model = createModel("bake " + std::to_string(iteration_));
    const std::string mesh = generatedPly(dir_.path(), "relief", 20000 + rng_() % 40000, iteration_ + 1);
    auto put = httpRequest(server_.port(), http::verb::put,
                           "/api/models/" + std::to_string(model) + "/mesh?filename=relief.ply", mesh,
                           bearer(staff_, {{"Content-Type", "application/octet-stream"}}));
    EXPECT_EQ(put.status, 202) << put.body;
    const std::int64_t job = put.json().value("job", std::int64_t{0});
    jobs_.push_back(job);
    return {model, job};
  }

  // When a worker took the job (nullopt when it ended or never started within 30 s).
  std::optional<std::chrono::steady_clock::time_point> waitUntilRunning(std::int64_t job) {
    for (int i = 0; i < 6000; ++i) {
      json state =
          httpRequest(server_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", bearer(staff_)).json();
      if (state.value("state", "") == "running") return std::chrono::steady_clock::now();
      if (state.value("state", "") != "queued") return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return std::nullopt;
  }

  // Waits for the job's end: done with exactly one version (served), or failed with none; then,
  // when `swept` (a claim came after the kill: the retry's), nothing is left behind. Returns the job's duration in ms.
  long long finishBake(std::int64_t model, std::int64_t job, bool swept = true) {
    const auto start = std::chrono::steady_clock::now();
    json done = waitForJob(server_.port(), staff_, job, std::chrono::seconds(180));
    const std::string state = done.value("state", "");
    EXPECT_TRUE(state == "done" || state == "failed") << "job " << job << " never ended: " << done.dump();
    const auto versions = queryRows(dir_.path(), "SELECT number FROM versions WHERE job_id = " + std::to_string(job));
    EXPECT_EQ(versions.size(), state == "done" ? 1u : 0u) << "job " << job << " is " << state;
    if (state == "done" && versions.size() == 1) {
      auto index = httpRequest(server_.port(), http::verb::get,
                               "/api/models/" + std::to_string(model) + "/versions/" + versions[0][0] + "/index.json");
      EXPECT_EQ(index.status, 200) << "the published version is served";
    }
    if (swept) checkOrphans("after the bake of job " + std::to_string(job));
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start).count();
  }

  void checkConsistent(const std::string& when) {
    DataDirReport report = checkDataDir(dir_.path());
    EXPECT_TRUE(report.broken.empty()) << when << ":\n" << report.text();
  }

  void checkOrphans(const std::string& when) {
    DataDirReport report = checkDataDir(dir_.path());
    EXPECT_TRUE(report.broken.empty() && report.orphans.empty()) << when << ":\n" << report.text();
  }

  TempDir dir_{"kill"};
  ServerProcess server_;
  std::string staff_;
  std::mt19937 rng_{g_seed};
  net::io_context ioc_;
  std::vector<TusUpload> tus_;
  std::vector<std::int64_t> jobs_;
  int kills_ = 0, missed_ = 0, iteration_ = 0;
  long long last_bake_ms_ = 1500;
  std::map<std::string, int> killed_stage_;
};

TEST_F(KillTest, randomKillsOfServerAndWorkersLoseNothingAndLeaveNothing) {
  std::map<std::string, int> scenarios;
  while (kills_ < g_kills) {
    ++iteration_;
    const int before = kills_;
    // Every kind once first (so ctest's short run covers each), then at random.
    switch (iteration_ <= 7 ? iteration_ - 1 : static_cast<int>(rng_() % 7)) {
      case 0: serverKilledMidTusPatch(), ++scenarios["server mid tus PATCH"]; break;
      case 1: serverKilledMidPut(), ++scenarios["server mid PUT"]; break;
      case 2:
      case 3: bakeKilled(0), ++scenarios["worker mid bake"]; break;
      case 4: bakeKilled(1), ++scenarios["server mid bake"]; break;
      case 5: bakeKilled(2), ++scenarios["server and worker mid bake"]; break;
      default: workerDiesAtFailpoint(), ++scenarios["worker at a failpoint"]; break;
    }
    if (HasFatalFailure()) return;
    checkConsistent("iteration " + std::to_string(iteration_) + " (" + std::to_string(kills_ - before) + " kills)");
    ASSERT_EQ(httpRequest(server_.port(), http::verb::get, "/api/health").status, 200);
  }
  // The end: every tus upload resumed and hashed, one more bake (its claim sweeps), nothing left.
  for (const TusUpload& upload : tus_) resume(upload);
  const std::int64_t model = createModel("last");
  auto put = httpRequest(
      server_.port(), http::verb::put, "/api/models/" + std::to_string(model) + "/mesh?filename=last.ply",
      generatedPly(dir_.path(), "relief", 2000, 1), bearer(staff_, {{"Content-Type", "application/octet-stream"}}));
  ASSERT_EQ(put.status, 202) << put.body;
  EXPECT_EQ(waitForJob(server_.port(), staff_, put.json()["job"])["state"], "done");
  checkOrphans("at the end");
  for (std::int64_t job : jobs_) {
    const std::string state = queryRows(dir_.path(), "SELECT state FROM jobs WHERE id = " + std::to_string(job))[0][0];
    const auto versions = queryRows(dir_.path(), "SELECT id FROM versions WHERE job_id = " + std::to_string(job));
    EXPECT_EQ(versions.size(), state == "done" ? 1u : 0u) << "job " << job << " " << state;
  }
  std::printf("kills %d over %d iterations (%d bakes ended before the chosen point, not counted)\n", kills_, iteration_,
              missed_);
  for (const auto& [name, n] : scenarios) std::printf("  %-28s %d\n", name.c_str(), n);
  for (const auto& [stage, n] : killed_stage_) std::printf("  bake killed in %-30s %d\n", stage.c_str(), n);
  std::printf("tus uploads %zu (all resumed and hashed), bakes %zu\n", tus_.size(), jobs_.size());
  EXPECT_GE(kills_, g_kills);
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--kills" && i + 1 < argc) g_kills = std::atoi(argv[++i]);
    else if (a == "--seed" && i + 1 < argc) g_seed = static_cast<unsigned>(std::atoi(argv[++i]));
    else {
      std::cerr << "kill_test: unknown argument " << a << " (--kills N, --seed S)\n";
      return 64;
    }
  }
  return RUN_ALL_TESTS();
}
