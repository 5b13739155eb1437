// The server keeps at most --open-versions published versions open (VersionCache): serving more
// versions than that closes the least recently used ones (their descriptors are released) and
// still answers every version with its own bytes, opened again when asked for. Before the bound,
// every version ever served stayed open until the server ran out of descriptors (found by the
// soak, tests/soak/soak_test.cpp).
#include <filesystem>

#include "server_fixture.h"

using namespace patina::testing;

namespace {

class OpenVersionsTest : public ServerFixture {
 protected:
  // Versions 2..n of the fixture model, each with its own chunk bytes (salt = number).
  void publishVersionsUpTo(int n) {
    auto opened = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite");
    ASSERT_TRUE(opened.isOk()) << opened.status().toString();
    auto& cat = *opened.value();
    for (int number = 2; number <= n; ++number) {
      auto job = cat.enqueueJob(model_, "{}");
      ASSERT_TRUE(job.isOk());
      ASSERT_TRUE(cat.claimJob("fixture", 60000)->has_value());
      fs::path staged = dir_.path() / "staging" / ("v" + std::to_string(number) + ".sqlite");
      writeModelFile(staged, number);
      auto version = patina::catalog::publishStagedVersion(cat, job->id, "fixture", dir_.path(), staged, "[]");
      ASSERT_TRUE(version.isOk()) << version.status().toString();
      ASSERT_EQ(version->number, number);
    }
  }

  // The server's descriptors on files under DATA/models/.
  int openVersionFiles() const {
    int n = 0;
    std::error_code ec;
    const std::string models = (dir_.path() / "models").string();
    for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(server_.pid()) + "/fd", ec)) {
      std::error_code link_ec;
      n += fs::read_symlink(fd.path(), link_ec).string().starts_with(models) ? 1 : 0;
    }
    return n;
  }

  std::string chunkUrl(int version, int node) const {
    return modelPath() + "/versions/" + std::to_string(version) + "/nodes/" + std::to_string(node);
  }
};

TEST_F(OpenVersionsTest, servingMoreVersionsThanTheBoundKeepsOnlyTheBoundOpenAndAnswersEachWithItsBytes) {
  publishVersionsUpTo(6);
  startServer({"--open-versions", "2"});
  for (int round = 0; round < 2; ++round) {
    for (int v = 1; v <= 6; ++v) {
      auto chunk = get(chunkUrl(v, 1));
      ASSERT_EQ(chunk.status, 200) << "version " << v << ": " << chunk.body;
      EXPECT_EQ(chunk.body, chunkBytes(1, v == 1 ? 0 : v)) << "version " << v << ", round " << round;
      EXPECT_LE(openVersionFiles(), 2) << "after version " << v << ", round " << round;
    }
  }
  EXPECT_GE(openVersionFiles(), 1);
}

TEST_F(OpenVersionsTest, aBoundOfZeroVersionsIsRefusedNamingTheArgument) {
  EXPECT_THROW(startServer({"--open-versions", "0"}), std::runtime_error);
}

}  // namespace
