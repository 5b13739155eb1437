// Issue 13 item 4: Patina beyond one machine, every component a real process on loopback.
// Two patina-server processes and three stand-alone patina-bake workers share one catalog (a
// PostgreSQL 15 cluster the test starts, tests/support/postgres_fixture.h, or the embedded
// SQLite file) and one blob root; nginx (deploy/nginx/patina.conf) balances the servers. The walk: an upload
// through server A, a bake by whichever worker claims it, the viewer's requests (model, index,
// every chunk, a Range, the WebSocket) through nginx. The faults: server A killed mid-upload
// (the tus upload resumes through nginx on B), a worker killed mid-bake (another finishes it,
// exactly one version), the blob store out of space (the job fails with ENOSPC, nothing
// published), PostgreSQL restarted mid-bake (every process reconnects, the job completes).
// After each: the catalog is consistent, no file is orphaned, every
// upload's bytes are intact (sha256).
#include <draco/compression/decode.h>
#include <gtest/gtest.h>
#include <sys/mount.h>

#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "multinode_cluster.h"
#include "patina/catalog/catalog.h"
#include "postgres_fixture.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

const fs::path kIgea = fs::path(PATINA_SHARED_DATA) / "igea.ply";
const fs::path kBunny = fs::path(PATINA_SHARED_DATA) / "stanford-bunny.obj";
const json kPlainScene = {{"version", 1}, {"kind", "object"}, {"effects", json::object()}};
constexpr int kServers = 2;
constexpr int kWorkers = 3;
constexpr std::int64_t kMiB = 1 << 20;

// Decodes every patch of a chunk with Draco; returns the triangles, or -1 when a patch does not
// decode or its triangle count differs from the index.
std::int64_t decodedTriangles(const json& node, const std::string& bytes) {
  std::int64_t total = 0;
  for (const auto& patch : node["patches"]) {
    std::uint64_t offset = patch["offset"];
    std::uint64_t size = patch["size"];
    if (offset + size > bytes.size()) return -1;
    draco::DecoderBuffer buffer;
    buffer.Init(bytes.data() + offset, size);
    draco::Decoder decoder;
    auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
    if (!mesh.ok() || mesh.value()->num_faces() != patch["triangles"].get<std::uint64_t>()) return -1;
    total += mesh.value()->num_faces();
  }
  return total;
}

std::vector<fs::path> filesUnder(const fs::path& dir) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec)) {
    if (e.is_regular_file()) out.push_back(e.path());
  }
  return out;
}

// nginx's ETag for a static file is "<mtime hex>-<size hex>"; patina-server's is a quoted SHA-256.
bool isNginxFileEtag(const std::string& etag) {
  std::size_t dash = etag.find('-');
  return etag.size() > 4 && etag.front() == '"' && etag.back() == '"' && dash != std::string::npos &&
         etag.find_first_not_of("0123456789abcdef-\"") == std::string::npos;
}

std::string byteRange(const json& node) {
  std::uint64_t offset = node["offset"];
  std::uint64_t bytes = node["bytes"];
  return "bytes=" + std::to_string(offset) + "-" + std::to_string(offset + bytes - 1);
}

std::string tail(const std::string& text, std::size_t n = 3000) {
  return text.size() <= n ? text : text.substr(text.size() - n);
}

// The catalog every process shares: "postgresql" or "sqlite".
class MultinodeTest : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kIgea)) << "needs ../shared/data/igea.ply";
    ASSERT_TRUE(fs::exists("/usr/sbin/nginx")) << "needs Debian's nginx (deploy/install-deps.sh)";
    fs::create_directories(data_);
    if (GetParam() == "postgresql") {
      ASSERT_FALSE(pg_.start().empty()) << pg_.error();
      catalog_url_ = pg_.createDatabase("multinode");
      ASSERT_FALSE(catalog_url_.empty()) << pg_.error();
    } else {
      catalog_url_ = "sqlite:" + (data_ / "patina.sqlite").string();
    }
    // Every server seeds the same admin token into the shared catalog.
    ::setenv("PATINA_ADMIN_TOKEN", token_.c_str(), 1);
    std::vector<unsigned short> ports;
    for (int i = 0; i < kServers; ++i) {
      servers_[i].start(data_, dir_.path() / ("server" + std::to_string(i) + ".log"),
                        {"--catalog", catalog_url_, "--workers", "0"});
      ports.push_back(servers_[i].port());
    }
    for (int i = 0; i < kWorkers; ++i) startWorker(i);
    nginx_.start(dir_.path() / "nginx", ports, data_);
  }

  void TearDown() override {
    if (HasFailure()) {
      std::cerr << "--- nginx error.log\n" << tail(nginx_.errorLog()) << "\n";
      for (int i = 0; i < kServers; ++i) {
        std::cerr << "--- server " << i << "\n" << tail(readFile(servers_[i].log())) << "\n";
      }
      for (int i = 0; i < kWorkers; ++i) {
        std::cerr << "--- worker w" << i << "\n" << tail(readFile(workers_[i].log())) << "\n";
      }
    }
    nginx_.stop();
    for (auto& w : workers_) w.stop(SIGKILL);
    for (auto& s : servers_) s.stop(SIGKILL);
  }

  void startWorker(int i) {
    workers_[i].start(
        {binaryPath("patina-bake").string(), "--data", data_.string(), "--catalog", catalog_url_, "--worker-id",
         "w" + std::to_string(i), "--lease-ms", "1500", "--heartbeat-ms", "200", "--poll-ms", "100"},
        dir_.path() / ("worker" + std::to_string(i) + ".log"));
  }

  std::map<std::string, std::string> auth(std::map<std::string, std::string> h = {}) const {
    h["Authorization"] = "Bearer " + token_;
    return h;
  }
  std::map<std::string, std::string> tus(std::map<std::string, std::string> h = {}) const {
    h["Tus-Resumable"] = "1.0.0";
    return auth(std::move(h));
  }

  std::int64_t createModel(unsigned short port, const std::string& name) {
    auto r = httpRequest(port, http::verb::post, "/api/models", json{{"name", name}, {"scene", kPlainScene}}.dump(),
                         auth({{"Content-Type", "application/json"}}));
    EXPECT_EQ(r.status, 201) << r.body;
    return r.json().value("id", std::int64_t{0});
  }

  std::int64_t putMesh(unsigned short port, std::int64_t model, const fs::path& file) {
    auto r = httpRequest(port, http::verb::put,
                         "/api/models/" + std::to_string(model) + "/mesh?filename=" + file.filename().string(),
                         readFile(file), auth({{"Content-Type", "application/octet-stream"}}));
    EXPECT_EQ(r.status, 202) << r.body;
    return r.json().value("job", std::int64_t{0});
  }

  std::unique_ptr<patina::catalog::Catalog> catalog() {
    auto opened = patina::catalog::openCatalog(catalog_url_);
    if (!opened.isOk()) throw std::runtime_error(opened.status().toString());
    return std::move(opened.value());
  }

  // Polls the catalog until the job is final; returns it and every worker seen holding its lease.
  struct WatchedJob {
    patina::catalog::Job last;
    std::set<std::string> workers;
    std::vector<std::string> errors;  // catalog calls that failed meanwhile
  };
  WatchedJob watchJob(std::int64_t job, std::chrono::seconds timeout = std::chrono::seconds(240)) {
    WatchedJob out;
    auto cat = catalog();
    auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      auto j = cat->job(job);
      if (!j.isOk()) {  // the catalog is restarting: the call fails cleanly, the next one reconnects
        out.errors.push_back(j.status().toString());
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
      out.last = *j;
      if (!j->worker.empty()) out.workers.insert(j->worker);
      if (j->state != patina::catalog::JobState::kQueued && j->state != patina::catalog::JobState::kRunning) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return out;
  }

  // Polls the job (through nginx) until a worker runs a stage before publish.
  json waitUntilBaking(std::int64_t job) {
    json state;
    for (int i = 0; i < 3000; ++i) {
      state = httpRequest(nginx_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", auth()).json();
      std::string stage = state.value("stage", "");
      if (state.value("state", "") == "running" && !stage.empty() && stage != "publish") return state;
      if (state.value("state", "") == "done" || state.value("state", "") == "failed") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "job " << job << " was never seen baking: " << state.dump();
    return state;
  }

  // The invariants every fault must leave: every job final; each done job's version row names
  // files that exist; every file under models/ is named by a version row; nothing left in
  // staging/ or in the upload temp folders; every stored upload hashes to its name; the SQLite
  // catalog passes its integrity and foreign-key checks (PostgreSQL enforces its constraints on
  // every write).
  void expectConsistent() {
    auto cat = catalog();
    std::set<fs::path> published;
    auto models = cat->listModels();
    ASSERT_TRUE(models.isOk());
    for (const auto& model : *models) {
      auto versions = cat->listVersions(model.id);
      ASSERT_TRUE(versions.isOk());
      for (const auto& v : *versions) {
        EXPECT_TRUE(fs::exists(data_ / v.path)) << "version " << v.id << " names a missing file " << v.path;
        published.insert(fs::weakly_canonical(data_ / v.path));
      }
      auto jobs = cat->listJobs(model.id);
      ASSERT_TRUE(jobs.isOk());
      for (const auto& j : *jobs) {
        std::string state = patina::catalog::jobStateName(j.state);
        EXPECT_TRUE(state == "done" || state == "failed" || state == "cancelled") << "job " << j.id << " " << state;
        if (state == "done") {
          ASSERT_TRUE(j.version_id.has_value()) << "job " << j.id;
          EXPECT_TRUE(cat->version(*j.version_id).isOk()) << "job " << j.id;
        }
      }
    }
    for (const auto& f : filesUnder(data_ / "models")) {
      // A patina-model/2 version's path is its folder (index.json + chunks.pack).
      const fs::path file = fs::weakly_canonical(f);
      EXPECT_TRUE(published.count(file) || published.count(file.parent_path())) << "orphan file " << f;
    }
    EXPECT_EQ(filesUnder(data_ / "staging").size(), 0u) << "files left in staging/";
    // Uploads being received are the blob store's pending blobs (DATA/.pending/uploads/partial/).
    EXPECT_EQ(filesUnder(data_ / ".pending").size(), 0u) << "unfinished uploads left";
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(data_ / "uploads", ec)) {
      if (!e.is_regular_file()) continue;
      EXPECT_EQ(patina::catalog::sha256Hex(readFile(e.path())), e.path().filename().string())
          << "upload " << e.path() << " changed";
    }
    if (GetParam() != "sqlite") return;
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open_v2((data_ / "patina.sqlite").c_str(), &db, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
    for (const char* check : {"PRAGMA integrity_check", "PRAGMA foreign_key_check"}) {
      std::string result;
      sqlite3_exec(
          db, check,
          [](void* out, int n, char** values, char**) {
            for (int i = 0; i < n; ++i) static_cast<std::string*>(out)->append(values[i] ? values[i] : "NULL");
            return 0;
          },
          &result, nullptr);
      EXPECT_EQ(result, std::string(check) == "PRAGMA integrity_check" ? "ok" : "") << check;
    }
    sqlite3_close_v2(db);
  }

  TempDir dir_{"multinode"};
  patina::testsupport::PostgresFixture pg_;
  std::string catalog_url_;
  fs::path data_ = dir_.path() / "data";
  std::string token_ = "multinode-admin-" + std::to_string(::getpid());
  ClusterServer servers_[kServers];
  ChildProcess workers_[kWorkers];
  NginxProcess nginx_;
};

}  // namespace

TEST_P(MultinodeTest, uploadThroughServerABakesOnAWorkerAndTheViewerLoadsEveryChunkThroughNginx) {
  const unsigned short a = servers_[0].port();
  const unsigned short b = servers_[1].port();
  std::int64_t model = createModel(a, "bunny");
  std::int64_t job = putMesh(a, model, kBunny);
  WatchedJob baked = watchJob(job);
  ASSERT_EQ(patina::catalog::jobStateName(baked.last.state), std::string("done")) << baked.last.error;
  ASSERT_EQ(baked.workers.size(), 1u) << "one worker baked it";
  EXPECT_TRUE(std::set<std::string>({"w0", "w1", "w2"}).count(*baked.workers.begin())) << *baked.workers.begin();
  EXPECT_EQ(waitForJob(nginx_.port(), token_, job)["state"], "done");

  // The viewer, through nginx only: the model, its index, every chunk.
  auto m = httpRequest(nginx_.port(), http::verb::get, "/api/models/" + std::to_string(model));
  ASSERT_EQ(m.status, 200) << m.body;
  ASSERT_EQ(m.json()["state"], "ready") << m.body;
  const std::string index_url = m.json()["index"];
  auto index_res = httpRequest(nginx_.port(), http::verb::get, index_url);
  ASSERT_EQ(index_res.status, 200) << index_res.body;
  EXPECT_EQ(index_res.body, httpRequest(b, http::verb::get, index_url).body) << "the index differs from B's";
  const json index = index_res.json();
  const std::string base = index_url.substr(0, index_url.rfind('/') + 1);
  std::int64_t finest = 0;
  for (const auto& node : index["nodes"]) {
    for (const auto& p : node["patches"]) finest += p["child"].is_null() ? p["triangles"].get<std::int64_t>() : 0;
  }
  EXPECT_EQ(m.json()["stats"]["triangles"], finest);

  std::int64_t decoded = 0;
  std::map<std::int64_t, std::string> chunks;
  for (const auto& node : index["nodes"]) {
    const std::string url = base + node["url"].get<std::string>();
    auto r = httpRequest(nginx_.port(), http::verb::get, url);
    ASSERT_EQ(r.status, 200) << url;
    EXPECT_EQ(r.header("cache-control"), "public, max-age=31536000, immutable");
    EXPECT_EQ(r.body.size(), node["bytes"].get<std::size_t>()) << url;
    EXPECT_EQ(r.body, httpRequest(a, http::verb::get, url).body) << url << " differs from A's";
    std::int64_t t = decodedTriangles(node, r.body);
    ASSERT_GE(t, 0) << url << " does not decode as its index says";
    decoded += t;
    chunks[node["id"].get<std::int64_t>()] = r.body;
  }
  EXPECT_GE(decoded, finest);

  // patina-model/2: every node read from the pack as a client reads it from a static server,
  // one Range per node. nginx answers from the file under the blob root itself (its own ETag),
  // byte-identical to the server's node route and to the server's own answer for the same Range.
  ASSERT_EQ(index["format"], "patina-model/2") << index_res.body.substr(0, 200);
  const std::string pack_url = base + index["pack"].get<std::string>();
  const std::uint64_t pack_size = fs::file_size(data_ / "models" / std::to_string(model) / "1" / "chunks.pack");
  for (const auto& node : index["nodes"]) {
    const std::string range = byteRange(node);
    auto from_nginx = httpRequest(nginx_.port(), http::verb::get, pack_url, "", {{"Range", range}});
    ASSERT_EQ(from_nginx.status, 206) << range << " " << from_nginx.body.substr(0, 200);
    EXPECT_EQ(from_nginx.body, chunks[node["id"].get<std::int64_t>()]) << "node " << node["id"] << " from the pack";
    EXPECT_TRUE(isNginxFileEtag(from_nginx.header("etag")))
        << "not served by nginx itself: " << from_nginx.header("etag");
    EXPECT_EQ(from_nginx.header("content-range"),
              range.substr(6).insert(0, "bytes ") + "/" + std::to_string(pack_size));
    EXPECT_EQ(from_nginx.header("cache-control"), "public, max-age=31536000, immutable");
    auto from_server = httpRequest(a, http::verb::get, pack_url, "", {{"Range", range}});
    EXPECT_EQ(from_server.status, 206);
    EXPECT_EQ(from_server.body, from_nginx.body) << "node " << node["id"] << ": nginx and patina-server differ";
  }
  auto whole = httpRequest(nginx_.port(), http::verb::get, pack_url);
  EXPECT_EQ(whole.status, 200);
  EXPECT_EQ(whole.body, httpRequest(b, http::verb::get, pack_url).body) << "the whole pack differs";
  auto past_end = httpRequest(nginx_.port(), http::verb::get, pack_url, "",
                              {{"Range", "bytes=" + std::to_string(pack_size) + "-"}});
  EXPECT_EQ(past_end.status, 416);

  // A Range request of a node URL through nginx is answered by the server's Range support.
  const json& first = index["nodes"][0];
  const std::string first_url = base + first["url"].get<std::string>();
  auto part = httpRequest(nginx_.port(), http::verb::get, first_url, "", {{"Range", "bytes=10-99"}});
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.body, chunks[first["id"].get<std::int64_t>()].substr(10, 90));

  // The same chunks over the WebSocket, upgraded through nginx.
  WsClient ws(nginx_.port(), token_);
  std::int64_t id = 0;
  std::map<std::int64_t, std::int64_t> node_of;
  for (const auto& node : index["nodes"]) {
    node_of[++id] = node["id"].get<std::int64_t>();
    ws.send({{"type", "request"},
             {"id", id},
             {"url", base + node["url"].get<std::string>()},
             {"priority", static_cast<double>(id)}});
  }
  std::size_t received = 0;
  while (received < node_of.size()) {
    auto c = ws.read();
    ASSERT_TRUE(c.binary) << c.header.dump();
    std::int64_t rid = c.header["id"].get<std::int64_t>();
    EXPECT_EQ(c.payload, chunks[node_of[rid]]) << "WebSocket chunk of node " << node_of[rid];
    ++received;
  }
  ws.close();
  expectConsistent();
}

TEST_P(MultinodeTest, serverKilledMidUploadResumesThroughNginxOnTheOtherServer) {
  // 12 MiB of incompressible bytes, sent through nginx up to 9 MiB and then held open.
  std::string bytes(12 * kMiB, '\0');
  std::mt19937_64 rng(13);
  for (std::size_t i = 0; i + 8 <= bytes.size(); i += 8) {
    std::uint64_t v = rng();
    std::memcpy(bytes.data() + i, &v, 8);
  }
  const std::string sha = patina::catalog::sha256Hex(bytes);
  auto created = httpRequest(nginx_.port(), http::verb::post, "/api/uploads", "",
                             tus({{"Upload-Length", std::to_string(bytes.size())}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string location = created.header("location");
  ASSERT_TRUE(location.starts_with("/api/uploads/")) << location;
  const std::string upload_id = location.substr(std::string("/api/uploads/").size());

  const std::size_t sent = 9 * kMiB;
  net::io_context ioc;
  tcp::socket client(ioc);
  client.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), nginx_.port()));
  std::thread sender([&] {
    std::string raw = "PATCH " + location + " HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + token_ +
                      "\r\nTus-Resumable: 1.0.0\r\nContent-Type: application/offset+octet-stream\r\n"
                      "Upload-Offset: 0\r\nContent-Length: " +
                      std::to_string(bytes.size()) + "\r\n\r\n";
    raw.append(bytes, 0, sent);
    beast::error_code ec;
    net::write(client, net::buffer(raw), ec);  // fails once nginx drops the connection
  });
  // However the test leaves (an ASSERT included), the sender is unblocked and joined.
  struct Joiner {
    tcp::socket& socket;
    std::thread& thread;
    ~Joiner() {
      beast::error_code ignored;
      socket.shutdown(tcp::socket::shutdown_both, ignored);
      if (thread.joinable()) thread.join();
    }
  } joiner{client, sender};

  // The server nginx chose holds the partial file open; the other one sees its recorded offset
  // grow in the shared catalog while the body is still arriving (nginx streams, it does not
  // spool the body first).
  int holder = -1;
  std::int64_t offset = 0;
  for (int i = 0; i < 1500 && (holder < 0 || offset < 8 * kMiB); ++i) {
    for (int s = 0; s < kServers; ++s) {
      if (holdsFile(servers_[s].pid(), "uploads/partial/" + upload_id)) holder = s;
    }
    if (holder >= 0) {
      auto head = httpRequest(servers_[1 - holder].port(), http::verb::head, location, "", tus());
      ASSERT_EQ(head.status, 200);
      offset = std::stoll(head.header("upload-offset"));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GE(holder, 0) << "no server received the PATCH";
  ASSERT_GE(offset, 8 * kMiB) << "the offset was not recorded every 4 MiB while streaming";
  servers_[holder].stop(SIGKILL);
  sender.join();

  // The client resumes through nginx: HEAD for the offset, PATCH the rest; nginx skips the dead
  // server.
  auto head = httpRequest(nginx_.port(), http::verb::head, location, "", tus());
  ASSERT_EQ(head.status, 200);
  std::int64_t resume_at = std::stoll(head.header("upload-offset"));
  EXPECT_GE(resume_at, offset);
  EXPECT_LE(resume_at, static_cast<std::int64_t>(sent));
  auto rest = httpRequest(
      nginx_.port(), http::verb::patch, location, bytes.substr(static_cast<std::size_t>(resume_at)),
      tus({{"Upload-Offset", std::to_string(resume_at)}, {"Content-Type", "application/offset+octet-stream"}}));
  ASSERT_EQ(rest.status, 204) << rest.body;
  EXPECT_EQ(rest.header("upload-offset"), std::to_string(bytes.size()));
  EXPECT_EQ(readFile(data_ / "uploads" / sha), bytes);
  auto stored = catalog()->upload(upload_id);
  ASSERT_TRUE(stored.isOk());
  EXPECT_EQ(stored->sha256, sha);
  EXPECT_EQ(stored->offset, static_cast<std::int64_t>(bytes.size()));
  // nginx keeps answering with one server gone.
  for (int i = 0; i < 6; ++i) EXPECT_EQ(httpRequest(nginx_.port(), http::verb::get, "/api/health").status, 200);
  expectConsistent();
}

TEST_P(MultinodeTest, aPrivateModelsPackIsServedByNginxOnlyToAClientTheServersLetSeeIt) {
  auto created = httpRequest(nginx_.port(), http::verb::post, "/api/models",
                             json{{"name", "private-bunny"}, {"scene", kPlainScene}, {"public", false}}.dump(),
                             auth({{"Content-Type", "application/json"}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int64_t model = created.json()["id"];
  const std::int64_t job = putMesh(nginx_.port(), model, kBunny);
  ASSERT_EQ(patina::catalog::jobStateName(watchJob(job).last.state), std::string("done"));
  const std::string pack_url = "/api/models/" + std::to_string(model) + "/versions/1/chunks.pack";
  const std::string expected = readFile(data_ / "models" / std::to_string(model) / "1" / "chunks.pack");
  ASSERT_FALSE(expected.empty());
  const std::map<std::string, std::string> range = {{"Range", "bytes=0-99"}};
  // Without a token, or with an unknown one, nginx hands the request to a server, which refuses
  // it with its own status and message; the file's bytes never leave nginx.
  auto anonymous = httpRequest(nginx_.port(), http::verb::get, pack_url, "", range);
  auto direct = httpRequest(servers_[0].port(), http::verb::get, pack_url, "", range);
  EXPECT_EQ(anonymous.status, direct.status);
  EXPECT_EQ(anonymous.body, direct.body);
  EXPECT_GE(anonymous.status, 400) << anonymous.body.substr(0, 100);
  auto stranger = httpRequest(nginx_.port(), http::verb::get, pack_url, "",
                              {{"Range", "bytes=0-99"}, {"Authorization", "Bearer not-a-token-of-this-catalog"}});
  EXPECT_EQ(stranger.status, 401) << stranger.body.substr(0, 100);
  // With the token, nginx serves the file itself.
  auto allowed = httpRequest(nginx_.port(), http::verb::get, pack_url, "", auth(range));
  EXPECT_EQ(allowed.status, 206);
  EXPECT_EQ(allowed.body, expected.substr(0, 100));
  EXPECT_TRUE(isNginxFileEtag(allowed.header("etag"))) << allowed.header("etag");
  // Signed in through nginx (issue 19), the session cookie lets nginx serve it too; the yes it
  // remembers is the session's, never reused for a visitor without one.
  auto signed_in = httpRequest(nginx_.port(), http::verb::post, "/api/session", json{{"token", token_}}.dump(),
                               {{"Content-Type", "application/json"}});
  ASSERT_EQ(signed_in.status, 204) << signed_in.body;
  std::string cookie;
  std::istringstream lines(signed_in.header("set-cookie"));
  for (std::string line; std::getline(lines, line);) {
    if (line.starts_with("patina_session=")) cookie = line.substr(0, line.find(';'));
  }
  ASSERT_FALSE(cookie.empty()) << signed_in.header("set-cookie");
  auto by_cookie =
      httpRequest(nginx_.port(), http::verb::get, pack_url, "", {{"Range", "bytes=0-99"}, {"Cookie", cookie}});
  EXPECT_EQ(by_cookie.status, 206);
  EXPECT_EQ(by_cookie.body, expected.substr(0, 100));
  EXPECT_TRUE(isNginxFileEtag(by_cookie.header("etag"))) << by_cookie.header("etag");
  auto after = httpRequest(nginx_.port(), http::verb::get, pack_url, "", range);
  EXPECT_GE(after.status, 400) << "an anonymous visitor right after a signed-in one is still refused";
  expectConsistent();
}

// Model management through nginx (issue 19 item 3): a public model's pack is served by nginx
// itself to anonymous clients; made private through one server, anonymous clients stop getting
// its bytes through nginx once nginx's 10 s "visible" memory ends (and from the other server
// within its 1 s recheck), while a token still gets them; deleted, its URLs are 404 everywhere and
// its files are gone.
TEST_P(MultinodeTest, aModelMadePrivateOrDeletedThroughOneServerIsRefusedToAnonymousClientsThroughNginx) {
  const std::int64_t model = createModel(nginx_.port(), "soon-private");
  ASSERT_EQ(patina::catalog::jobStateName(watchJob(putMesh(nginx_.port(), model, kBunny)).last.state),
            std::string("done"));
  const std::string path = "/api/models/" + std::to_string(model);
  const std::string pack_url = path + "/versions/1/chunks.pack";
  const std::map<std::string, std::string> range = {{"Range", "bytes=0-99"}};
  auto anonymous = httpRequest(nginx_.port(), http::verb::get, pack_url, "", range);
  ASSERT_EQ(anonymous.status, 206);
  EXPECT_TRUE(isNginxFileEtag(anonymous.header("etag"))) << "nginx served the file itself";
  ASSERT_EQ(httpRequest(servers_[1].port(), http::verb::get, pack_url, "", range).status, 206);

  auto patched = httpRequest(servers_[0].port(), http::verb::patch, path, json{{"visibility", "private"}}.dump(),
                             auth({{"Content-Type", "application/json"}}));
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(httpRequest(servers_[0].port(), http::verb::get, pack_url, "", range).status, 404) << "at once";
  int other = 206, through_nginx = 206;
  for (int tries = 0; tries < 300 && (other != 404 || through_nginx != 404); ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    other = httpRequest(servers_[1].port(), http::verb::get, pack_url, "", range).status;
    through_nginx = httpRequest(nginx_.port(), http::verb::get, pack_url, "", range).status;
  }
  EXPECT_EQ(other, 404) << "the other server re-read the model";
  EXPECT_EQ(through_nginx, 404) << "nginx asked the servers again";
  auto allowed = httpRequest(nginx_.port(), http::verb::get, pack_url, "", auth(range));
  EXPECT_EQ(allowed.status, 206);
  EXPECT_EQ(httpRequest(nginx_.port(), http::verb::get, path).json()["error"]["code"], "private");

  ASSERT_EQ(httpRequest(nginx_.port(), http::verb::delete_, path, "", auth()).status, 204);
  // The server that deleted it answers 404 at once; the other one, which may have the version
  // open (its descriptor outlives the file), once it re-reads the model.
  auto refusedEverywhere = [&] {
    for (const auto& server : servers_) {
      if (httpRequest(server.port(), http::verb::get, pack_url, "", auth(range)).status != 404) return false;
    }
    return true;
  };
  bool refused = refusedEverywhere();
  for (int tries = 0; tries < 300 && !refused; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    refused = refusedEverywhere();
  }
  EXPECT_TRUE(refused) << "both servers answer 404 for the deleted model's pack";
  EXPECT_EQ(httpRequest(nginx_.port(), http::verb::get, pack_url, "", auth(range)).status, 404);
  EXPECT_EQ(httpRequest(nginx_.port(), http::verb::get, path, "", auth()).status, 404);
  EXPECT_EQ(filesUnder(data_ / "models" / std::to_string(model)).size(), 0u);
  expectConsistent();
}

// The blob store full: the staging area, where a worker writes a version before publishing it,
// is a 256 KiB tmpfs, so the bake of igea runs into ENOSPC. The job fails with the reason, the
// version published before keeps serving, nothing of the failed bake is left anywhere.
TEST_P(MultinodeTest, blobStoreOutOfSpaceFailsTheBakeWithTheReasonAndPublishesNothing) {
  const std::int64_t model = createModel(nginx_.port(), "full");
  ASSERT_EQ(patina::catalog::jobStateName(watchJob(putMesh(nginx_.port(), model, kBunny)).last.state),
            std::string("done"));
  const std::string index_url = "/api/models/" + std::to_string(model) + "/versions/1/index.json";
  const std::string first_index = httpRequest(nginx_.port(), http::verb::get, index_url).body;
  const fs::path staging = data_ / "staging";
  fs::create_directories(staging);
  ASSERT_EQ(::mount("tmpfs", staging.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=256k,mode=0755"), 0)
      << "mounting a 256 KiB tmpfs on " << staging
      << " needs CAP_SYS_ADMIN (root, as CI runs): " << std::strerror(errno);
  struct Unmount {
    fs::path path;
    ~Unmount() { ::umount2(path.c_str(), MNT_DETACH); }
  } unmount{staging};

  const std::int64_t job = putMesh(nginx_.port(), model, kIgea);
  WatchedJob watched = watchJob(job);
  ASSERT_EQ(patina::catalog::jobStateName(watched.last.state), std::string("failed")) << watched.last.error;
  EXPECT_NE(watched.last.error.find(std::strerror(ENOSPC)), std::string::npos) << watched.last.error;
  auto failed = httpRequest(nginx_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", auth()).json();
  EXPECT_EQ(failed["error"], watched.last.error) << "the API shows the reason";
  auto versions = catalog()->listVersions(model);
  ASSERT_TRUE(versions.isOk());
  EXPECT_EQ(versions->size(), 1u) << "nothing published";
  auto m = httpRequest(nginx_.port(), http::verb::get, "/api/models/" + std::to_string(model)).json();
  EXPECT_EQ(m["version"], 1);
  EXPECT_EQ(httpRequest(nginx_.port(), http::verb::get, index_url).body, first_index) << "version 1 still serves";
  EXPECT_EQ(filesUnder(staging).size(), 0u) << "the failed bake left files in staging/";
  ::umount2(staging.c_str(), 0);
  expectConsistent();
}

TEST_P(MultinodeTest, workerKilledMidBakeIsReplacedByAnotherThatPublishesExactlyOneVersion) {
  std::int64_t model = createModel(nginx_.port(), "igea");
  std::int64_t job = putMesh(nginx_.port(), model, kIgea);
  waitUntilBaking(job);
  auto running = catalog()->job(job);
  ASSERT_TRUE(running.isOk());
  const std::string victim = running->worker;
  ASSERT_TRUE(victim.size() == 2 && victim[0] == 'w') << victim;
  workers_[victim[1] - '0'].stop(SIGKILL);

  WatchedJob retried = watchJob(job);
  ASSERT_EQ(patina::catalog::jobStateName(retried.last.state), std::string("done")) << retried.last.error;
  EXPECT_EQ(retried.last.attempts, 2);
  retried.workers.erase(victim);
  EXPECT_EQ(retried.workers.size(), 1u) << "one other worker took the job over";
  json done = waitForJob(nginx_.port(), token_, job);
  EXPECT_EQ(done["state"], "done") << done.dump();
  auto versions = catalog()->listVersions(model);
  ASSERT_TRUE(versions.isOk());
  EXPECT_EQ(versions->size(), 1u) << "exactly one version";
  auto m = httpRequest(nginx_.port(), http::verb::get, "/api/models/" + std::to_string(model)).json();
  EXPECT_EQ(m["version"], 1);
  EXPECT_EQ(m["stats"]["triangles"], 268686);
  expectConsistent();
}

// Restarting PostgreSQL mid-bake (a fast stop cuts every connection): the worker's heartbeats
// and the servers' queries fail for a moment, everyone reconnects, and the job completes with
// one version.
class MultinodePostgresTest : public MultinodeTest {};

TEST_P(MultinodePostgresTest, postgresRestartedMidBakeEveryoneReconnectsAndTheJobCompletes) {
  std::int64_t model = createModel(nginx_.port(), "igea-pg");
  std::int64_t job = putMesh(nginx_.port(), model, kIgea);
  waitUntilBaking(job);
  ASSERT_TRUE(pg_.restart()) << pg_.error();
  WatchedJob watched = watchJob(job);
  ASSERT_EQ(patina::catalog::jobStateName(watched.last.state), std::string("done")) << watched.last.error;
  auto versions = catalog()->listVersions(model);
  ASSERT_TRUE(versions.isOk());
  EXPECT_EQ(versions->size(), 1u) << "exactly one version";
  // Both servers answer from the restarted catalog (asked directly, not through nginx). A
  // server's one connection finds out that it was cut on its next statement: that one request
  // fails cleanly (503 "unavailable" with Retry-After, naming the catalog; the server stays up)
  // and the next reconnects.
  for (const auto& server : servers_) {
    HttpResult m;
    int failed = 0;
    for (int i = 0; i < 50; ++i) {
      m = httpRequest(server.port(), http::verb::get, "/api/models/" + std::to_string(model));
      if (m.status == 200) break;
      ++failed;
      EXPECT_EQ(m.status, 503) << m.body;
      EXPECT_EQ(m.json()["error"]["code"], "unavailable") << m.body;
      EXPECT_TRUE(m.json()["error"]["message"].get<std::string>().starts_with("catalog: PostgreSQL unavailable: "))
          << m.body;
      EXPECT_EQ(m.header("retry-after"), "1") << m.body;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_EQ(m.status, 200) << "the server did not reconnect: " << m.body;
    EXPECT_LE(failed, 1) << "more than the request that found the connection cut failed";
    EXPECT_EQ(m.json()["version"], 1) << m.body;
  }
  // A new upload after the restart bakes too.
  std::int64_t again = putMesh(nginx_.port(), createModel(nginx_.port(), "bunny-pg"), kBunny);
  EXPECT_EQ(patina::catalog::jobStateName(watchJob(again).last.state), std::string("done"));
  // While PostgreSQL is down every server answers 503 with Retry-After, naming the catalog (not
  // a 500: the request succeeds once the catalog is back), and 200 again after it restarts.
  ASSERT_TRUE(pg_.stopServer()) << pg_.error();
  for (const auto& server : servers_) {
    HttpResult down = httpRequest(server.port(), http::verb::get, "/api/models/" + std::to_string(model));
    EXPECT_EQ(down.status, 503) << down.body;
    EXPECT_EQ(down.json()["error"]["code"], "unavailable") << down.body;
    EXPECT_TRUE(down.json()["error"]["message"].get<std::string>().starts_with("catalog: PostgreSQL unavailable: "))
        << down.body;
    EXPECT_EQ(down.header("retry-after"), "1") << down.body;
  }
  ASSERT_TRUE(pg_.startServer()) << pg_.error();
  for (const auto& server : servers_) {
    HttpResult back;
    for (int i = 0; i < 150 && back.status != 200; ++i) {  // the reconnect backoff is at most 5 s
      if (i > 0) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      back = httpRequest(server.port(), http::verb::get, "/api/models/" + std::to_string(model));
    }
    EXPECT_EQ(back.status, 200) << "the server did not reconnect: " << back.body;
  }
  expectConsistent();
}

INSTANTIATE_TEST_SUITE_P(Catalogs, MultinodeTest, ::testing::Values("postgresql", "sqlite"),
                         [](const auto& info) { return info.param; });
INSTANTIATE_TEST_SUITE_P(Catalogs, MultinodePostgresTest, ::testing::Values("postgresql"),
                         [](const auto& info) { return info.param; });
