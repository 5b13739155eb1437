// Issue 12 item 4, against real patina-server and patina-bake processes: the server's
// descriptors are close-on-exec and workers start with only stdio, so no worker holds the
// listening socket (a restart right after `kill -9` of the server binds the same port) or a
// client's connection; a bake cut off by a server stop goes back to the queue without using
// one of the job's attempts.
#include <gtest/gtest.h>

#include <filesystem>

#include "patina/catalog/catalog.h"
#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

const fs::path kIgea = fs::path(PATINA_SHARED_DATA) / "igea.ply";

// The targets of /proc/<pid>/fd/* that are sockets ("socket:[inode]").
std::vector<std::string> socketsOf(pid_t pid) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::string target = fs::read_symlink(fd.path(), ec).string();
    if (!ec && target.starts_with("socket:")) out.push_back(fd.path().filename().string() + " -> " + target);
  }
  return out;
}

std::string joined(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += s + "; ";
  return out;
}

// Waits (up to 10 s) until the server supervises exactly one worker other than `not_pid`.
// The supervised worker once it runs patina-bake: posix_spawn's child is visible in /proc before
// it has closed the server's descriptors and exec'd, so a child whose image is still the
// server's is not the worker yet (reading its descriptors then would see the server's).
bool runsPatinaBake(pid_t pid) {
  std::error_code ec;
  auto exe = std::filesystem::read_symlink("/proc/" + std::to_string(pid) + "/exe", ec);
  return !ec && exe.filename() == "patina-bake";
}

pid_t waitForWorker(const ServerProcess& server, pid_t not_pid = -1) {
  for (int i = 0; i < 500; ++i) {
    auto children = server.children();
    if (children.size() == 1 && children[0] != not_pid && runsPatinaBake(children[0])) return children[0];
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

// A kept-alive client connection that has been answered once (so the server accepted it and
// holds its socket).
class IdleClient {
 public:
  explicit IdleClient(unsigned short port) : stream_(ioc_) {
    stream_.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    http::request<http::empty_body> req{http::verb::get, "/api/health", 11};
    req.set(http::field::host, "127.0.0.1");
    http::write(stream_, req);
    beast::flat_buffer buffer;
    http::response<http::string_body> res;
    http::read(stream_, buffer, res);
    status_ = res.result_int();
  }
  int status() const { return status_; }

 private:
  net::io_context ioc_;
  beast::tcp_stream stream_;
  int status_ = 0;
};

class ServerLifecycleTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
  }

  std::vector<std::string> workerArgs(std::vector<std::string> extra = {}) const {
    std::vector<std::string> args = {
        "--workers",    "1",   "--worker-arg", "--lease-ms", "--worker-arg", "1500", "--worker-arg", "--heartbeat-ms",
        "--worker-arg", "200", "--worker-arg", "--poll-ms",  "--worker-arg", "100"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }

  std::map<std::string, std::string> auth(std::map<std::string, std::string> h = {}) const {
    h["Authorization"] = "Bearer " + staff_;
    return h;
  }

  // A model with igea uploaded; returns the bake job, once a worker runs a stage of it.
  std::int64_t startIgeaBake(ServerProcess& server) {
    auto model = httpRequest(
        server.port(), http::verb::post, "/api/models",
        json{{"name", "igea"}, {"scene", {{"version", 1}, {"kind", "object"}, {"effects", json::object()}}}}.dump(),
        auth({{"Content-Type", "application/json"}}));
    EXPECT_EQ(model.status, 201) << model.body;
    auto put =
        httpRequest(server.port(), http::verb::put,
                    "/api/models/" + std::to_string(model.json()["id"].get<std::int64_t>()) + "/mesh?filename=igea.ply",
                    readFile(kIgea), auth({{"Content-Type", "application/octet-stream"}}));
    EXPECT_EQ(put.status, 202) << put.body;
    std::int64_t job = put.json().value("job", std::int64_t{0});
    for (int i = 0; i < 1000; ++i) {
      json state = httpRequest(server.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", auth()).json();
      if (state["state"] == "running" && !state["stage"].get<std::string>().empty()) return job;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    ADD_FAILURE() << "job " << job << " never started";
    return job;
  }

  patina::catalog::Job jobInCatalog(std::int64_t job) {
    return patina::testsupport::openCatalogFor(dir_.path()).value()->job(job).value();
  }

  TempDir dir_{"lifecycle"};
  ServerProcess server_;
  std::string staff_;
};

}  // namespace

TEST_F(ServerLifecycleTest, restartRightAfterSigkillOfTheServerBindsTheSamePort) {
  server_.start(dir_.path(), workerArgs());
  const unsigned short port = server_.port();
  pid_t worker = waitForWorker(server_);
  ASSERT_GT(worker, 0);
  EXPECT_EQ(joined(socketsOf(worker)), "") << "the worker holds sockets of the server";
  server_.stop(SIGKILL);
  // Right away, while the orphaned worker is still stopping.
  ServerProcess again;
  ASSERT_NO_THROW(again.start(dir_.path(), workerArgs({"--port", std::to_string(port)})));
  EXPECT_EQ(again.port(), port);
  EXPECT_EQ(httpRequest(port, http::verb::get, "/api/health").status, 200);
}

TEST_F(ServerLifecycleTest, workerRespawnedWhileClientsAreConnectedHoldsNoneOfTheirSockets) {
  server_.start(dir_.path(), workerArgs());
  pid_t first = waitForWorker(server_);
  ASSERT_GT(first, 0);
  std::vector<std::unique_ptr<IdleClient>> clients;
  for (int i = 0; i < 4; ++i) {
    clients.push_back(std::make_unique<IdleClient>(server_.port()));
    ASSERT_EQ(clients.back()->status(), 200);
  }
  WsClient ws(server_.port());
  ASSERT_FALSE(socketsOf(server_.pid()).empty()) << "the server holds its listener and the clients' sockets";
  ASSERT_EQ(::kill(first, SIGKILL), 0);
  pid_t respawned = waitForWorker(server_, first);
  ASSERT_GT(respawned, 0) << "the worker was not respawned";
  // On SQLite the worker has no socket at all; on PostgreSQL only its own catalog connections,
  // never one of the server's (the listener, the clients').
  std::vector<std::string> server_sockets;
  for (const std::string& s : socketsOf(server_.pid())) server_sockets.push_back(s.substr(s.find("socket:")));
  std::vector<std::string> shared;
  for (const std::string& s : socketsOf(respawned)) {
    if (std::find(server_sockets.begin(), server_sockets.end(), s.substr(s.find("socket:"))) != server_sockets.end()) {
      shared.push_back(s);
    }
  }
  EXPECT_EQ(joined(shared), "") << "the respawned worker holds sockets of the server or its clients";
  if (!patina::testsupport::catalogIsPostgres()) EXPECT_EQ(joined(socketsOf(respawned)), "");
  // Only stdio is inherited: every other descriptor of the worker is one it opened itself
  // (files under the data directory).
  std::error_code ec;
  for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(respawned) + "/fd", ec)) {
    int n = std::stoi(fd.path().filename().string());
    if (n <= 2) continue;
    std::error_code link_ec;
    std::string target = fs::read_symlink(fd.path(), link_ec).string();
    // A descriptor the worker closed between the listing and the readlink (SQLite opens and
    // closes its journal) is gone, not inherited: an inherited one stays open.
    if (link_ec) continue;
    EXPECT_TRUE(target.starts_with(dir_.path().string()) || target.starts_with("anon_inode:") ||
                target.starts_with("pipe:") || target.starts_with("/dev/") || target.starts_with("/proc/") ||
                target.starts_with("/tmp/") || target.starts_with("/usr/") || target.starts_with("/etc/"))
        << "fd " << n << " -> " << target;
  }
  ws.close();
}

TEST_F(ServerLifecycleTest, serverStopMidBakeRequeuesTheJobWithoutUsingAnAttempt) {
  ASSERT_TRUE(fs::exists(kIgea)) << "needs ../shared/data/igea.ply";
  server_.start(dir_.path(), workerArgs());
  std::int64_t job = startIgeaBake(server_);
  EXPECT_EQ(jobInCatalog(job).attempts, 1);
  server_.stop(SIGTERM);  // returns once the server (and so its workers) ended
  auto stopped = jobInCatalog(job);
  EXPECT_EQ(patina::catalog::jobStateName(stopped.state), std::string("queued"));
  EXPECT_EQ(stopped.attempts, 0);
  EXPECT_EQ(stopped.error, "worker stopped before the bake finished");
  server_.start(dir_.path(), workerArgs());
  json done = waitForJob(server_.port(), staff_, job);
  EXPECT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(done["attempts"], 1);
}

TEST_F(ServerLifecycleTest, serverSigkillMidBakeRequeuesTheJobWithoutUsingAnAttempt) {
  ASSERT_TRUE(fs::exists(kIgea)) << "needs ../shared/data/igea.ply";
  server_.start(dir_.path(), workerArgs());
  std::int64_t job = startIgeaBake(server_);
  server_.stop(SIGKILL);
  // The orphaned worker is told to stop (SIGTERM on its parent's death) and gives the job back.
  patina::catalog::Job stopped;
  for (int i = 0; i < 300; ++i) {
    stopped = jobInCatalog(job);
    if (stopped.state != patina::catalog::JobState::kRunning) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(patina::catalog::jobStateName(stopped.state), std::string("queued"));
  EXPECT_EQ(stopped.attempts, 0);
  server_.start(dir_.path(), workerArgs());
  json done = waitForJob(server_.port(), staff_, job);
  EXPECT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(done["attempts"], 1);
}
