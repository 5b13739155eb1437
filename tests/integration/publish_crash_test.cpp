// Publishing through the blob store (docs/blob_store.md "Publishing a version"), against real
// processes: a patina-server takes the upload, a patina-bake worker child bakes it and is killed
// (PATINA_FAILPOINT, SIGKILL) between the steps — after writing the version's files, after the
// catalog commit — or runs out of blob-store space. After each: the catalog and the files agree,
// nothing half-published is served, and the next worker finishes the job with exactly one version.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>

#include <set>

#include "generate/generate.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

class PublishCrashTest : public ::testing::Test {
 protected:
  void SetUp() override {
    {
      auto catalog = patina::testsupport::openCatalogFor(dir_.path());
      ASSERT_TRUE(catalog.isOk());
      staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
    }
    auto mesh = patina::bake::generateMesh({"relief", 4000, 5});
    ASSERT_TRUE(mesh.isOk());
    ASSERT_TRUE(patina::bake::writePly(*mesh, dir_.path() / "relief.ply").isOk());
    server_.start(dir_.path());
    auto created = httpRequest(
        server_.port(), http::verb::post, "/api/models",
        json{{"name", "relief"}, {"scene", {{"version", 1}, {"kind", "object"}, {"effects", json::object()}}}}.dump(),
        {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/json"}});
    ASSERT_EQ(created.status, 201) << created.body;
    model_ = created.json()["id"];
    auto put = httpRequest(server_.port(), http::verb::put,
                           "/api/models/" + std::to_string(model_) + "/mesh?filename=relief.ply",
                           readFile(dir_.path() / "relief.ply"),
                           {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/octet-stream"}});
    ASSERT_EQ(put.status, 202) << put.body;
    job_ = put.json()["job"];
  }

  // Runs one `patina-bake --data DIR --exit-when-idle` worker to its end; the wait status.
  int runWorker(const std::string& failpoint, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {binaryPath("patina-bake").string(),
                                     "--data",
                                     dir_.path().string(),
                                     "--exit-when-idle",
                                     "--lease-ms",
                                     "1000",
                                     "--heartbeat-ms",
                                     "200",
                                     "--poll-ms",
                                     "50"};
    std::vector<std::string> catalog = patina::testsupport::catalogArgsFor(dir_.path());
    args.insert(args.end(), catalog.begin(), catalog.end());
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_strings;
    for (char** e = environ; *e != nullptr; ++e) {
      if (!std::string_view(*e).starts_with("PATINA_FAILPOINT=")) env_strings.emplace_back(*e);
    }
    if (!failpoint.empty()) env_strings.push_back("PATINA_FAILPOINT=" + failpoint);
    std::vector<char*> envp;
    envp.reserve(env_strings.size() + 1);
    for (auto& e : env_strings) envp.push_back(e.data());
    envp.push_back(nullptr);
    pid_t pid = 0;
    EXPECT_EQ(posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()), 0);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return status;
  }

  std::unique_ptr<patina::catalog::Catalog> catalog() {
    return std::move(patina::testsupport::openCatalogFor(dir_.path()).value());
  }

  // Every regular file under DATA/models/, relative to DATA.
  std::set<std::string> modelFiles() const {
    std::set<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::recursive_directory_iterator(dir_.path() / "models", ec)) {
      if (e.is_regular_file()) out.insert(e.path().lexically_relative(dir_.path()).generic_string());
    }
    return out;
  }

  std::set<std::string> versionFiles(int number) const {
    const std::string folder = "models/" + std::to_string(model_) + "/" + std::to_string(number) + "/";
    return {folder + "chunks.pack", folder + "index.json"};
  }

  // The model's versions, and that each is served.
  std::vector<patina::catalog::Version> servedVersions() {
    auto versions = catalog()->listVersions(model_).value();
    for (const auto& v : versions) {
      auto index = httpRequest(
          server_.port(), http::verb::get,
          "/api/models/" + std::to_string(model_) + "/versions/" + std::to_string(v.number) + "/index.json");
      EXPECT_EQ(index.status, 200) << index.body;
    }
    return versions;
  }

  TempDir dir_{"publish-crash"};
  ServerProcess server_;
  std::string staff_;
  std::int64_t model_ = 0;
  std::int64_t job_ = 0;
};

TEST_F(PublishCrashTest, aWorkerKilledAfterWritingTheFilesPublishesNothingAndTheRetryPublishesOnce) {
  int status = runWorker("publish.afterBlobs");
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  // The files are there, complete, but no row names them: nothing is published or served.
  EXPECT_EQ(modelFiles(), versionFiles(1));
  EXPECT_TRUE(servedVersions().empty());
  EXPECT_EQ(
      httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model_) + "/versions/1/index.json")
          .status,
      404);
  // Within the grace period the orphan is left alone (it could be a live worker's): the retry
  // takes the next number.
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // the dead worker's lease ends
  status = runWorker("", {"--orphan-grace-ms", "600000"});
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  auto job = catalog()->job(job_).value();
  EXPECT_EQ(patina::catalog::jobStateName(job.state), std::string("done")) << job.error;
  auto versions = servedVersions();
  ASSERT_EQ(versions.size(), 1u) << "exactly one version";
  EXPECT_EQ(versions[0].number, 2);
  EXPECT_EQ(versions[0].path, "models/" + std::to_string(model_) + "/2");
  std::set<std::string> both = versionFiles(1);
  both.merge(versionFiles(2));
  EXPECT_EQ(modelFiles(), both);
  // Past the grace period the next sweep removes the orphan and keeps the version.
  ASSERT_TRUE(catalog()->sweepOrphanFiles(dir_.path(), 0).isOk());
  EXPECT_EQ(modelFiles(), versionFiles(2));
  EXPECT_EQ(servedVersions().size(), 1u);
}

TEST_F(PublishCrashTest, aRetryAfterTheGracePeriodSweepsTheOrphanAndPublishesVersionOne) {
  int status = runWorker("publish.afterBlobs");
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  status = runWorker("", {"--orphan-grace-ms", "0"});
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  auto versions = servedVersions();
  ASSERT_EQ(versions.size(), 1u);
  EXPECT_EQ(versions[0].number, 1);
  EXPECT_EQ(modelFiles(), versionFiles(1));
  EXPECT_FALSE(fs::exists(dir_.path() / "staging" / ("job" + std::to_string(job_))));
}

TEST_F(PublishCrashTest, aWorkerKilledAfterTheCommitLeavesACompleteVersion) {
  int status = runWorker("publish.afterCommit");
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  auto job = catalog()->job(job_).value();
  EXPECT_EQ(patina::catalog::jobStateName(job.state), std::string("done"));
  auto versions = servedVersions();
  ASSERT_EQ(versions.size(), 1u);
  EXPECT_EQ(modelFiles(), versionFiles(1));
  auto pack =
      httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model_) + "/versions/1/chunks.pack");
  EXPECT_EQ(pack.status, 200);
  EXPECT_EQ(pack.body, readFile(dir_.path() / *versionFiles(1).begin()));
}

TEST_F(PublishCrashTest, aFullBlobStoreFailsTheJobWithTheReasonAndPublishesNothing) {
  // Room for what DATA holds now (the upload, the catalog) and not much more.
  std::uintmax_t used = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir_.path())) {
    if (e.is_regular_file()) used += e.file_size();
  }
  int status = runWorker("", {"--blob-quota", std::to_string(used + 64 * 1024)});
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  auto job = catalog()->job(job_).value();
  EXPECT_EQ(patina::catalog::jobStateName(job.state), std::string("failed"));
  EXPECT_TRUE(job.error.starts_with("publish: models/" + std::to_string(model_) + "/1/")) << job.error;
  EXPECT_TRUE(job.error.ends_with("bytes is full")) << job.error;
  EXPECT_TRUE(servedVersions().empty());
  EXPECT_TRUE(modelFiles().empty());
  auto m = httpRequest(server_.port(), http::verb::get, "/api/jobs/" + std::to_string(job_), "",
                       {{"Authorization", "Bearer " + staff_}});
  EXPECT_EQ(m.json()["state"], "failed");
  EXPECT_EQ(m.json()["error"], job.error);
}

}  // namespace
