// Publishing through the blob store (docs/blob_store.md "Publishing a version"), against real
// processes: a patina-server takes the upload, a patina-bake worker child bakes it and is killed
// (PATINA_FAILPOINT, SIGKILL) between the steps — after writing the version's files, after the
// catalog commit — or runs out of blob-store space. After each: the catalog and the files agree,
// nothing half-published is served, and the next worker finishes the job with exactly one version.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>

#include <map>
#include <set>
#include <thread>

#include "generate/generate.h"
#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"
#include "test_catalog.h"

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
  int runWorker(const std::string& failpoint, const std::vector<std::string>& extra = {}) {
    return patina::testsupport::runWorkerOnce(binaryPath("patina-bake"), dir_.path(), failpoint, extra);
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

  // A published version's files: the pack, the index and the thumbnail the worker renders at
  // publish (issue 19), which goes up before the index.
  std::set<std::string> versionFiles(int number) const {
    const std::string folder = "models/" + std::to_string(model_) + "/" + std::to_string(number) + "/";
    return {folder + "chunks.pack", folder + "index.json", folder + "thumbnail.png"};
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
  // Room for what DATA holds now (the upload, the catalog) and less than the version's pack (the
  // bake cache's entries, written through the same store, fail first and are only a metric).
  std::uintmax_t used = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir_.path())) {
    if (e.is_regular_file()) used += e.file_size();
  }
  int status = runWorker("", {"--blob-quota", std::to_string(used + 4 * 1024)});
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

// The bake cache through the blob store: a worker killed halfway through writing an entry leaves
// no entry (only the store's hidden temporary); the retry bakes, publishes once and fills the
// cache, and its sweep (grace 0) removes the temporary.
TEST_F(PublishCrashTest, aWorkerKilledMidCacheWriteLeavesNoEntryAndTheRetrySweepsItsTemporary) {
  int status = runWorker("bakeCache.midWrite");
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  const std::string prefix = "cache/model" + std::to_string(model_) + "/";
  patina::blobstore::LocalBlobStore blobs(dir_.path());
  EXPECT_TRUE(blobs.list(prefix).value().empty()) << "no entry, whole or cut";
  auto temporaries = [&] {
    int n = 0;
    std::error_code ec;
    for (const auto& e : fs::recursive_directory_iterator(dir_.path() / "cache", ec)) {
      n += e.path().filename().string().find(".tmp-") != std::string::npos ? 1 : 0;
    }
    return n;
  };
  EXPECT_EQ(temporaries(), 1) << "the killed writer's temporary";
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // the dead worker's lease ends
  status = runWorker("", {"--orphan-grace-ms", "0"});
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  auto job = catalog()->job(job_).value();
  EXPECT_EQ(patina::catalog::jobStateName(job.state), std::string("done")) << job.error;
  EXPECT_EQ(servedVersions().size(), 1u);
  EXPECT_EQ(temporaries(), 0);
  const auto entries = blobs.list(prefix).value();
  EXPECT_FALSE(entries.empty()) << "the retry's entries are committed";
  for (const auto& e : entries) EXPECT_TRUE(e.key.ends_with(".bin")) << e.key;
}

// Uploads through the blob store, a server killed mid-write (docs/blob_store.md "Uploads").
class UploadCrashTest : public PublishCrashTest {
 protected:
  patina::blobstore::LocalBlobStore blobs() const { return patina::blobstore::LocalBlobStore(dir_.path()); }

  // A connection that has sent `head` and `body_part` and stays open (the rest never comes).
  std::unique_ptr<tcp::socket> sendPart(const std::string& head, const std::string& body_part) {
    auto socket = std::make_unique<tcp::socket>(ioc_);
    socket->connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
    net::write(*socket, net::buffer(head + body_part));
    return socket;
  }

  // Waits until the pending blob under `prefix` holds at least `bytes`; its key.
  std::string waitForPending(const std::string& prefix, std::uint64_t bytes) {
    for (int i = 0; i < 500; ++i) {
      auto pending = blobs().listPending(prefix).value();
      if (pending.size() == 1 && pending[0].size >= bytes) return pending[0].key;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ADD_FAILURE() << "no pending blob under " << prefix << " with " << bytes << " bytes";
    return "";
  }

  std::vector<std::string> uploadKeys() {
    std::vector<std::string> keys;
    const auto listed = blobs().list("uploads/").value();
    keys.reserve(listed.size());
    for (const auto& b : listed) keys.push_back(b.key);
    return keys;
  }

  net::io_context ioc_;
};

// A PUT cut off by SIGKILL: its bytes are a pending blob, never an upload (no blob under a content
// key, no row); a restarted server leaves it alone (another server might be writing it), and the
// sweep removes it once past the grace period, keeping the recorded upload.
TEST_F(UploadCrashTest, aServerKilledMidPutLeavesOnlyAPendingBlobThatTheSweepRemoves) {
  const std::vector<std::string> before = uploadKeys();
  ASSERT_EQ(before.size(), 1u) << "the fixture's mesh";
  const std::string head = "PUT /api/models/" + std::to_string(model_) +
                           "/photos/p.jpg HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
                           "\r\nContent-Type: image/jpeg\r\nContent-Length: 4000000\r\n\r\n";
  auto socket = sendPart(head, std::string(300000, 'j'));
  const std::string key = waitForPending("uploads/partial/put-", 300000);
  ASSERT_FALSE(key.empty());
  server_.stop(SIGKILL);
  socket.reset();
  EXPECT_EQ(uploadKeys(), before);
  server_.start(dir_.path());
  EXPECT_EQ(blobs().listPending("uploads/").value().size(), 1u) << "a restart deletes nothing";
  EXPECT_EQ(catalog()->sweepOrphanFiles(dir_.path(), 600000).value(), 0) << "within the grace period";
  EXPECT_EQ(blobs().listPending("uploads/").value().size(), 1u);
  EXPECT_EQ(catalog()->sweepOrphanFiles(dir_.path(), 0).value(), 1);
  EXPECT_TRUE(blobs().listPending("").value().empty());
  EXPECT_EQ(uploadKeys(), before) << "the recorded upload is kept";
  EXPECT_TRUE(fs::is_empty(dir_.path() / ".pending")) << "no pending file or folder is left";
}

// A tus PATCH cut off by SIGKILL resumes after a restart at the offset the catalog recorded (the
// bytes past it, never recorded, are dropped); the sweep never touches a partial upload's bytes;
// the completed upload is the blob of its hash.
TEST_F(UploadCrashTest, aServerKilledMidTusPatchResumesAtTheRecordedOffsetAfterARestart) {
  constexpr std::size_t kMiB = 1u << 20;
  std::string bytes(10 * kMiB, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 13);
  const std::map<std::string, std::string> tus = {{"Authorization", "Bearer " + staff_}, {"Tus-Resumable", "1.0.0"}};
  auto with = [&](std::map<std::string, std::string> extra) {
    extra.insert(tus.begin(), tus.end());
    return extra;
  };
  auto created = httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                             with({{"Upload-Length", std::to_string(bytes.size())}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = created.json()["id"];
  const std::string location = "/api/uploads/" + id;
  EXPECT_EQ(blobs().listPending("uploads/partial/").value().at(0).key, "uploads/partial/" + id);
  const std::string head = "PATCH " + location + " HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
                           "\r\nTus-Resumable: 1.0.0\r\nUpload-Offset: 0\r\nContent-Type: "
                           "application/offset+octet-stream\r\nContent-Length: " +
                           std::to_string(bytes.size()) + "\r\n\r\n";
  auto socket = sendPart(head, bytes.substr(0, 6 * kMiB));
  ASSERT_FALSE(waitForPending("uploads/partial/" + id, 6 * kMiB).empty());
  // The catalog has recorded at least the first 4 MiB (every 4 MiB, synced first).
  for (int i = 0; i < 500 && catalog()->upload(id).value().offset < static_cast<std::int64_t>(4 * kMiB); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  server_.stop(SIGKILL);
  socket.reset();
  EXPECT_EQ(catalog()->sweepOrphanFiles(dir_.path(), 0).value(), 0) << "a partial upload's bytes are kept";
  server_.start(dir_.path());
  auto resumed = httpRequest(server_.port(), http::verb::head, location, "", tus);
  ASSERT_EQ(resumed.status, 200);
  const std::int64_t offset = std::stoll(resumed.header("upload-offset"));
  EXPECT_GE(offset, static_cast<std::int64_t>(4 * kMiB));
  EXPECT_LE(offset, static_cast<std::int64_t>(6 * kMiB));
  EXPECT_EQ(offset, catalog()->upload(id).value().offset);
  auto rest = httpRequest(
      server_.port(), http::verb::patch, location, bytes.substr(static_cast<std::size_t>(offset)),
      with({{"Upload-Offset", std::to_string(offset)}, {"Content-Type", "application/offset+octet-stream"}}));
  ASSERT_EQ(rest.status, 204) << rest.body;
  const std::string sha = patina::catalog::sha256Hex(bytes);
  EXPECT_EQ(catalog()->upload(id).value().sha256, sha);
  EXPECT_EQ(readFile(dir_.path() / "uploads" / sha), bytes);
  EXPECT_TRUE(blobs().listPending("").value().empty());
}

}  // namespace
