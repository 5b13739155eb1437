// A scan of several files as one ZIP (issue 16 item 1, protocol/scan_archive.h): Spot zipped
// ingests with its texture; traversal names, symlinks, zip bombs, several meshes and an OBJ
// whose map_Kd is missing are each refused naming the entry.
#include <gtest/gtest.h>
#include <unistd.h>
#include <zip.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "patina/protocol/scan_archive.h"
#include "stages/stages.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
const fs::path kSpot = fs::path(PATINA_SOURCE_DIR) / "../shared/data/spot";

struct Entry {
  std::string name;
  std::string bytes;
  bool symlink = false;
};

class ScanArchiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina-scan-archive-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path zip(const std::string& name, const std::vector<Entry>& entries) {
    fs::path file = dir_ / name;
    int error = 0;
    zip_t* z = zip_open(file.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
    EXPECT_NE(z, nullptr);
    for (const Entry& e : entries) {
      zip_source_t* src = zip_source_buffer(z, e.bytes.data(), e.bytes.size(), 0);
      const zip_int64_t index = zip_file_add(z, e.name.c_str(), src, ZIP_FL_ENC_UTF_8);
      EXPECT_GE(index, 0) << e.name << ": " << zip_strerror(z);
      if (e.symlink) {
        zip_file_set_external_attributes(z, static_cast<zip_uint64_t>(index), 0, ZIP_OPSYS_UNIX, 0120777u << 16);
      }
    }
    EXPECT_EQ(zip_close(z), 0);
    return file;
  }

  // The ingest stage on `mesh`: its report, or the message it failed with.
  static std::pair<nlohmann::json, std::string> ingest(const fs::path& mesh, Mesh* out = nullptr) {
    BakeInputs inputs;
    inputs.mesh = mesh;
    BakeState state;
    state.inputs = &inputs;
    BakeObserver observer;
    StageContext context("ingest", observer);
    try {
      nlohmann::json report = ingestStage(state, context);
      if (out) *out = state.mesh;
      return {report, ""};
    } catch (const StageError& e) {
      return {nullptr, e.status().message()};
    }
  }

  fs::path dir_;
};

const std::string kTriangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";

TEST_F(ScanArchiveTest, SpotZippedIngestsWithItsTexture) {
  ASSERT_TRUE(fs::exists(kSpot / "spot_triangulated.obj")) << kSpot << " is missing (../shared/data)";
  const fs::path archive =
      zip("spot.zip", {{"spot/", ""},
                       {"spot/spot_triangulated.obj", testsupport::readFile(kSpot / "spot_triangulated.obj")},
                       {"spot/spot_texture.png", testsupport::readFile(kSpot / "spot_texture.png")}});
  Mesh mesh;
  auto [report, error] = ingest(archive, &mesh);
  ASSERT_EQ(error, "");
  EXPECT_EQ(report["file"], "spot.zip: spot/spot_triangulated.obj");
  EXPECT_EQ(report["triangles"], 5856);
  EXPECT_EQ(report["colorSource"], "texture");
  EXPECT_TRUE(mesh.hasColors());
  // Same colours as the unzipped scan.
  BakeInputs direct;
  Mesh unzipped;
  auto [direct_report, direct_error] = ingest(kSpot / "spot_triangulated.obj", &unzipped);
  ASSERT_EQ(direct_error, "");
  EXPECT_EQ(mesh.colors, unzipped.colors);
  // The unpacked folder is gone.
  for (const auto& entry : fs::directory_iterator(fs::temp_directory_path())) {
    EXPECT_EQ(entry.path().filename().string().rfind("patina-scan-" + std::to_string(::getpid()) + "-unzip", 0),
              std::string::npos)
        << entry.path();
  }
}

TEST_F(ScanArchiveTest, BadArchivesAreRefusedNamingTheEntry) {
  struct Case {
    std::string file;
    std::vector<Entry> entries;
    std::string message;
  };
  const std::string zeros(std::size_t{64} << 20, '\0');
  const std::vector<Case> cases = {
      {"traversal.zip",
       {{"scan.obj", kTriangle}, {"../evil.png", "x"}},
       "traversal.zip: entry '../evil.png': a name climbing out of the archive ('..')"},
      {"deep.zip",
       {{"scan.obj", kTriangle}, {"a/../../evil.png", "x"}},
       "deep.zip: entry 'a/../../evil.png': a name climbing out"},
      {"absolute.zip",
       {{"scan.obj", kTriangle}, {"/etc/evil", "x"}},
       "absolute.zip: entry '/etc/evil': an absolute name"},
      {"backslash.zip",
       {{"scan.obj", kTriangle}, {"..\\evil.png", "x"}},
       "backslash.zip: entry '..\\evil.png': a backslash"},
      {"symlink.zip",
       {{"scan.obj", kTriangle}, {"tex.png", "/etc/passwd", true}},
       "symlink.zip: entry 'tex.png': a symbolic link"},
      {"bomb.zip", {{"scan.obj", kTriangle}, {"zeros.bin", zeros}}, "bomb.zip: entry 'zeros.bin': "},
      {"two.zip",
       {{"a.obj", kTriangle}, {"b.ply", "ply\n"}},
       "two.zip: several meshes in the archive ('a.obj', 'b.ply')"},
      {"none.zip", {{"readme.txt", "hi"}}, "none.zip: no mesh in the archive"},
      {"missing.zip",
       {{"scan.obj", "mtllib scan.mtl\nvt 0 0\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1/1 2/1 3/1\n"},
        {"scan.mtl", "newmtl a\nmap_Kd textures/atlas.png\n"}},
       "missing.zip: scan.mtl: line 2: map_Kd 'textures/atlas.png': no such file in the upload"},
  };
  for (const Case& c : cases) {
    const fs::path archive = zip(c.file, c.entries);
    auto [report, error] = ingest(archive);
    EXPECT_NE(error.find(c.message), std::string::npos) << c.file << ": " << error;
    if (c.file == "bomb.zip") EXPECT_NE(error.find("a zip bomb?"), std::string::npos) << error;
    // The server's check at upload says the same for the archive-level rules.
    if (c.file != "missing.zip" && c.file != "two.zip" && c.file != "none.zip") {
      auto checked = protocol::checkScanArchive(archive, c.file);
      ASSERT_FALSE(checked.isOk()) << c.file;
      EXPECT_NE(checked.status().message().find(c.message), std::string::npos) << checked.status().message();
    }
  }
}

TEST_F(ScanArchiveTest, TooManyEntriesAndTooManyBytesAreRefused) {
  const fs::path archive = zip("many.zip", {{"a.obj", kTriangle}, {"b.txt", "b"}, {"c.txt", "c"}});
  protocol::ScanArchiveLimits limits;
  limits.max_entries = 2;
  auto checked = protocol::checkScanArchive(archive, "many.zip", limits);
  ASSERT_FALSE(checked.isOk());
  EXPECT_EQ(checked.status().message(), "many.zip: 3 entries (at most 2)");
  limits = {};
  limits.max_total_bytes = 30;
  checked = protocol::checkScanArchive(archive, "many.zip", limits);
  ASSERT_FALSE(checked.isOk());
  EXPECT_NE(checked.status().message().find("the archive inflates to more than"), std::string::npos);
  EXPECT_FALSE(protocol::checkScanArchive(dir_ / "many.zip.none", "x.zip").isOk());
  std::ofstream(dir_ / "junk.zip") << "PK\x03\x04 not really";
  checked = protocol::checkScanArchive(dir_ / "junk.zip", "junk.zip");
  ASSERT_FALSE(checked.isOk());
  EXPECT_EQ(checked.status().message().rfind("junk.zip: not a readable ZIP archive", 0), 0u)
      << checked.status().message();
}

}  // namespace
}  // namespace patina::bake
