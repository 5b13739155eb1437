#include "ingest/obj_reader.h"

#include <gtest/gtest.h>

#include "ingest/ingest.h"
#include "ingest_test_util.h"

namespace patina::bake {
namespace {

using protocol::StatusCode;

TEST(ObjReader, readsEveryCornerFormNegativeIndicesAndPolygons) {
  const std::string obj = "# comment\nmtllib stone.mtl\no relief\ng front\nusemtl stone\ns 1\n"
                          "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\n"
                          "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
                          "f 1 2 3\n"                       // v
                          "f 1/1 3/3 4/2\n"                 // v/vt
                          "f 1//1 2//1 5//1\n"              // v//vn
                          "f -5/-3/-1 -4/-2/-1 -1/-1/-1\n"  // v/vt/vn, relative
                          "f 2 3 5 4\n"                     // a quad, fan triangulated
                          "l 1 2\np 3\n";
  auto r = readObj(obj, "m.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const Mesh& m = r->mesh;
  ASSERT_EQ(m.vertexCount(), 5u);
  ASSERT_EQ(m.triangleCount(), 6u);
  EXPECT_EQ(m.triangles[1], (Triangle{0, 2, 3}));
  EXPECT_EQ(m.triangles[3], (Triangle{0, 1, 4}));  // -5 -4 -1 with 5 vertices
  EXPECT_EQ(m.triangles[4], (Triangle{1, 2, 4}));
  EXPECT_EQ(m.triangles[5], (Triangle{1, 4, 3}));
  EXPECT_FALSE(m.hasNormals());  // some corners have no normal
  EXPECT_EQ(m.positions[4], (Vec3f{0.5f, 0.5f, 1}));
}

TEST(ObjReader, keepsNormalsWhenEveryCornerHasOne) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 1 0\nf 1//1 2//2 3//1\n";
  auto r = readObj(obj, "m.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_TRUE(r->mesh.hasNormals());
  EXPECT_EQ(r->mesh.normals[1], (Vec3f{0, 1, 0}));
}

TEST(ObjReader, keepsMeshLabVertexColours) {
  const std::string obj = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n";
  auto r = readObj(obj, "m.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_TRUE(r->mesh.hasColors());
  EXPECT_EQ(r->mesh.colors[1], (Rgba8{0, 255, 0, 255}));
}

TEST(ObjReader, bunnyHasItsPublishedCounts) {
  auto r = ingestMesh(testing::sharedData("stanford-bunny.obj"));
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.vertices, 35947u);
  EXPECT_EQ(r->report.triangles, 69451u);
  EXPECT_GT(r->report.boundary_edges, 0u);  // a merged range scan with holes
}

TEST(ObjReader, ingestRejectsIndexZero) {
  auto r = readObj("v 0 0 0\nv 1 0 0\nv 0 1 0\n\nf 1 0 2\n", "z.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "z.obj: line 5: vertex index 0 (OBJ indices start at 1)");
}

TEST(ObjReader, ingestRejectsIndexOutOfRange) {
  auto r = readObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "r.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "r.obj: line 4: vertex index 9 out of range (3 vertices so far)");
}

TEST(ObjReader, ingestRejectsRelativeIndexBeforeTheFirstVertex) {
  auto r = readObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "r.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "r.obj: line 4: vertex index -4 out of range (3 vertices so far)");
}

TEST(ObjReader, ingestRejectsNormalIndexOutOfRange) {
  auto r = readObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n", "r.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "r.obj: line 5: normal index 2 out of range (1 normal so far)");
}

TEST(ObjReader, ingestRejectsNanVertex) {
  auto r = readObj("v 0 0 0\nv 1 0 0\nv 0 1 nan\nf 1 2 3\n", "n.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "n.obj: line 3: coordinate z is NaN");
}

TEST(ObjReader, ingestRejectsOverflowingCoordinate) {
  auto r = readObj("v 0 0 0\nv 1e999 0 0\nv 0 1 0\nf 1 2 3\n", "n.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "n.obj: line 2: coordinate x is infinite");
}

TEST(ObjReader, ingestRejectsMalformedCorner) {
  auto r = readObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3x\n", "m.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "m.obj: line 4: bad face corner '3x'");
}

TEST(ObjReader, ingestRejectsShortVertex) {
  auto r = readObj("v 0 0\n", "m.obj");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "m.obj: line 1: vertex with 2 coordinates (needs 3)");
}

}  // namespace
}  // namespace patina::bake
