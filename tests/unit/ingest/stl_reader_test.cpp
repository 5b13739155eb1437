#include "ingest/stl_reader.h"

#include <gtest/gtest.h>

#include "ingest/ingest.h"
#include "ingest_test_util.h"

namespace patina::bake {
namespace {

using protocol::StatusCode;
using testing::Bytes;

// Binary STL of `tris` (3 corners each), with a header that starts like ASCII ("solid"),
// as many exporters write it.
std::string binaryStl(const std::vector<std::array<Vec3f, 3>>& tris, std::uint32_t declared) {
  Bytes b;
  std::string header = "solid exported by a CAD program";
  header.resize(80, ' ');
  b.text(header).u32(declared);
  for (const auto& t : tris) {
    b.f32(0).f32(0).f32(1);
    for (const Vec3f& v : t) b.f32(v[0]).f32(v[1]).f32(v[2]);
    b.put<std::uint16_t>(0);
  }
  return b.str();
}

const std::vector<std::array<Vec3f, 3>> kSquare = {
    {{{0, 0, 0}, {1, 0, 0}, {1, 1, 0}}},
    {{{0, 0, 0}, {1, 1, 0}, {0, 1, 0}}},
};

TEST(StlReader, readsBinaryAndWeldsTheSoup) {
  auto r = ingestMeshBytes(binaryStl(kSquare, 2), "sq.stl");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "stl-binary");
  EXPECT_EQ(r->report.vertices, 4u);
  EXPECT_EQ(r->report.welded_vertices, 2u);
  EXPECT_EQ(r->report.triangles, 2u);
  EXPECT_EQ(r->report.boundary_edges, 4u);  // the shared diagonal is interior once welded
  EXPECT_EQ(r->mesh.triangles[1], (Triangle{0, 2, 3}));
}

TEST(StlReader, readsAscii) {
  const std::string stl =
      "solid square\n"
      "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n      vertex 1 1 0\n"
      "    endloop\n  endfacet\n"
      "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 1 0\n      vertex 0 1 0\n"
      "    endloop\n  endfacet\nendsolid square\n";
  auto r = ingestMeshBytes(stl, "sq.stl");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "stl-ascii");
  EXPECT_EQ(r->report.vertices, 4u);
  EXPECT_EQ(r->report.triangles, 2u);
}

TEST(StlReader, ingestRejectsCountBeyondTheFileSize) {
  auto r = readBinaryStl(binaryStl(kSquare, 5), "big.stl");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(),
            "big.stl: triangle 2: file truncated (header declares 5 triangles, the file holds 2)");
}

TEST(StlReader, ingestRejectsNanCorner) {
  auto tris = kSquare;
  tris[1][2][1] = std::nanf("");
  auto r = readBinaryStl(binaryStl(tris, 2), "nan.stl");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "nan.stl: triangle 1: coordinate y is NaN");
}

TEST(StlReader, ingestRejectsAsciiFacetWithoutLoop) {
  auto r = readAsciiStl("solid x\nfacet normal 0 0 1\n vertex 0 0 0\nendsolid x\n", "a.stl");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "a.stl: line 3: expected 'outer', found 'vertex'");
}

TEST(StlReader, ingestRejectsAsciiBadNumber) {
  auto r = readAsciiStl("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 zero\n", "a.stl");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "a.stl: line 4: bad number 'zero'");
}

}  // namespace
}  // namespace patina::bake
