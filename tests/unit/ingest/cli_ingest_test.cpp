// The real patina-bake binary: summaries on stdout, "patina-bake: <message>" on stderr and the
// documented exit codes (bake-worker/src/cli.h) for every bad-input class.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ingest_test_util.h"

namespace patina::bake {
namespace {

using testing::Bytes;
using testing::runPatinaBake;
using testing::ScratchDir;

std::string quoted(const testing::fs::path& p) { return "'" + p.string() + "'"; }

TEST(CliIngest, printsTheIgeaSummary) {
  ScratchDir dir;
  const auto r = runPatinaBake("ingest --mesh " + quoted(testing::sharedData("igea.ply")), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("vertices"), 134345);
  EXPECT_EQ(j.at("triangles"), 268686);
  EXPECT_EQ(j.at("format"), "ply-binary-little-endian");
}

TEST(CliIngest, printsTheBunnySummary) {
  ScratchDir dir;
  const auto r = runPatinaBake("ingest --mesh " + quoted(testing::sharedData("stanford-bunny.obj")), dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out).at("triangles"), 69451);
}

struct BadInput {
  std::string file;
  std::string bytes;
  int exit_code;
  std::string message;  // after "<path>: "
};

std::string plyHeader(int v, int f, const std::string& fmt) {
  return "ply\nformat " + fmt + " 1.0\nelement vertex " + std::to_string(v) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(f) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

TEST(CliIngest, everyBadInputClassExitsWithItsCodeAndMessage) {
  Bytes truncated;
  truncated.text(plyHeader(3, 1, "binary_little_endian")).f32(0).f32(0).f32(0).f32(1);
  Bytes stl;
  stl.text(std::string(80, ' ')).u32(1000);
  for (int i = 0; i < 12; ++i) stl.f32(0);
  stl.put<std::uint16_t>(0);
  std::string noise;
  for (int i = 0; i < 1000; ++i) noise += static_cast<char>((i * 7919 + 13) % 251);
  const std::vector<BadInput> cases = {
      {"nan.ply", plyHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 NaN 0\n3 0 1 2\n", 65, "vertex 2: coordinate y is NaN"},
      {"inf.obj", "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n", 65, "line 2: coordinate x is infinite"},
      {"range.ply", plyHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", 65,
       "face 0: vertex index 3 out of range (3 vertices)"},
      {"zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", 65, "line 4: vertex index 0 (OBJ indices start at 1)"},
      {"cut.ply", truncated.str(), 65, "vertex 1: file truncated (header declares 3 vertex elements)"},
      {"lies.ply", plyHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 2 1 0\n", 65,
       "data after the last element (the header counts do not match the data)"},
      {"noise.dat", noise, 67, "unknown format (not PLY, OBJ, STL or glTF)"},
      {"empty.obj", "# nothing but vertices\nv 0 0 0\nv 1 0 0\n", 65,
       "no triangles (the file has 2 vertices and no faces)"},
      {"count.stl", stl.str(), 65, "triangle 1: file truncated (header declares 1000 triangles, the file holds 1)"},
  };
  for (const BadInput& c : cases) {
    SCOPED_TRACE(c.file);
    ScratchDir dir;
    const auto path = dir.write(c.file, c.bytes);
    const auto r = runPatinaBake("ingest --mesh " + quoted(path), dir);
    EXPECT_EQ(r.exit_code, c.exit_code);
    EXPECT_EQ(r.err, "patina-bake: " + path.string() + ": " + c.message + "\n");
    EXPECT_EQ(r.out, "");
  }
}

TEST(CliIngest, missingFileAndUsageErrors) {
  ScratchDir dir;
  const auto missing = runPatinaBake("ingest --mesh " + quoted(dir.path() / "absent.ply"), dir);
  EXPECT_EQ(missing.exit_code, 66);
  EXPECT_EQ(missing.err, "patina-bake: " + (dir.path() / "absent.ply").string() + ": no such file\n");
  const auto usage = runPatinaBake("ingest", dir);
  EXPECT_EQ(usage.exit_code, 64);
  EXPECT_EQ(usage.err.substr(0, 41), "patina-bake ingest: --mesh is required\nus");
  const auto bad_weld = runPatinaBake("ingest --mesh x.ply --weld sometimes", dir);
  EXPECT_EQ(bad_weld.exit_code, 64);
}

TEST(CliGenerate, writesADeterministicPlyThatIngests) {
  ScratchDir dir;
  const auto out1 = dir.path() / "a.ply";
  const auto out2 = dir.path() / "b.ply";
  const auto g1 = runPatinaBake("generate --kind grid --triangles 20000 --seed 4 --out " + quoted(out1), dir);
  ASSERT_EQ(g1.exit_code, 0) << g1.err;
  const auto summary = nlohmann::json::parse(g1.out);
  const auto g2 = runPatinaBake("generate --kind grid --triangles 20000 --seed 4 --out " + quoted(out2), dir);
  ASSERT_EQ(g2.exit_code, 0) << g2.err;
  EXPECT_EQ(testing::readFile(out1), testing::readFile(out2));
  const auto ingest = runPatinaBake("ingest --mesh " + quoted(out1), dir);
  ASSERT_EQ(ingest.exit_code, 0) << ingest.err;
  const auto report = nlohmann::json::parse(ingest.out);
  EXPECT_EQ(report.at("triangles"), summary.at("triangles"));
  EXPECT_EQ(report.at("vertices"), summary.at("vertices"));
  EXPECT_EQ(report.at("colors"), true);
}

TEST(CliGenerate, writesObjByExtensionAndRejectsBadOptions) {
  ScratchDir dir;
  const auto obj = dir.path() / "m.obj";
  const auto g = runPatinaBake("generate --kind blob --triangles 5000 --out " + quoted(obj), dir);
  ASSERT_EQ(g.exit_code, 0) << g.err;
  EXPECT_EQ(nlohmann::json::parse(g.out).at("format"), "obj");
  const auto kind = runPatinaBake("generate --kind torus --triangles 5000 --out " + quoted(obj), dir);
  EXPECT_EQ(kind.exit_code, 65);
  EXPECT_EQ(kind.err, "patina-bake: generate: unknown kind 'torus' (relief, blob, grid, temple or calibration)\n");
  const auto usage = runPatinaBake("generate --kind grid --triangles many --out " + quoted(obj), dir);
  EXPECT_EQ(usage.exit_code, 64);
}

}  // namespace
}  // namespace patina::bake
