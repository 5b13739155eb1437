// Ingest hard cases: inputs real exporters write that trip naive readers, and every crash the
// fuzzers found (tests/fuzz/{ply,obj,stl}_fuzz.cpp), kept as regression tests.
#include <cmath>

#include <gtest/gtest.h>

#include "../unit/ingest/ingest_test_util.h"
#include "ingest/ingest.h"

namespace patina::bake {
namespace {

using testing::Bytes;

TEST(IngestHardCases, plyHeaderWithCrlfLineEndsCommentsAndObjInfo) {
  const std::string ply =
      "ply\r\nformat ascii 1.0\r\ncomment made on Windows\r\nobj_info scanner 7\r\nelement vertex 3\r\n"
      "property float x\r\nproperty float y\r\nproperty float z\r\nelement face 1\r\n"
      "property list uchar int vertex_indices\r\nend_header\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n3 0 1 2\r\n";
  auto r = ingestMeshBytes(ply, "crlf.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 1u);
}

TEST(IngestHardCases, binaryStlWhoseHeaderStartsWithSolid) {
  Bytes b;
  std::string header = "solid part exported by a CAD program";
  header.resize(80, ' ');
  b.text(header).u32(1);
  for (float v : {0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f}) b.f32(v);
  b.put<std::uint16_t>(0);
  auto r = ingestMeshBytes(b.str(), "solid.stl");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "stl-binary");
}

TEST(IngestHardCases, objWithTabsCrlfTrailingCommentsAndNoFinalNewline) {
  const std::string obj = "v\t0 0 0\r\nv 1 0 0 # right\r\nv  0  1  0\r\n\r\nf\t1 2 3 # the face";
  auto r = ingestMeshBytes(obj, "tabs.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 1u);
  EXPECT_EQ(r->mesh.positions[2], (Vec3f{0, 1, 0}));
}

TEST(IngestHardCases, plyFaceWith255CornersIsFanTriangulated) {
  Bytes b;
  b.text("ply\nformat binary_little_endian 1.0\nelement vertex 255\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n");
  for (int i = 0; i < 255; ++i) {
    const double a = 2 * 3.14159265358979 * i / 255;
    b.f32(static_cast<float>(std::cos(a))).f32(static_cast<float>(std::sin(a))).f32(0);
  }
  b.u8(255);
  for (int i = 0; i < 255; ++i) b.i32(i);
  auto r = ingestMeshBytes(b.str(), "disk.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 253u);
  EXPECT_EQ(r->report.boundary_edges, 255u);
}

TEST(IngestHardCases, plyVertexElementAfterTheFaces) {
  const std::string ply =
      "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar uint vertex_indices\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n3 0 1 2\n0 0 0\n1 0 0\n0 1 0\n";
  auto r = ingestMeshBytes(ply, "late.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 1u);
}

TEST(IngestHardCases, objWithUtf8ByteOrderMark) {
  auto r = ingestMeshBytes("\xEF\xBB\xBFv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "bom.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "obj");
}

TEST(IngestHardCases, plyEmptyFaceElementWithoutProperties) {
  // A point cloud exporter's "element face 0" with no property lines: a file without triangles,
  // not a malformed header.
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                          "property float z\nelement face 0\nend_header\n0 0 0\n";
  auto r = ingestMeshBytes(ply, "points.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "points.ply: no triangles (the file has 1 vertex and no faces)");
}

// Fuzz regression (obj_fuzz): a 76-digit coordinate is finite in double but not in float.
TEST(IngestHardCases, fuzzObjCoordinateBeyondFloatRange) {
  const std::string obj = "v 0 0 0 1 0 0\nv 1 0 " + std::string(75, '7') + "0 0 1 0 0 4 3\nv 0 1 0\nf 1 2 3\n";
  auto r = ingestMeshBytes(obj, "big.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "big.obj: line 2: coordinate z is out of range (more than 1e12 from 0)");
}

// Fuzz regression (ply_fuzz): a big-endian double vertex at 5e5 next to one at 1e38.
TEST(IngestHardCases, fuzzPlyDoubleCoordinateBeyondFloatRange) {
  Bytes b(true);
  b.text("ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
         "property double z\nelement face 1\nproperty list uchar uint vertex_indices\nend_header\n");
  b.f64(500000.0).f64(0).f64(0).f64(1e38).f64(0).f64(0).f64(0).f64(1).f64(0);
  b.u8(3).u32(0).u32(1).u32(2);
  auto r = ingestMeshBytes(b.str(), "big.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "big.ply: vertex 1: coordinate x is out of range (more than 1e12 from 0)");
}

}  // namespace
}  // namespace patina::bake
