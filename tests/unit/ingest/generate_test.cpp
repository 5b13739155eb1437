#include "generate/generate.h"

#include <cmath>

#include <gtest/gtest.h>

#include "ingest/ingest.h"
#include "ingest_test_util.h"
#include "mesh/mesh_edges.h"

namespace patina::bake {
namespace {

using testing::ScratchDir;

TEST(Generate, isDeterministicPerSeed) {
  for (const char* kind : {"relief", "blob", "grid"}) {
    SCOPED_TRACE(kind);
    auto a = generateMesh({kind, 5000, 7});
    auto b = generateMesh({kind, 5000, 7});
    auto c = generateMesh({kind, 5000, 8});
    ASSERT_TRUE(a.isOk() && b.isOk() && c.isOk());
    EXPECT_EQ(a->positions, b->positions);
    EXPECT_EQ(a->colors, b->colors);
    EXPECT_EQ(a->triangles, b->triangles);
    EXPECT_NE(a->positions, c->positions);
  }
}

TEST(Generate, hitsTheRequestedSizeWithinOnePercent) {
  for (const char* kind : {"relief", "blob", "grid"}) {
    for (std::uint64_t n : {1000u, 12345u, 200000u}) {
      SCOPED_TRACE(std::string(kind) + " " + std::to_string(n));
      auto m = generateMesh({kind, n, 1});
      ASSERT_TRUE(m.isOk()) << m.status().message();
      EXPECT_NEAR(static_cast<double>(m->triangleCount()), static_cast<double>(n), 0.01 * n);
      EXPECT_EQ(m->colors.size(), m->positions.size());
    }
  }
}

TEST(Generate, blobIsClosedAndManifoldAndHeightFieldsAreOpenDisks) {
  auto blob = generateMesh({"blob", 20000, 3});
  ASSERT_TRUE(blob.isOk());
  const EdgeCensus b = countEdges(*blob);
  EXPECT_EQ(b.boundary_edges, 0u);
  EXPECT_EQ(b.non_manifold_edges, 0u);
  // Euler characteristic of a sphere: V - E + F = 2.
  EXPECT_EQ(static_cast<std::int64_t>(blob->vertexCount()) - static_cast<std::int64_t>(b.edges) +
                static_cast<std::int64_t>(blob->triangleCount()),
            2);
  auto grid = generateMesh({"grid", 20000, 3});
  ASSERT_TRUE(grid.isOk());
  const EdgeCensus g = countEdges(*grid);
  EXPECT_EQ(g.non_manifold_edges, 0u);
  EXPECT_EQ(static_cast<std::int64_t>(grid->vertexCount()) - static_cast<std::int64_t>(g.edges) +
                static_cast<std::int64_t>(grid->triangleCount()),
            1);  // a disk
}

// The temple front of the site tests (generate/temple.h): 14 closed, outward-wound solids (three
// steps, cella, eight columns, entablature, pediment), its extent, its size, and it ingests.
TEST(Generate, templeIsClosedSolidsOfTheStatedExtentAndSize) {
  for (std::uint64_t n : {1000u, 5000u, 20000u, 100000u}) {
    SCOPED_TRACE(n);
    auto m = generateMesh({"temple", n, 1});
    ASSERT_TRUE(m.isOk()) << m.status().message();
    EXPECT_NEAR(double(m->triangleCount()), double(n), 0.02 * double(n));
    EXPECT_EQ(m->colors.size(), m->positions.size());
    const EdgeCensus e = countEdges(*m);
    EXPECT_EQ(e.boundary_edges, 0u);
    EXPECT_EQ(e.non_manifold_edges, 0u);
    // 14 genus-0 components: V - E + F = 2 x 14.
    EXPECT_EQ(std::int64_t(m->vertexCount()) - std::int64_t(e.edges) + std::int64_t(m->triangleCount()), 28);
    Vec3f lo{1e9f, 1e9f, 1e9f}, hi{-1e9f, -1e9f, -1e9f};
    for (const Vec3f& p : m->positions)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], p[k]);
        hi[k] = std::max(hi[k], p[k]);
      }
    EXPECT_EQ(lo, (Vec3f{-14.0f, -8.0f, 0.0f}));
    EXPECT_EQ(hi, (Vec3f{14.0f, 8.0f, 13.6f}));
    // Outward winding: the signed volume is the solids' volume. Boxes and prism: steps
    // 28x16x0.4 + 27x15x0.4 + 26x14x0.4, cella 20x8x8.05, entablature 26.4x13.8x1.4, pediment
    // 26.4x3/2x13.8; eight shafts of radius 0.75 -> 0.66 over 8.1 m (polygonal: a little less).
    double volume = 0;
    for (const Triangle& t : m->triangles) {
      const Vec3f &a = m->positions[t[0]], &b = m->positions[t[1]], &c = m->positions[t[2]];
      volume += (double(a[0]) * (double(b[1]) * c[2] - double(b[2]) * c[1]) -
                 double(a[1]) * (double(b[0]) * c[2] - double(b[2]) * c[0]) +
                 double(a[2]) * (double(b[0]) * c[1] - double(b[1]) * c[0])) /
                6.0;
    }
    const double solids = 486.8 + 1288.0 + 510.048 + 546.48;
    const double shaft = M_PI / 3 * 8.1 * (0.75 * 0.75 + 0.75 * 0.66 + 0.66 * 0.66);
    EXPECT_LT(volume, solids + 8 * shaft);
    EXPECT_GT(volume, solids + 8 * shaft * 0.9);  // an 8-gon keeps 90 % of the circle's area
  }
  // It ingests as written.
  ScratchDir dir;
  auto m = generateMesh({"temple", 20000, 1});
  ASSERT_TRUE(m.isOk());
  ASSERT_TRUE(writePly(*m, dir.path() / "temple.ply").isOk());
  auto r = ingestMesh(dir.path() / "temple.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->mesh.triangles, m->triangles);
  EXPECT_EQ(r->mesh.positions, m->positions);
}

TEST(Generate, rejectsUnknownKindAndBadSizes) {
  auto k = generateMesh({"torus", 100, 1});
  ASSERT_FALSE(k.isOk());
  EXPECT_EQ(k.status().message(), "generate: unknown kind 'torus' (relief, blob, grid, temple or calibration)");
  auto n = generateMesh({"grid", 1, 1});
  ASSERT_FALSE(n.isOk());
  EXPECT_EQ(n.status().message(), "generate: --triangles 1 out of range (2 .. 2147483648)");
}

TEST(Generate, writtenPlyRoundTripsThroughIngestExactly) {
  ScratchDir dir;
  auto m = generateMesh({"relief", 3000, 5});
  ASSERT_TRUE(m.isOk());
  ASSERT_TRUE(writePly(*m, dir.path() / "r.ply").isOk());
  auto r = ingestMesh(dir.path() / "r.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "ply-binary-little-endian");
  EXPECT_EQ(r->mesh.positions, m->positions);
  EXPECT_EQ(r->mesh.colors, m->colors);
  EXPECT_EQ(r->mesh.triangles, m->triangles);
}

TEST(Generate, writtenObjRoundTripsThroughIngest) {
  ScratchDir dir;
  auto m = generateMesh({"blob", 3000, 5});
  ASSERT_TRUE(m.isOk());
  ASSERT_TRUE(writeObj(*m, dir.path() / "b.obj").isOk());
  auto r = ingestMesh(dir.path() / "b.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->mesh.positions, m->positions);  // shortest round-trip decimals
  EXPECT_EQ(r->mesh.triangles, m->triangles);
}

TEST(Generate, offsetModelsAreWrittenInDoubleAndKeepTheirMillimetres) {
  ScratchDir dir;
  GenerateOptions o{"grid", 2000, 2};
  o.origin = {500000.0, 4200000.0, 80.0};
  auto m = generateMesh(o);
  ASSERT_TRUE(m.isOk());
  ASSERT_TRUE(writePly(*m, dir.path() / "site.ply").isOk());
  auto r = ingestMesh(dir.path() / "site.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  double worst = 0;
  for (std::size_t i = 0; i < m->vertexCount(); ++i) {
    for (int k = 0; k < 3; ++k) {
      const double want = m->origin[k] + m->positions[i][k];
      worst = std::max(worst, std::fabs(r->mesh.origin[k] + r->mesh.positions[i][k] - want));
    }
  }
  EXPECT_LT(worst, 1e-4);
}

}  // namespace
}  // namespace patina::bake
