#include "ingest/ply_reader.h"

#include <cmath>

#include <gtest/gtest.h>

#include "ingest/ingest.h"
#include "ingest_test_util.h"

namespace patina::bake {
namespace {

using protocol::StatusCode;
using testing::Bytes;

constexpr const char* kTetraAscii = "ply\n"
                                    "format ascii 1.0\n"
                                    "comment a tetrahedron with normals, colours and extra properties\n"
                                    "element vertex 4\n"
                                    "property float x\nproperty float y\nproperty float z\n"
                                    "property float nx\nproperty float ny\nproperty float nz\n"
                                    "property float quality\n"
                                    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                                    "element face 4\n"
                                    "property list uchar int vertex_indices\n"
                                    "property int flags\n"
                                    "end_header\n"
                                    "0 0 0  0 0 -1  0.5  255 0 0\n"
                                    "1 0 0  1 0 0   0.5  0 255 0\n"
                                    "0 1 0  0 1 0   0.5  0 0 255\n"
                                    "0 0 1  0 0 1   0.5  10 20 30\n"
                                    "3 0 2 1 7\n3 0 1 3 7\n3 0 3 2 7\n3 1 2 3 7\n";

TEST(PlyReader, readsAsciiWithNormalsColoursAndExtraProperties) {
  auto r = readPly(kTetraAscii, "t.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const Mesh& m = r->mesh;
  EXPECT_EQ(r->format, "ply-ascii");
  ASSERT_EQ(m.vertexCount(), 4u);
  ASSERT_EQ(m.triangleCount(), 4u);
  EXPECT_EQ(m.positions[3], (Vec3f{0, 0, 1}));
  ASSERT_TRUE(m.hasNormals());
  EXPECT_EQ(m.normals[0], (Vec3f{0, 0, -1}));
  ASSERT_TRUE(m.hasColors());
  EXPECT_EQ(m.colors[3], (Rgba8{10, 20, 30, 255}));
  EXPECT_EQ(m.triangles[1], (Triangle{0, 1, 3}));
}

// The same quad (two triangles) in every binary layout: both byte orders, every list count
// type and every integer index type, double coordinates, and unused properties in between.
std::string binaryQuad(bool big, const std::string& count_type, const std::string& index_type) {
  Bytes b(big);
  b.text(std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") + " 1.0\n")
      .text("element vertex 4\nproperty double x\nproperty short tag\nproperty double y\nproperty double z\n")
      .text("property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n")
      .text("element face 1\nproperty uchar material\nproperty list " + count_type + " " + index_type +
            " vertex_indices\nend_header\n");
  const double xy[4][2] = {{0, 0}, {2, 0}, {2, 3}, {0, 3}};
  for (int i = 0; i < 4; ++i) {
    b.f64(xy[i][0]).put<std::int16_t>(-7).f64(xy[i][1]).f64(0.5);
    b.u8(static_cast<std::uint8_t>(i)).u8(2).u8(3).u8(4);
  }
  b.u8(9);
  auto count = [&](int n) {
    if (count_type == "uchar") b.put<std::uint8_t>(static_cast<std::uint8_t>(n));
    else if (count_type == "char") b.put<std::int8_t>(static_cast<std::int8_t>(n));
    else if (count_type == "ushort") b.put<std::uint16_t>(static_cast<std::uint16_t>(n));
    else if (count_type == "short") b.put<std::int16_t>(static_cast<std::int16_t>(n));
    else if (count_type == "uint") b.put<std::uint32_t>(static_cast<std::uint32_t>(n));
    else b.put<std::int32_t>(n);
  };
  auto index = [&](int v) {
    if (index_type == "uchar") b.put<std::uint8_t>(static_cast<std::uint8_t>(v));
    else if (index_type == "char") b.put<std::int8_t>(static_cast<std::int8_t>(v));
    else if (index_type == "ushort") b.put<std::uint16_t>(static_cast<std::uint16_t>(v));
    else if (index_type == "short") b.put<std::int16_t>(static_cast<std::int16_t>(v));
    else if (index_type == "uint") b.put<std::uint32_t>(static_cast<std::uint32_t>(v));
    else b.put<std::int32_t>(v);
  };
  count(4);
  for (int v : {0, 1, 2, 3}) index(v);
  return b.str();
}

TEST(PlyReader, readsBothByteOrdersAndAnyListTypes) {
  for (bool big : {false, true}) {
    for (const char* ct : {"uchar", "char", "ushort", "short", "uint", "int"}) {
      for (const char* it : {"uchar", "char", "ushort", "short", "uint", "int"}) {
        SCOPED_TRACE(std::string(big ? "BE " : "LE ") + ct + " " + it);
        auto r = readPly(binaryQuad(big, ct, it), "q.ply");
        ASSERT_TRUE(r.isOk()) << r.status().message();
        EXPECT_EQ(r->format, big ? "ply-binary-big-endian" : "ply-binary-little-endian");
        ASSERT_EQ(r->mesh.triangleCount(), 2u);  // the quad, fan triangulated
        EXPECT_EQ(r->mesh.triangles[0], (Triangle{0, 1, 2}));
        EXPECT_EQ(r->mesh.triangles[1], (Triangle{0, 2, 3}));
        EXPECT_EQ(r->mesh.positions[2], (Vec3f{2, 3, 0.5f}));
        EXPECT_EQ(r->mesh.colors[1], (Rgba8{1, 2, 3, 4}));
        EXPECT_FALSE(r->mesh.hasNormals());
      }
    }
  }
}

TEST(PlyReader, readsFloatAndUcharPropertiesInAnyOrder) {
  Bytes b;
  b.text("ply\nformat binary_little_endian 1.0\nelement vertex 3\n"
         "property uchar red\nproperty float z\nproperty float nx\nproperty float x\nproperty uchar alpha\n"
         "property float ny\nproperty uchar green\nproperty float y\nproperty float nz\nproperty uchar blue\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n");
  for (int i = 0; i < 3; ++i) {
    const float f = static_cast<float>(i);
    b.u8(static_cast<std::uint8_t>(10 + i)).f32(f + 0.5f).f32(1).f32(f).u8(200).f32(0).u8(20).f32(-f).f32(0).u8(30);
  }
  b.u8(3).i32(0).i32(1).i32(2);
  auto r = readPly(b.str(), "order.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->mesh.positions[2], (Vec3f{2, -2, 2.5f}));
  EXPECT_EQ(r->mesh.normals[1], (Vec3f{1, 0, 0}));
  EXPECT_EQ(r->mesh.colors[2], (Rgba8{12, 20, 30, 200}));
}

TEST(PlyReader, readsTristripsWithRestartsAndAlternatingWinding) {
  Bytes b;
  b.text("ply\nformat binary_little_endian 1.0\nelement vertex 7\nproperty float x\nproperty float y\n"
         "property float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n");
  for (int i = 0; i < 7; ++i) {
    const int column = i % 2, row = i / 2;  // a zig-zag strip
    b.f32(static_cast<float>(column)).f32(static_cast<float>(row)).f32(0);
  }
  b.i32(8);
  for (int v : {0, 1, 2, 3, -1, 4, 5, 6}) b.i32(v);
  auto r = readPly(b.str(), "s.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->mesh.triangleCount(), 3u);
  EXPECT_EQ(r->mesh.triangles[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(r->mesh.triangles[1], (Triangle{2, 1, 3}));  // odd triangle: first two swapped
  EXPECT_EQ(r->mesh.triangles[2], (Triangle{4, 5, 6}));  // -1 restarted the strip
}

TEST(PlyReader, asciiTristripsMatchBinary) {
  const std::string ascii =
      "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
      "element tristrips 1\nproperty list int int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n1 1 0\n0 2 0\n6 0 1 2 3 -1 4\n";
  auto r = readPly(ascii, "s.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->mesh.triangleCount(), 2u);
  EXPECT_EQ(r->mesh.triangles[1], (Triangle{2, 1, 3}));
}

TEST(PlyReader, igeaHasItsPublishedCounts) {
  auto r = ingestMesh(testing::sharedData("igea.ply"));
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.vertices, 134345u);
  EXPECT_EQ(r->report.triangles, 268686u);
  EXPECT_EQ(r->report.format, "ply-binary-little-endian");
  EXPECT_EQ(r->report.non_manifold_edges, 0u);
  // Alternating strip winding gives a consistently oriented surface: no directed edge twice.
  std::vector<std::uint64_t> directed;
  for (const Triangle& t : r->mesh.triangles) {
    for (int k = 0; k < 3; ++k) directed.push_back(std::uint64_t{t[k]} << 32 | t[(k + 1) % 3]);
  }
  std::sort(directed.begin(), directed.end());
  EXPECT_EQ(std::adjacent_find(directed.begin(), directed.end()), directed.end());
}

// ---- rejections: exact message and status class ----

std::string floatHeader(std::uint64_t vertices, std::uint64_t faces,
                        const std::string& format = "binary_little_endian") {
  return "ply\nformat " + format + " 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(faces) +
         "\nproperty list uchar int vertex_indices\nend_header\n";
}

Bytes binaryMesh(std::uint64_t vertices, std::uint64_t faces, const std::vector<std::array<float, 3>>& v,
                 const std::vector<std::array<int, 3>>& f) {
  Bytes b;
  b.text(floatHeader(vertices, faces));
  for (const auto& p : v) b.f32(p[0]).f32(p[1]).f32(p[2]);
  for (const auto& t : f) b.u8(3).i32(t[0]).i32(t[1]).i32(t[2]);
  return b;
}

const std::vector<std::array<float, 3>> kFour = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

TEST(PlyReader, ingestRejectsNanVertex) {
  const std::string ply = floatHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 nan 0\n3 0 1 2\n";
  auto r = readPly(ply, "bad.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "bad.ply: vertex 2: coordinate y is NaN");
}

TEST(PlyReader, ingestRejectsInfiniteBinaryVertex) {
  auto v = kFour;
  v[1][0] = INFINITY;
  auto r = readPly(binaryMesh(4, 1, v, {{0, 1, 2}}).str(), "bad.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "bad.ply: vertex 1: coordinate x is infinite");
}

TEST(PlyReader, ingestRejectsIndexOutOfRange) {
  auto r = readPly(binaryMesh(4, 2, kFour, {{0, 1, 2}, {0, 7, 3}}).str(), "bad.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "bad.ply: face 1: vertex index 7 out of range (4 vertices)");
}

TEST(PlyReader, ingestRejectsNegativeIndex) {
  const std::string ply = floatHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 1 0\n3 0 -2 1\n";
  auto r = readPly(ply, "bad.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "bad.ply: face 0: vertex index -2 out of range (3 vertices)");
}

TEST(PlyReader, ingestRejectsTruncatedVertexData) {
  std::string bytes = binaryMesh(4, 1, kFour, {{0, 1, 2}}).str();
  bytes.resize(floatHeader(4, 1).size() + 2 * 12 + 5);  // two and a bit vertices
  auto r = readPly(bytes, "cut.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "cut.ply: vertex 2: file truncated (header declares 4 vertex elements)");
}

TEST(PlyReader, ingestRejectsTruncatedFaceData) {
  std::string bytes = binaryMesh(4, 2, kFour, {{0, 1, 2}, {0, 2, 3}}).str();
  bytes.resize(bytes.size() - 3);
  auto r = readPly(bytes, "cut.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "cut.ply: face 1: file truncated (header declares 2 face elements)");
}

TEST(PlyReader, ingestRejectsHeaderCountsBelowTheData) {
  // Two faces present, one declared: the second face's 13 bytes are left over.
  auto r = readPly(binaryMesh(4, 1, kFour, {{0, 1, 2}, {0, 2, 3}}).str(), "lies.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(),
            "lies.ply: 13 bytes after the last element (the header counts do not match the data)");
}

TEST(PlyReader, ingestRejectsHugeHeaderCountBeforeAllocating) {
  auto r = readPly(binaryMesh(4000000000, 1, kFour, {{0, 1, 2}}).str(), "huge.ply");
  ASSERT_FALSE(r.isOk());
  // 4 vertices and a 13-byte face fit: 61 bytes = 5 whole 12-byte records.
  EXPECT_EQ(r.status().message(), "huge.ply: vertex 5: file truncated (header declares 4000000000 vertex elements)");
}

TEST(PlyReader, ingestRejectsAsciiDataAfterTheLastElement) {
  const std::string ply = floatHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2 1\n";
  auto r = readPly(ply, "lies.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "lies.ply: data after the last element (the header counts do not match the data)");
}

TEST(PlyReader, ingestRejectsUnknownPropertyType) {
  const std::string ply = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n";
  auto r = readPly(ply, "t.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(r.status().message(), "t.ply: header line 4: unknown property type 'float128'");
}

TEST(PlyReader, ingestRejectsMissingEndHeader) {
  auto r = readPly("ply\nformat ascii 1.0\nelement vertex 1\n", "t.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "t.ply: header: no end_header line");
}

TEST(PlyReader, ingestRejectsBadAsciiNumber) {
  const std::string ply = floatHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 1 zero\n3 0 1 2\n";
  auto r = readPly(ply, "t.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "t.ply: vertex 2: bad number 'zero' for property z");
}

TEST(PlyReader, ingestRejectsFaceWithTwoVertices) {
  const std::string ply = floatHeader(3, 1, "ascii") + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n";
  auto r = readPly(ply, "t.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "t.ply: face 0: 2 vertices (a face needs at least 3)");
}

}  // namespace
}  // namespace patina::bake
