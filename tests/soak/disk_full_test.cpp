// A full disk (issue 19 item 6): the data directory on a small tmpfs the test mounts (root only,
// as CI runs; skipped otherwise), a filler file on the same file system leaving little room.
// Uploads (PUT, tus PATCH) and a bake that run out of space fail with a clear error (507
// Insufficient Storage naming ENOSPC; a failed job naming it), lose nothing (the catalog and
// the files agree, a tus upload keeps what it recorded and resumes once there is room), leave no
// partial file, and the server keeps serving the published version.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/statvfs.h>

#include <cstring>

#include "soak_support.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using namespace patina::soak;

namespace {

constexpr std::uint64_t kMiB = 1u << 20;

class DiskFullTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) {
      GTEST_SKIP() << "mounting a small tmpfs for the data directory needs root (CAP_SYS_ADMIN); CI runs as root";
    }
    ASSERT_EQ(::mount("tmpfs", root_.path().c_str(), "tmpfs", MS_NOSUID | MS_NODEV, "size=32m,mode=0755"), 0)
        << "mount tmpfs on " << root_.path() << ": " << std::strerror(errno);
    mounted_ = true;
    fs::create_directories(data_);
    auto catalog = patina::testsupport::openCatalogFor(data_);
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "disk staff")->first;
    startFaultServer(server_, data_);
    // A published version 1 that must keep serving through everything below.
    model_ = createModel("full");
    auto put = putMesh(generatedPly(root_.path(), "relief", 3000, 1));
    ASSERT_EQ(rawStatus(put), 202) << put;
    const std::int64_t job = json::parse(rawBody(put))["job"];
    ASSERT_EQ(waitForJob(server_.port(), staff_, job)["state"], "done");
    index_ = httpRequest(server_.port(), http::verb::get, versionUrl(1) + "index.json").body;
    ASSERT_FALSE(index_.empty());
  }

  void TearDown() override {
    server_.stop(SIGTERM);  // its workers stop first: none writes after the unmount
    if (mounted_) ::umount2(root_.path().c_str(), MNT_DETACH);
  }

  std::int64_t createModel(const std::string& name) { return patina::soak::createModel(server_, staff_, name); }

  std::string versionUrl(int v) const {
    return "/api/models/" + std::to_string(model_) + "/versions/" + std::to_string(v) + "/";
  }

  // A PUT of the mesh, sent whole even when the server answers early (the answer, raw).
  std::string putMesh(const std::string& body) {
    return rawExchange(
        server_.port(),
        "PUT /api/models/" + std::to_string(model_) +
            "/mesh?filename=mesh.ply HTTP/1.1\r\nHost: x\r\nConnection: close\r\nAuthorization: Bearer " + staff_ +
            "\r\nContent-Type: application/octet-stream\r\nContent-Length: " + std::to_string(body.size()) +
            "\r\n\r\n" + body,
        std::chrono::milliseconds(30000));
  }

  std::uint64_t freeBytes() const {
    struct statvfs st {};
    ::statvfs(root_.path().c_str(), &st);
    return static_cast<std::uint64_t>(st.f_bavail) * st.f_frsize;
  }

  // Fills the file system up to `leave` free bytes (the filler is outside the data directory).
  void fillLeaving(std::uint64_t leave) {
    const std::uint64_t free = freeBytes();
    ASSERT_GT(free, leave);
    std::ofstream out(filler_, std::ios::binary | std::ios::trunc);
    const std::string block(64 * 1024, 'f');
    for (std::uint64_t n = 0; n + block.size() <= free - leave; n += block.size())
      out.write(block.data(), block.size());
    out.close();
    ASSERT_TRUE(out.good() || freeBytes() <= leave) << "cannot write the filler";
  }

  void unfill() { fs::remove(filler_); }

  // The server still answers, with the same version 1.
  void expectStillServing(const std::string& when) {
    EXPECT_EQ(httpRequest(server_.port(), http::verb::get, "/api/health").status, 200) << when;
    EXPECT_EQ(httpRequest(server_.port(), http::verb::get, versionUrl(1) + "index.json").body, index_) << when;
    EXPECT_EQ(httpRequest(server_.port(), http::verb::get, versionUrl(1) + "nodes/0").status, 200) << when;
  }

  void expectNothingLeft(const std::string& when) {
    DataDirReport report = checkDataDir(data_);
    EXPECT_TRUE(report.broken.empty() && report.orphans.empty()) << when << ":\n" << report.text();
  }

  std::size_t uploadRows() { return queryRows(data_, "SELECT id FROM uploads").size(); }

  TempDir root_{"disk-full"};
  const fs::path data_ = root_.path() / "data";
  const fs::path filler_ = root_.path() / "filler";
  bool mounted_ = false;
  ServerProcess server_;
  std::string staff_;
  std::int64_t model_ = 0;
  std::string index_;
};

TEST_F(DiskFullTest, aPutThatRunsOutOfSpaceIs507NamingItRecordsNothingAndLeavesNoPartialFile) {
  const std::size_t rows = uploadRows();
  fillLeaving(2 * kMiB);
  std::string mesh = generatedPly(root_.path(), "relief", 3000, 2);
  mesh += std::string(6 * kMiB, ' ');  // past the room left; the PLY reader never gets it
  const std::string answer = putMesh(mesh);
  ASSERT_EQ(rawStatus(answer), 507) << answer.substr(0, 400);
  json error = json::parse(rawBody(answer), nullptr, false);
  EXPECT_EQ(error["error"]["code"], "insufficient_storage") << answer;
  EXPECT_NE(error["error"]["message"].get<std::string>().find(std::strerror(ENOSPC)), std::string::npos) << answer;
  EXPECT_EQ(uploadRows(), rows) << "nothing recorded";
  expectNothingLeft("after the PUT");
  expectStillServing("after the PUT");
  // With room again the same PUT is taken and baked.
  unfill();
  const std::string again = putMesh(mesh);
  ASSERT_EQ(rawStatus(again), 202) << again.substr(0, 400);
  EXPECT_EQ(waitForJob(server_.port(), staff_, json::parse(rawBody(again))["job"])["state"], "done");
  expectNothingLeft("after the second PUT's bake");
}

TEST_F(DiskFullTest, aTusPatchThatRunsOutOfSpaceKeepsWhatItRecordedAndResumesOnceThereIsRoom) {
  std::string bytes(12 * kMiB, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 11);
  auto created = httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                             tusHeaders(staff_, {{"Upload-Length", std::to_string(bytes.size())}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = created.json()["id"];
  fillLeaving(6 * kMiB);
  const std::string answer = rawExchange(
      server_.port(),
      "PATCH /api/uploads/" + id + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\nAuthorization: Bearer " + staff_ +
          "\r\nTus-Resumable: 1.0.0\r\nUpload-Offset: 0\r\nContent-Type: application/offset+octet-stream\r\n"
          "Content-Length: " +
          std::to_string(bytes.size()) + "\r\n\r\n" + bytes,
      std::chrono::milliseconds(30000));
  ASSERT_EQ(rawStatus(answer), 507) << answer.substr(0, 400);
  EXPECT_NE(rawBody(answer).find(std::strerror(ENOSPC)), std::string::npos) << answer;
  // What was recorded is kept, byte for byte; the upload is partial and resumable.
  auto head = httpRequest(server_.port(), http::verb::head, "/api/uploads/" + id, "", tusHeaders(staff_));
  ASSERT_EQ(head.status, 200);
  const std::size_t offset = std::stoull(head.header("upload-offset"));
  EXPECT_GT(offset, 0u) << "the bytes that fitted were recorded";
  EXPECT_LT(offset, bytes.size());
  const std::string stored = readFile(data_ / ".pending" / "uploads" / "partial" / id);
  ASSERT_GE(stored.size(), offset);
  EXPECT_TRUE(stored.compare(0, offset, bytes, 0, offset) == 0) << "the recorded bytes are intact";
  expectNothingLeft("after the PATCH");
  expectStillServing("after the PATCH");
  unfill();
  auto rest = httpRequest(server_.port(), http::verb::patch, "/api/uploads/" + id, bytes.substr(offset),
                          tusHeaders(staff_, {{"Upload-Offset", std::to_string(offset)},
                                              {"Content-Type", "application/offset+octet-stream"}}));
  ASSERT_EQ(rest.status, 204) << rest.body;
  const auto row = queryRows(data_, "SELECT state, sha256 FROM uploads WHERE id = '" + id + "'");
  ASSERT_EQ(row.size(), 1u);
  EXPECT_EQ(row[0][0], "complete");
  EXPECT_EQ(row[0][1], patina::catalog::sha256Hex(bytes));
  expectNothingLeft("after the resumed PATCH");
}

TEST_F(DiskFullTest, aBakeThatRunsOutOfSpaceFailsNamingItPublishesNothingAndLeavesNoScratch) {
  // The mesh is uploaded while there is room (tus: no bake yet), the bake runs on a full disk.
  const std::string mesh = generatedPly(root_.path(), "relief", 80000, 3);
  auto created = httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                             tusHeaders(staff_, {{"Upload-Length", std::to_string(mesh.size())},
                                                 {"Upload-Metadata", "filename bWVzaC5wbHk="}}));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string id = created.json()["id"];
  auto patched =
      httpRequest(server_.port(), http::verb::patch, "/api/uploads/" + id, mesh,
                  tusHeaders(staff_, {{"Upload-Offset", "0"}, {"Content-Type", "application/offset+octet-stream"}}));
  ASSERT_EQ(patched.status, 204) << patched.body;
  fillLeaving(512 * 1024);
  auto attached =
      httpRequest(server_.port(), http::verb::post, "/api/models/" + std::to_string(model_) + "/attach",
                  json{{"upload", id}, {"as", "mesh"}}.dump(), bearer(staff_, {{"Content-Type", "application/json"}}));
  ASSERT_EQ(attached.status, 202) << attached.body;
  json failed = waitForJob(server_.port(), staff_, attached.json()["job"]);
  ASSERT_EQ(failed["state"], "failed") << failed.dump();
  EXPECT_NE(failed["error"].get<std::string>().find(std::strerror(ENOSPC)), std::string::npos) << failed.dump();
  EXPECT_EQ(queryRows(data_, "SELECT id FROM versions WHERE model_id = " + std::to_string(model_)).size(), 1u)
      << "nothing published";
  expectNothingLeft("after the failed bake");
  expectStillServing("after the failed bake");
  // With room again a re-bake publishes version 2.
  unfill();
  auto baked = httpRequest(server_.port(), http::verb::post, "/api/models/" + std::to_string(model_) + "/bake", "",
                           bearer(staff_));
  ASSERT_EQ(baked.status, 202) << baked.body;
  EXPECT_EQ(waitForJob(server_.port(), staff_, baked.json()["job"])["state"], "done");
  EXPECT_EQ(httpRequest(server_.port(), http::verb::get, versionUrl(2) + "index.json").status, 200);
  expectNothingLeft("after the re-bake");
}

}  // namespace
