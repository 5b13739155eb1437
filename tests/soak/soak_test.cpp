// The soak (issue 19 item 6): a real `patina-server --workers 2` on a loopback port and a real
// data directory under everything at once — viewers over HTTP (model list, index.json with and
// without If-None-Match, a chunk, a Range of chunks.pack) and over the WebSocket (chunk requests
// with priorities, a new connection each round), staff uploading generated meshes (tus in two
// PATCHes, or one PUT) and re-baking them, admins creating a viewer token, using it, revoking it
// and seeing it refused. Every interval it samples the server's and the workers' RSS, threads and
// descriptors (/proc) and the viewers' latency (p50/p99), and writes a CSV
// (tests/soak/soak_plot.py draws it).
//
// It asserts leaks and correctness, not speed: no 5xx and no answer other than the expected one
// (a 401 only for the revoked token, a 429 only on the rate-limited heavy routes), every bake
// done, and, measured with the load paused (no connection open, no bake running), the server's
// and the workers' descriptors and threads back at their level after warm-up, and the server's
// RSS (median of the last quarter of the samples against the first quarter after warm-up) within
// a tolerance that holds on a loaded 2-core machine.
//
// ctest runs it for 90 s. The long run is `soak_test --minutes 30 --csv soak.csv [--strict]`:
// --strict also asserts the done-when of the issue (RSS, descriptors and threads within 5 % of
// their level after warm-up, p99 within 20 %) — timing, so never in ctest.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <random>

#include "soak_support.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using namespace patina::soak;

namespace {

struct SoakOptions {
  double seconds = 90;
  double warmup_seconds = -1;  // default: a third of the run, at most 180 s
  double sample_seconds = -1;  // default: 2 s, 10 s past 10 minutes
  std::string csv;
  bool strict = false;
};
SoakOptions g_options;

// Load loops take the gate around each round, so the sampler can pause all of them between
// rounds (no request in flight, no WebSocket open, no bake running) to measure the idle server.
class Gate {
 public:
  void enter() {
    std::unique_lock lock(mutex_);
    cv_.wait(lock, [&] { return !paused_; });
    ++busy_;
  }
  void leave() {
    std::lock_guard lock(mutex_);
    --busy_;
    cv_.notify_all();
  }
  void pauseAll() {
    std::unique_lock lock(mutex_);
    paused_ = true;
    cv_.wait(lock, [&] { return busy_ == 0; });
  }
  void resume() {
    std::lock_guard lock(mutex_);
    paused_ = false;
    cv_.notify_all();
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool paused_ = false;
  int busy_ = 0;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  std::size_t i = static_cast<std::size_t>(std::lround(p * static_cast<double>(v.size() - 1)));
  return v[std::min(i, v.size() - 1)];
}

double median(std::vector<double> v) { return percentile(std::move(v), 0.5); }

struct Row {
  double t = 0;
  ProcSample server;
  ProcSample workers;  // summed over the workers
  int worker_count = 0;
  std::size_t requests = 0;
  double http_p50 = 0, http_p99 = 0, ws_p50 = 0, ws_p99 = 0;
  std::size_t uploads = 0, bakes = 0, tokens = 0, failures = 0;
};

class SoakTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "soak staff")->first;
    admin_ = catalog.value()->createToken(patina::catalog::Role::kAdmin, "soak admin")->first;
    server_.start(dir_.path(), {"--workers", "2", "--threads", "4", "--rate-per-minute", "600", "--rate-burst", "60",
                                "--open-versions", "8"});
  }

  // A graceful stop: the server stops its workers before it exits, so none writes into the data
  // directory after TempDir removed it.
  void TearDown() override { server_.stop(SIGTERM); }

  // One request, timed; an answer outside `expected` (or no answer) is a failure.
  HttpResult request(const char* what, http::verb method, const std::string& target, const std::set<int>& expected,
                     const std::string& body = "", const std::map<std::string, std::string>& headers = {},
                     std::vector<double>* latencies = nullptr) {
    const auto start = std::chrono::steady_clock::now();
    HttpResult r;
    try {
      r = httpRequest(server_.port(), method, target, body, headers);
    } catch (const std::exception& e) {
      fail(std::string(what) + " " + target + ": " + e.what());
      return r;
    }
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    ++requests_;
    if (!expected.count(r.status)) {
      fail(std::string(what) + " " + target + ": " + std::to_string(r.status) + " " + r.body.substr(0, 200));
    } else if (latencies) {
      std::lock_guard lock(latency_mutex_);
      latencies->push_back(ms);
    }
    return r;
  }

  void fail(const std::string& why) {
    std::lock_guard lock(failure_mutex_);
    if (failures_.size() < 50) failures_.push_back(why);
    ++failure_count_;
  }

  // The ready models' index URLs (a viewer's model list).
  std::vector<std::string> readyIndexes() {
    auto list = request("list", http::verb::get, "/api/models", {200}, "", {}, &http_ms_);
    std::vector<std::string> out;
    json doc = list.json();
    if (!doc.is_object() || !doc["models"].is_array()) return out;
    for (const auto& m : doc["models"]) {
      if (m.contains("index") && m["index"].is_string()) out.push_back(m["index"]);
    }
    return out;
  }

  void httpViewer(unsigned seed) {
    std::mt19937 rng(seed);
    std::map<std::string, std::string> etags;
    while (!stop_) {
      gate_.enter();
      std::vector<std::string> indexes = readyIndexes();
      if (!indexes.empty()) {
        const std::string url = indexes[rng() % indexes.size()];
        std::map<std::string, std::string> h;
        if (etags.count(url) && rng() % 2) h["If-None-Match"] = etags[url];
        auto index = request("index", http::verb::get, url, {200, 304}, "", h, &http_ms_);
        if (index.status == 200) {
          etags[url] = index.header("etag");
          json doc = index.json();
          const std::string base = url.substr(0, url.rfind('/') + 1);
          if (doc.contains("nodes") && !doc["nodes"].empty()) {
            const json& node = doc["nodes"][rng() % doc["nodes"].size()];
            request("chunk", http::verb::get, base + node["url"].get<std::string>(), {200}, "", {}, &http_ms_);
            const auto offset = node["offset"].get<std::uint64_t>();
            const auto bytes = node["bytes"].get<std::uint64_t>();
            auto range = request(
                "pack range", http::verb::get, base + "chunks.pack", {206}, "",
                {{"Range", "bytes=" + std::to_string(offset) + "-" + std::to_string(offset + bytes - 1)}}, &http_ms_);
            if (range.status == 206 && range.body.size() != bytes) fail("pack range of " + url + ": wrong length");
          }
        }
      }
      gate_.leave();
    }
  }

  void wsViewer(unsigned seed) {
    std::mt19937 rng(seed);
    while (!stop_) {
      gate_.enter();
      std::vector<std::string> indexes = readyIndexes();
      if (!indexes.empty()) {
        const std::string url = indexes[rng() % indexes.size()];
        auto index = request("index", http::verb::get, url, {200}, "", {}, &http_ms_);
        json doc = index.json();
        if (index.status == 200 && doc.contains("nodes")) wsRound(url, doc, rng);
      }
      gate_.leave();
    }
  }

  // One WebSocket connection: up to 8 chunks requested with priorities, all read, closed.
  void wsRound(const std::string& url, const json& index, std::mt19937& rng) {
    const std::string base = url.substr(0, url.rfind('/') + 1);
    try {
      WsClient ws(server_.port());
      std::map<std::int64_t, std::pair<std::chrono::steady_clock::time_point, std::uint64_t>> sent;
      const std::size_t n = std::min<std::size_t>(8, index["nodes"].size());
      for (std::size_t i = 0; i < n; ++i) {
        const json& node = index["nodes"][rng() % index["nodes"].size()];
        const std::int64_t id = static_cast<std::int64_t>(i + 1);
        sent[id] = {std::chrono::steady_clock::now(), node["bytes"].get<std::uint64_t>()};
        ws.send({{"type", "request"},
                 {"id", id},
                 {"url", base + node["url"].get<std::string>()},
                 {"priority", static_cast<double>(rng() % 10)}});
      }
      while (!sent.empty()) {
        auto m = ws.tryRead(std::chrono::milliseconds(60000));
        if (!m) {
          fail("ws " + url + ": connection closed or silent with " + std::to_string(sent.size()) + " chunks due");
          return;
        }
        if (!m->binary) {
          fail("ws " + url + ": unexpected message " + m->header.dump().substr(0, 200));
          continue;
        }
        const std::int64_t id = m->header.value("id", std::int64_t{-1});
        auto it = sent.find(id);
        if (it == sent.end() || m->payload.size() != it->second.second) {
          fail("ws " + url + ": chunk " + std::to_string(id) + " unexpected or of the wrong length");
          continue;
        }
        {
          std::lock_guard lock(latency_mutex_);
          ws_ms_.push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - it->second.first).count());
        }
        sent.erase(it);
        ++ws_chunks_;
      }
      ws.close();
    } catch (const std::exception& e) {
      fail("ws " + url + ": " + e.what());
    }
  }

  // Staff: a generated relief into one of three models (tus in two PATCHes, or a PUT), baked;
  // every third round a re-bake of the model's inputs.
  void staff() {
    std::vector<std::int64_t> models;
    for (int i = 0; i < 3; ++i) {
      auto created = request("create model", http::verb::post, "/api/models", {201},
                             json{{"name", "soak " + std::to_string(i)},
                                  {"scene", {{"version", 1}, {"kind", "object"}, {"effects", json::object()}}}}
                                 .dump(),
                             bearer(staff_, {{"Content-Type", "application/json"}}));
      if (created.status != 201) return;
      models.push_back(created.json()["id"]);
    }
    std::mt19937 rng(7);
    for (std::uint64_t round = 0; !stop_; ++round) {
      gate_.enter();
      // Uploads go round the models; a re-bake is of the model the last round uploaded.
      const std::int64_t model = models[(round % 3 == 2 ? round - 1 : round) % models.size()];
      const std::string m = "/api/models/" + std::to_string(model);
      std::int64_t job = 0;
      if (round % 3 == 2) {
        auto baked = request("bake", http::verb::post, m + "/bake", {202, 429}, "", bearer(staff_));
        if (baked.status == 202) job = baked.json()["job"];
      } else {
        const std::string mesh = generatedPly(dir_.path(), "relief", 1500 + rng() % 3000, round + 1);
        job = round % 2 ? uploadByTus(m, mesh) : uploadByPut(m, mesh);
      }
      if (job != 0) {
        json last = waitForJob(server_.port(), staff_, job, std::chrono::seconds(300));
        if (last.value("state", "") != "done") fail("job " + std::to_string(job) + ": " + last.dump().substr(0, 300));
        else ++bakes_;
      }
      gate_.leave();
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
    }
  }

  std::int64_t uploadByPut(const std::string& m, const std::string& mesh) {
    auto put = request("put mesh", http::verb::put, m + "/mesh?filename=relief.ply", {202, 429}, mesh,
                       bearer(staff_, {{"Content-Type", "application/octet-stream"}}));
    if (put.status != 202) return 0;
    ++uploads_;
    return put.json()["job"];
  }

  std::int64_t uploadByTus(const std::string& m, const std::string& mesh) {
    auto created = request("tus create", http::verb::post, "/api/uploads", {201, 429}, "",
                           tusHeaders(staff_, {{"Upload-Length", std::to_string(mesh.size())},
                                               {"Upload-Metadata", "filename cmVsaWVmLnBseQ=="}}));
    if (created.status != 201) return 0;
    const std::string id = created.json()["id"];
    const std::size_t half = mesh.size() / 2;
    auto first =
        request("tus patch", http::verb::patch, "/api/uploads/" + id, {204}, mesh.substr(0, half),
                tusHeaders(staff_, {{"Upload-Offset", "0"}, {"Content-Type", "application/offset+octet-stream"}}));
    auto head = request("tus head", http::verb::head, "/api/uploads/" + id, {200}, "", tusHeaders(staff_));
    if (head.header("upload-offset") != std::to_string(half))
      fail("tus " + id + ": offset " + head.header("upload-offset"));
    auto rest = request("tus patch", http::verb::patch, "/api/uploads/" + id, {204}, mesh.substr(half),
                        tusHeaders(staff_, {{"Upload-Offset", std::to_string(half)},
                                            {"Content-Type", "application/offset+octet-stream"}}));
    if (first.status != 204 || rest.status != 204) return 0;
    auto attached =
        request("attach", http::verb::post, m + "/attach", {202}, json{{"upload", id}, {"as", "mesh"}}.dump(),
                bearer(staff_, {{"Content-Type", "application/json"}}));
    if (attached.status != 202) return 0;
    if (attached.json()["upload"]["sha256"] != patina::catalog::sha256Hex(mesh)) fail("tus " + id + ": wrong sha256");
    ++uploads_;
    return attached.json()["job"];
  }

  // Admins: a viewer token created, used, revoked, refused; the token list now and then.
  void admin() {
    for (std::uint64_t round = 0; !stop_; ++round) {
      gate_.enter();
      auto created = request("create token", http::verb::post, "/api/tokens", {201},
                             json{{"role", "viewer"}, {"label", "soak viewer " + std::to_string(round)}}.dump(),
                             bearer(admin_, {{"Content-Type", "application/json"}}));
      if (created.status == 201) {
        const std::string secret = created.json()["token"];
        const std::int64_t id = created.json()["id"];
        request("with token", http::verb::get, "/api/models", {200}, "", bearer(secret));
        request("revoke", http::verb::delete_, "/api/tokens/" + std::to_string(id), {204}, "", bearer(admin_));
        request("revoked token", http::verb::get, "/api/models", {401}, "", bearer(secret));
        ++tokens_;
      }
      if (round % 20 == 0) request("list tokens", http::verb::get, "/api/tokens", {200}, "", bearer(admin_));
      gate_.leave();
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
  }

  Row sample(double t) {
    Row row;
    row.t = t;
    row.server = sampleProc(server_.pid());
    row.workers = {0, 0, 0};
    for (pid_t w : workerPids(server_)) {
      ProcSample s = sampleProc(w);
      if (s.rss_kb < 0 || s.fds < 0) continue;
      row.workers.rss_kb += s.rss_kb;
      row.workers.threads += s.threads;
      row.workers.fds += s.fds;
      ++row.worker_count;
    }
    std::vector<double> http_ms, ws_ms;
    {
      std::lock_guard lock(latency_mutex_);
      http_ms.swap(http_ms_);
      ws_ms.swap(ws_ms_);
    }
    row.requests = http_ms.size();
    row.http_p50 = percentile(http_ms, 0.5);
    row.http_p99 = percentile(http_ms, 0.99);
    row.ws_p50 = percentile(ws_ms, 0.5);
    row.ws_p99 = percentile(ws_ms, 0.99);
    row.uploads = uploads_;
    row.bakes = bakes_;
    row.tokens = tokens_;
    row.failures = failure_count_;
    return row;
  }

  // The server and its workers with the load paused: no request in flight, no WebSocket, no
  // bake. Waits for the server to close what the last clients left (a drain of at most 1 s).
  std::pair<ProcSample, ProcSample> idleSample() {
    gate_.pauseAll();
    std::this_thread::sleep_for(std::chrono::milliseconds(2500));
    ProcSample server = sampleProc(server_.pid());
    idle_fds_.push_back(describeFds(server_.pid()));
    ProcSample workers{0, 0, 0};
    for (pid_t w : workerPids(server_)) {
      ProcSample s = sampleProc(w);
      workers.rss_kb += s.rss_kb;
      workers.threads += s.threads;
      workers.fds += s.fds;
    }
    gate_.resume();
    return {server, workers};
  }

  TempDir dir_{"soak"};
  ServerProcess server_;
  std::string staff_, admin_;
  Gate gate_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> requests_{0}, uploads_{0}, bakes_{0}, tokens_{0}, ws_chunks_{0}, failure_count_{0};
  std::mutex latency_mutex_, failure_mutex_;
  std::vector<double> http_ms_, ws_ms_;
  std::vector<std::string> failures_;
  std::vector<std::string> idle_fds_;  // the server's descriptors at each idle sample
};

TEST_F(SoakTest, mixedLoadLeaksNothingAndAnswersEveryRequest) {
  const double seconds = g_options.seconds;
  const double warmup = g_options.warmup_seconds >= 0 ? g_options.warmup_seconds : std::min(180.0, seconds / 3);
  const double every = g_options.sample_seconds > 0 ? g_options.sample_seconds : (seconds > 600 ? 10.0 : 2.0);
  const std::vector<pid_t> workers_at_start = [&] {
    for (int i = 0; i < 500 && workerPids(server_).size() < 2; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    return workerPids(server_);
  }();
  ASSERT_EQ(workers_at_start.size(), 2u) << "patina-server --workers 2 did not start two workers";

  std::vector<std::thread> load;
  load.emplace_back([&] { staff(); });
  load.emplace_back([&] { admin(); });
  for (unsigned i = 0; i < 3; ++i) load.emplace_back([&, i] { httpViewer(100 + i); });
  for (unsigned i = 0; i < 2; ++i) load.emplace_back([&, i] { wsViewer(200 + i); });

  std::FILE* csv = g_options.csv.empty() ? nullptr : std::fopen(g_options.csv.c_str(), "w");
  if (csv) {
    std::fprintf(csv, "t_s,server_rss_kb,server_fds,server_threads,workers,workers_rss_kb,workers_fds,workers_threads,"
                      "requests,http_p50_ms,http_p99_ms,ws_p50_ms,ws_p99_ms,uploads,bakes,tokens,failures\n");
  }
  std::vector<Row> rows;
  std::pair<ProcSample, ProcSample> idle_warm;
  bool warm = false;
  const auto start = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
  double next = every;
  while (elapsed() < seconds) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    if (!warm && elapsed() >= warmup) {
      idle_warm = idleSample();
      warm = true;
    }
    if (elapsed() < next) continue;
    next += every;
    Row row = sample(elapsed());
    rows.push_back(row);
    if (csv) {
      std::fprintf(csv, "%.1f,%ld,%ld,%ld,%d,%ld,%ld,%ld,%zu,%.2f,%.2f,%.2f,%.2f,%zu,%zu,%zu,%zu\n", row.t,
                   row.server.rss_kb, row.server.fds, row.server.threads, row.worker_count, row.workers.rss_kb,
                   row.workers.fds, row.workers.threads, row.requests, row.http_p50, row.http_p99, row.ws_p50,
                   row.ws_p99, row.uploads, row.bakes, row.tokens, row.failures);
      std::fflush(csv);
    }
  }
  const auto idle_end = idleSample();
  stop_ = true;
  for (auto& t : load) t.join();
  if (csv) std::fclose(csv);

  // Correctness: every request answered as expected, every kind of work done.
  {
    std::lock_guard lock(failure_mutex_);
    std::string all;
    for (const auto& f : failures_) all += f + "\n";
    EXPECT_EQ(failure_count_.load(), 0u) << all;
  }
  EXPECT_GT(bakes_.load(), 2u);
  EXPECT_GT(uploads_.load(), 1u);
  EXPECT_GT(tokens_.load(), 2u);
  EXPECT_GT(ws_chunks_.load(), 0u);
  EXPECT_GT(requests_.load(), 100u);
  EXPECT_EQ(workerPids(server_), workers_at_start) << "a worker died and was respawned";

  // Leaks: idle levels after the run against idle levels after warm-up.
  const auto& [server_warm, workers_warm] = idle_warm;
  const auto& [server_end, workers_end] = idle_end;
  std::printf("idle after warm-up: server %ld kB, %ld fds, %ld threads; workers %ld kB, %ld fds, %ld threads\n",
              server_warm.rss_kb, server_warm.fds, server_warm.threads, workers_warm.rss_kb, workers_warm.fds,
              workers_warm.threads);
  std::printf("idle at the end:    server %ld kB, %ld fds, %ld threads; workers %ld kB, %ld fds, %ld threads\n",
              server_end.rss_kb, server_end.fds, server_end.threads, workers_end.rss_kb, workers_end.fds,
              workers_end.threads);
  EXPECT_LE(server_end.fds, server_warm.fds + 2)
      << "the server's descriptors grew: after warm-up " << idle_fds_.front() << "at the end " << idle_fds_.back();
  EXPECT_LE(server_end.threads, server_warm.threads + 1) << "the server's threads grew";
  EXPECT_LE(workers_end.fds, workers_warm.fds + 2) << "the workers' descriptors grew";
  EXPECT_LE(workers_end.threads, workers_warm.threads + 1) << "the workers' threads grew";

  // Under load: the first quarter after warm-up against the last quarter, medians.
  std::vector<Row> after;
  for (const Row& r : rows) {
    if (r.t > warmup) after.push_back(r);
  }
  ASSERT_GE(after.size(), 8u) << "too few samples after warm-up";
  const std::size_t q = after.size() / 4;
  auto med = [&](std::size_t from, std::size_t to, auto field) {
    std::vector<double> v;
    for (std::size_t i = from; i < to; ++i) v.push_back(field(after[i]));
    return median(v);
  };
  struct Measure {
    const char* name;
    std::function<double(const Row&)> field;
  };
  const std::vector<Measure> measures = {
      {"server RSS kB", [](const Row& r) { return static_cast<double>(r.server.rss_kb); }},
      {"server fds", [](const Row& r) { return static_cast<double>(r.server.fds); }},
      {"server threads", [](const Row& r) { return static_cast<double>(r.server.threads); }},
      {"workers RSS kB", [](const Row& r) { return static_cast<double>(r.workers.rss_kb); }},
      {"workers fds", [](const Row& r) { return static_cast<double>(r.workers.fds); }},
      {"workers threads", [](const Row& r) { return static_cast<double>(r.workers.threads); }},
      {"http p99 ms", [](const Row& r) { return r.http_p99; }},
      {"ws p99 ms", [](const Row& r) { return r.ws_p99; }},
  };
  std::map<std::string, std::pair<double, double>> level;
  for (const Measure& m : measures) {
    const double first = med(0, q, m.field), last = med(after.size() - q, after.size(), m.field);
    level[m.name] = {first, last};
    std::printf("%-16s first quarter %10.1f  last quarter %10.1f  change %+6.1f %%\n", m.name, first, last,
                first > 0 ? 100.0 * (last - first) / first : 0.0);
  }
  std::printf("requests %zu, ws chunks %zu, uploads %zu, bakes %zu, tokens revoked %zu, failures %zu\n",
              requests_.load(), ws_chunks_.load(), uploads_.load(), bakes_.load(), tokens_.load(),
              failure_count_.load());
  // Memory: generous for a short run on a loaded machine (allocator arenas settle for minutes),
  // still far below what a per-request leak of a few hundred bytes would add.
  EXPECT_LE(level["server RSS kB"].second, level["server RSS kB"].first * 1.25 + 16 * 1024) << "the server's RSS grew";
  if (g_options.strict) {
    for (const char* name : {"server RSS kB", "server fds", "server threads", "workers fds", "workers threads"}) {
      EXPECT_LE(level[name].second, level[name].first * 1.05) << name << " grew by more than 5 %";
    }
    for (const char* name : {"http p99 ms", "ws p99 ms"}) {
      EXPECT_LE(level[name].second, level[name].first * 1.20) << name << " grew by more than 20 %";
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "soak_test: " << a << " needs a value\n";
        std::exit(64);
      }
      return argv[++i];
    };
    if (a == "--minutes") g_options.seconds = 60 * std::stod(value());
    else if (a == "--seconds") g_options.seconds = std::stod(value());
    else if (a == "--warmup-seconds") g_options.warmup_seconds = std::stod(value());
    else if (a == "--sample-seconds") g_options.sample_seconds = std::stod(value());
    else if (a == "--csv") g_options.csv = value();
    else if (a == "--strict") g_options.strict = true;
    else {
      std::cerr << "soak_test: unknown argument " << a
                << " (--minutes M | --seconds S, --warmup-seconds S, --sample-seconds S, --csv FILE, --strict)\n";
      return 64;
    }
  }
  return RUN_ALL_TESTS();
}
