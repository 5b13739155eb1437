#include "ingest/ingest.h"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "ingest_test_util.h"
#include "mesh/mesh_edges.h"

namespace patina::bake {
namespace {

using protocol::StatusCode;
using testing::Bytes;
using testing::ScratchDir;

std::string asciiPly(const std::vector<std::array<double, 3>>& v, const std::vector<std::vector<int>>& f,
                     const std::string& coord_type = "float") {
  std::string s = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(v.size()) + "\n";
  for (const char* a : {"x", "y", "z"}) s += "property " + coord_type + " " + a + "\n";
  s += "element face " + std::to_string(f.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  char buf[128];
  for (const auto& p : v) {
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g\n", p[0], p[1], p[2]);
    s += buf;
  }
  for (const auto& face : f) {
    s += std::to_string(face.size());
    for (int i : face) s += " " + std::to_string(i);
    s += "\n";
  }
  return s;
}

TEST(Ingest, dropsRepeatedIndexAndZeroAreaFacesAndCountsThem) {
  // Faces: good, repeated index, collinear (zero area), good.
  const std::string ply =
      asciiPly({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 0, 0}, {1, 1, 1}}, {{0, 1, 2}, {0, 0, 1}, {0, 1, 3}, {1, 4, 2}});
  auto r = ingestMeshBytes(ply, "d.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 2u);
  EXPECT_EQ(r->report.dropped_repeated_index, 1u);
  EXPECT_EQ(r->report.dropped_zero_area, 1u);
  EXPECT_EQ(r->report.unreferenced_vertices, 1u);  // vertex 3 was only in the collinear face
  EXPECT_EQ(r->mesh.triangles[1], (Triangle{1, 4, 2}));
}

TEST(Ingest, removesUnreferencedVerticesWhenAsked) {
  const std::string ply = asciiPly({{5, 5, 5}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{1, 2, 3}});
  IngestOptions o;
  o.remove_unreferenced = true;
  auto r = ingestMeshBytes(ply, "u.ply", o);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.unreferenced_vertices, 1u);
  EXPECT_EQ(r->report.vertices, 3u);
  EXPECT_EQ(r->mesh.triangles[0], (Triangle{0, 1, 2}));
  EXPECT_EQ(r->report.bbox_max, (Vec3d{1, 1, 0}));
}

TEST(Ingest, ingestRejectsFileWithoutFaces) {
  auto r = ingestMeshBytes(asciiPly({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {}), "v.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message(), "v.ply: no triangles (the file has 3 vertices and no faces)");
}

TEST(Ingest, ingestRejectsFileWhoseFacesAreAllDegenerate) {
  auto r = ingestMeshBytes(asciiPly({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}, {1, 1, 2}}), "v.ply");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(),
            "v.ply: no triangles (all 2 are degenerate: 1 with a repeated vertex, 1 of zero area)");
}

TEST(Ingest, ingestRejectsRandomBytes) {
  std::string noise(4096, '\0');
  std::uint64_t s = 12345;
  for (char& c : noise) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    c = static_cast<char>(s >> 56);
  }
  auto r = ingestMeshBytes(noise, "noise.bin");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(r.status().message(), "noise.bin: unknown format (not PLY, OBJ, STL or glTF)");
}

TEST(Ingest, ingestRejectsTextThatIsNotAMesh) {
  auto r = ingestMeshBytes("hello, world\nthis is a letter\n", "letter.txt");
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().message(), "letter.txt: unknown format (not PLY, OBJ, STL or glTF)");
}

TEST(Ingest, ingestRejectsEmptyAndMissingFiles) {
  ScratchDir dir;
  auto empty = ingestMesh(dir.write("empty.ply", ""));
  ASSERT_FALSE(empty.isOk());
  EXPECT_EQ(empty.status().message(), (dir.path() / "empty.ply").string() + ": empty file");
  auto missing = ingestMesh(dir.path() / "nope.ply");
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(missing.status().message(), (dir.path() / "nope.ply").string() + ": no such file");
}

TEST(Ingest, sniffsTheFormatFromTheBytesNotTheName) {
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  auto r = ingestMeshBytes(obj, "misnamed.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "obj");
}

// A site scan stored in double at UTM-size offsets: relative float positions plus the double
// origin must give back every vertex to well under a millimetre (float alone: 6 cm steps).
TEST(Ingest, keepsMillimetresAtUtmOffsets) {
  const double e = 512345.6789, n = 4198765.4321, h = 123.4567;
  std::vector<std::array<double, 3>> v;
  v.reserve(50);
  for (int i = 0; i < 50; ++i) {
    v.push_back({e + 0.0013 * i + 37.0 * (i % 7), n - 0.0029 * i + 11.0 * (i % 5), h + 0.0007 * i});
  }
  std::vector<std::vector<int>> f;
  for (int i = 0; i + 2 < 50; ++i) f.push_back({i, i + 1, i + 2});
  for (const std::string type : {"double"}) {
    auto r = ingestMeshBytes(asciiPly(v, f, type), "site.ply");
    ASSERT_TRUE(r.isOk()) << r.status().message();
    const Mesh& m = r->mesh;
    EXPECT_NE(m.origin, (Vec3d{0, 0, 0}));
    EXPECT_EQ(m.origin[0], std::round(m.origin[0]));  // whole units
    double worst = 0;
    for (std::size_t i = 0; i < v.size(); ++i) {
      for (int k = 0; k < 3; ++k) worst = std::max(worst, std::fabs(m.origin[k] + m.positions[i][k] - v[i][k]));
    }
    EXPECT_LT(worst, 1e-5);  // 0.01 mm
    EXPECT_DOUBLE_EQ(r->report.bbox_min[0], e);
    EXPECT_GT(std::fabs(static_cast<double>(static_cast<float>(n)) - n), 1e-3);  // why the origin matters
  }
  // OBJ at the same offsets: the same guarantee.
  std::string obj;
  char buf[128];
  for (const auto& p : v) {
    std::snprintf(buf, sizeof buf, "v %.10f %.10f %.10f\n", p[0], p[1], p[2]);
    obj += buf;
  }
  obj += "f 1 2 3\n";
  auto r = ingestMeshBytes(obj, "site.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  for (std::size_t i = 0; i < v.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(r->mesh.origin[k] + r->mesh.positions[i][k], v[i][k], 1e-5);
    }
  }
}

TEST(Ingest, translationMovesOnlyTheOrigin) {
  const std::vector<std::array<double, 3>> base = {{0, 0, 0}, {3, 0, 0}, {0, 4, 0}, {0, 0, 5}};
  const std::vector<std::vector<int>> f = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  std::vector<std::array<double, 3>> moved = base;
  for (auto& p : moved) p = {p[0] + 2e6, p[1] - 3e6, p[2] + 1e5};
  auto a = ingestMeshBytes(asciiPly(base, f, "double"), "a.ply");
  auto b = ingestMeshBytes(asciiPly(moved, f, "double"), "b.ply");
  ASSERT_TRUE(a.isOk() && b.isOk());
  for (std::size_t i = 0; i < base.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(b->mesh.positions[i][k] + b->mesh.origin[k] - moved[i][k], 0.0, 1e-6);
      EXPECT_NEAR(static_cast<double>(b->mesh.positions[i][k]) - b->mesh.positions[0][k],
                  static_cast<double>(a->mesh.positions[i][k]) - a->mesh.positions[0][k], 1e-6);
    }
  }
  EXPECT_EQ(a->report.non_manifold_edges, 0u);
  EXPECT_EQ(a->report.boundary_edges, 0u);  // a closed tetrahedron
}

TEST(Ingest, countsNonManifoldAndBoundaryEdges) {
  // Three triangles fanned around the edge (0,1): one non-manifold edge, six boundary edges.
  const std::string ply =
      asciiPly({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}}, {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}});
  auto r = ingestMeshBytes(ply, "nm.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.non_manifold_edges, 1u);
  EXPECT_EQ(r->report.boundary_edges, 6u);
}

TEST(Ingest, edgeCensusIsTheSameInOneOrManyPasses) {
  // A strip of 200k triangles is larger than the minimum bucket, so several passes run.
  Mesh m;
  const std::uint32_t n = 100000;
  for (std::uint32_t i = 0; i < n; ++i) {
    m.positions.push_back({static_cast<float>(i), 0, 0});
    m.positions.push_back({static_cast<float>(i), 1, 0});
  }
  for (std::uint32_t i = 0; i + 1 < n; ++i) {
    m.triangles.push_back({2 * i, 2 * i + 2, 2 * i + 1});
    m.triangles.push_back({2 * i + 1, 2 * i + 2, 2 * i + 3});
  }
  const EdgeCensus c = countEdges(m);
  EXPECT_EQ(c.edges, 3u * (n - 1) + n);  // bottom, top and diagonals, plus n verticals
  EXPECT_EQ(c.boundary_edges, 2u * (n - 1) + 2);
  EXPECT_EQ(c.non_manifold_edges, 0u);
}

TEST(Ingest, weldsAllFormatsOnlyWhenAsked) {
  const std::string ply =
      asciiPly({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {{0, 1, 2}, {3, 4, 5}});
  auto kept = ingestMeshBytes(ply, "w.ply");
  ASSERT_TRUE(kept.isOk());
  EXPECT_EQ(kept->report.welded_vertices, 0u);
  EXPECT_EQ(kept->report.boundary_edges, 6u);
  IngestOptions o;
  o.weld = WeldMode::kAlways;
  auto welded = ingestMeshBytes(ply, "w.ply", o);
  ASSERT_TRUE(welded.isOk());
  EXPECT_EQ(welded->report.welded_vertices, 2u);
  EXPECT_EQ(welded->report.vertices, 4u);
  EXPECT_EQ(welded->report.boundary_edges, 4u);
}

TEST(Ingest, reportJsonHasTheDocumentedFields) {
  auto r = ingestMeshBytes(asciiPly({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}), "j.ply");
  ASSERT_TRUE(r.isOk());
  const nlohmann::json j = r->report.toJson();
  EXPECT_EQ(j.at("vertices"), 3);
  EXPECT_EQ(j.at("triangles"), 1);
  EXPECT_EQ(j.at("droppedFaces").at("repeatedIndex"), 0);
  EXPECT_EQ(j.at("droppedFaces").at("zeroArea"), 0);
  EXPECT_EQ(j.at("bounds").at("max"), nlohmann::json::array({1.0, 1.0, 0.0}));
  EXPECT_EQ(j.at("origin"), nlohmann::json::array({0.0, 0.0, 0.0}));
  for (const char* key : {"file", "format", "bytes", "weldedVertices", "unreferencedVertices", "nonManifoldEdges",
                          "boundaryEdges", "normals", "colors", "parseSeconds", "seconds"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
}

}  // namespace
}  // namespace patina::bake
