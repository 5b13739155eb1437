#include "hierarchy/hierarchy.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>

#include "dag_checks.h"
#include "hierarchy/triangle_distance.h"

namespace patina::bake {
namespace {

using testing::boundaryEdges;
using testing::cutTriangles;
using testing::inputTriangles;

HierarchyOptions smallCells() {
  HierarchyOptions o;
  o.max_cell_triangles = 2000;
  o.root_triangles = 500;
  o.threads = 2;
  return o;
}

TEST(PointTriangleDistance, MatchesClosedForms) {
  Vec3f a{0, 0, 0}, b{1, 0, 0}, c{0, 1, 0};
  EXPECT_NEAR(pointTriangleDistance({0.2f, 0.2f, 2.0f}, a, b, c), 2.0, 1e-6);  // above the face
  EXPECT_NEAR(pointTriangleDistance({-3, 0, 4}, a, b, c), 5.0, 1e-6);          // nearest vertex a
  EXPECT_NEAR(pointTriangleDistance({0.5f, -1, 0}, a, b, c), 1.0, 1e-6);       // nearest edge ab
  EXPECT_NEAR(pointTriangleDistance({2, 0, 0}, a, b, b), 1.0, 1e-6);           // degenerate
}

// The exact nearest distance over every triangle, and a uniform point on triangle t (two draws of w).
double bruteDistance(const std::vector<Vec3f>& positions, const std::vector<std::array<std::uint32_t, 3>>& tris,
                     const Vec3f& p) {
  double best2 = std::numeric_limits<double>::infinity();
  for (const auto& t : tris)
    best2 = std::min(best2, pointTriangleDistance2(p, positions[t[0]], positions[t[1]], positions[t[2]]));
  return std::sqrt(best2);
}

Vec3f randomPointOn(const std::vector<Vec3f>& positions, const std::array<std::uint32_t, 3>& t, std::mt19937& rng,
                    std::uniform_real_distribution<float>& w) {
  float u = w(rng), v = w(rng);
  if (u + v > 1) u = 1 - u, v = 1 - v;
  Vec3f p;
  for (int k = 0; k < 3; ++k)
    p[k] = positions[t[0]][k] + u * (positions[t[1]][k] - positions[t[0]][k]) +
           v * (positions[t[2]][k] - positions[t[0]][k]);
  return p;
}

TEST(TriangleGrid, AgreesWithBruteForce) {
  Mesh m = testing::makeHeightField(30, 20, 2.0);
  std::vector<std::array<std::uint32_t, 3>> tris(m.triangles.begin(), m.triangles.end());
  TriangleGrid grid(m.positions, tris);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-25, 25);
  for (int i = 0; i < 300; ++i) {
    Vec3f p{u(rng), u(rng), u(rng) * 0.2f};
    double brute = 1e30;
    for (const auto& t : tris)
      brute = std::min(brute, pointTriangleDistance(p, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]));
    ASSERT_NEAR(grid.distance(p), brute, 1e-9) << i;
  }
}

// The grid skips cells and triangles by lower bounds (cell slab, triangle box, triangle plane);
// the answer must still be the exact minimum, bit for bit, for the queries the error sampling
// makes: points on or just off the surface, one after another along it (warm start), and far.
TEST(TriangleGrid, IsTheExactMinimumBitForBitNearAndOnTheSurface) {
  Mesh m = testing::makeHeightField(40, 30, 3.0);
  std::vector<std::array<std::uint32_t, 3>> tris(m.triangles.begin(), m.triangles.end());
  TriangleGrid grid(m.positions, tris);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> w(0, 1), off(-0.05f, 0.05f), far(-60, 60);
  auto brute = [&](const Vec3f& p) { return bruteDistance(m.positions, tris, p); };
  for (std::size_t i = 0; i < tris.size(); i += 3) {
    Vec3f p = randomPointOn(m.positions, tris[i], rng, w);
    ASSERT_EQ(grid.distance(p), brute(p)) << "on the surface, triangle " << i;
    p[2] += off(rng);
    ASSERT_EQ(grid.distance(p), brute(p)) << "just off the surface, triangle " << i;
  }
  for (int i = 0; i < 200; ++i) {
    const Vec3f p{far(rng), far(rng), far(rng)};
    ASSERT_EQ(grid.distance(p), brute(p)) << "far point " << i;
  }
}

// What a coarse node of a flat region looks like: many small triangles and some long slivers
// and large slanted triangles across the whole node. Referencing a triangle in every cell of its
// box put O(triangles x cells) references in the grid (6M, 143 MB, for one 32K-triangle node of a
// 20M relief; the 1.9 GB spike of the 100M build); each triangle is now referenced only in the
// cells it meets. The count must stay a small multiple of the triangles and the answers exact.
TEST(TriangleGrid, LongSliversAndLargeTrianglesKeepTheReferencesLinearAndTheAnswerExact) {
  Mesh m = testing::makeHeightField(120, 120, 0.5);
  std::vector<Vec3f> positions = m.positions;
  std::vector<std::array<std::uint32_t, 3>> tris(m.triangles.begin(), m.triangles.end());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-60, 60), hz(-1, 1);
  const std::size_t small = tris.size();
  for (int i = 0; i < 20; ++i) {
    // A sliver from one side of the field to the other, and a large triangle tilted out of it.
    const auto base = static_cast<std::uint32_t>(positions.size());
    const float x0 = u(rng), y0 = u(rng), x1 = u(rng), y1 = u(rng);
    positions.push_back({x0, y0, hz(rng)});
    positions.push_back({x1, y1, hz(rng)});
    positions.push_back({x1 + 0.01f, y1 + 0.02f, hz(rng)});
    tris.push_back({base, base + 1, base + 2});
    positions.push_back({u(rng), u(rng), 4 * hz(rng)});
    positions.push_back({u(rng), u(rng), 4 * hz(rng)});
    positions.push_back({u(rng), u(rng), 4 * hz(rng)});
    tris.push_back({base + 3, base + 4, base + 5});
  }
  TriangleGrid grid(positions, tris);
  // The box rule gives 199,333 references here (6.9 per triangle), the cells met 87,275 (3.0).
  EXPECT_LT(grid.references(), 4 * tris.size()) << small << " small triangles, " << tris.size() - small << " large";
  auto brute = [&](const Vec3f& p) { return bruteDistance(positions, tris, p); };
  std::uniform_real_distribution<float> w(0, 1), off(-0.3f, 0.3f);
  for (std::size_t i = 0; i < tris.size(); i += 7) {
    Vec3f p = randomPointOn(positions, tris[i], rng, w);
    ASSERT_EQ(grid.distance(p), brute(p)) << "on triangle " << i;
    p[2] += off(rng);
    ASSERT_EQ(grid.distance(p), brute(p)) << "off triangle " << i;
  }
  for (int i = 0; i < 300; ++i) {
    const Vec3f p{u(rng), u(rng), 3 * hz(rng)};
    ASSERT_EQ(grid.distance(p), brute(p)) << "in the box " << i;
  }
}

// sampledHausdorff lets a sample stop at the first triangle within the error so far (it cannot
// raise the maximum); the result must be the maximum of the exact distances, bit for bit.
TEST(SampledHausdorff, IsTheMaximumOfExactDistancesBitForBit) {
  const int n = 24;
  Mesh m = testing::makeHeightField(n, n, 2.0);
  std::vector<std::array<std::uint32_t, 3>> fine(m.triangles.begin(), m.triangles.end());
  // A coarser triangulation over every second vertex of the same grid.
  auto id = [&](int x, int y) { return static_cast<std::uint32_t>(y * (n + 1) + x); };
  std::vector<std::array<std::uint32_t, 3>> coarse;
  for (int y = 0; y + 2 <= n; y += 2)
    for (int x = 0; x + 2 <= n; x += 2) {
      coarse.push_back({id(x, y), id(x + 2, y), id(x + 2, y + 2)});
      coarse.push_back({id(x, y), id(x + 2, y + 2), id(x, y + 2)});
    }
  auto exact = [&](const std::vector<std::array<std::uint32_t, 3>>& tris, const Vec3f& p) {
    double best2 = std::numeric_limits<double>::infinity();
    for (const auto& t : tris)
      best2 = std::min(best2, pointTriangleDistance2(p, m.positions[t[0]], m.positions[t[1]], m.positions[t[2]]));
    return std::sqrt(best2);
  };
  const auto& pos = m.positions;
  auto centroid = [&](const std::array<std::uint32_t, 3>& t) {
    Vec3f c;
    for (int k = 0; k < 3; ++k)
      c[k] = static_cast<float>((static_cast<double>(pos[t[0]][k]) + pos[t[1]][k] + pos[t[2]][k]) / 3.0);
    return c;
  };
  auto midpoint = [&](std::uint32_t i, std::uint32_t j) {
    Vec3f c;
    for (int k = 0; k < 3; ++k) c[k] = static_cast<float>(0.5 * (static_cast<double>(pos[i][k]) + pos[j][k]));
    return c;
  };
  for (int edge_samples = 0; edge_samples <= 3; ++edge_samples) {
    // sampledHausdorff's samples, each measured exactly.
    double worst = 0;
    for (const auto& t : coarse) {
      worst = std::max(worst, exact(fine, centroid(t)));
      for (int k = 0; k < edge_samples; ++k) worst = std::max(worst, exact(fine, midpoint(t[k], t[(k + 1) % 3])));
    }
    std::vector<bool> used(pos.size(), false), done(pos.size(), false);
    for (const auto& t : coarse)
      for (std::uint32_t v : t) used[v] = true;
    for (const auto& t : fine) {
      for (std::uint32_t v : t)
        if (!used[v] && !done[v]) {
          done[v] = true;
          worst = std::max(worst, exact(coarse, pos[v]));
        }
      worst = std::max(worst, exact(coarse, centroid(t)));
    }
    EXPECT_GT(worst, 0.0);
    EXPECT_EQ(sampledHausdorff(pos, coarse, fine, edge_samples), worst) << edge_samples << " edge samples";
  }
}

TEST(SampledHausdorff, IsZeroForIdenticalSetsAndSeesARemovedPeak) {
  Mesh m = testing::makeHeightField(4, 4, 0.0);
  std::vector<std::array<std::uint32_t, 3>> tris(m.triangles.begin(), m.triangles.end());
  EXPECT_EQ(sampledHausdorff(m.positions, tris, tris), 0.0);
  // Lift the centre vertex (2,2) by 1 and compare with the fan that skips it.
  m.positions[2 * 5 + 2][2] = 1.0f;
  std::vector<std::array<std::uint32_t, 3>> flat;
  for (const auto& t : tris)
    if (t[0] != 12 && t[1] != 12 && t[2] != 12) flat.push_back(t);
  // Close the hole around vertex 12 with a 2-triangle fan over (1,1)-(3,1)-(3,3)-(1,3)... the
  // ring is 6 vertices for this diagonal pattern; use its convex hull corners.
  flat.push_back({6, 8, 18});
  flat.push_back({6, 18, 16});
  EXPECT_NEAR(sampledHausdorff(m.positions, flat, tris), 1.0, 1e-6);
}

TEST(BuildPatchDag, FinestCutIsTheInputAndErrorsAreZero) {
  Mesh m = testing::makeHeightField(100, 60);
  auto dag = buildPatchDag(m, smallCells());
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  auto finest = cutTriangles(*dag, testing::finestCut(*dag));
  ASSERT_EQ(finest.size(), m.triangles.size());
  std::multiset<std::array<std::uint32_t, 3>> a(finest.begin(), finest.end()), b;
  for (const auto& t : m.triangles) b.insert(t);
  EXPECT_EQ(a, b);
  for (const PatchNode& n : dag->nodes) {
    if (n.level == 0) EXPECT_EQ(n.error, 0.0);
    EXPECT_LE(n.triangleCount(), 2000u);
    EXPECT_LE(n.vertexCount(), 65535u);
  }
}

TEST(BuildPatchDag, HasOneSmallRootAndRoughlyHalvesEachLevel) {
  Mesh m = testing::makeHeightField(150, 100);  // 30,000 triangles
  auto dag = buildPatchDag(m, smallCells());
  ASSERT_TRUE(dag.isOk());
  ASSERT_EQ(dag->roots, std::vector<std::uint32_t>{0});
  EXPECT_LE(dag->nodes[0].triangleCount(), 500u);
  const auto& per_level = dag->stats.triangles_per_level;
  ASSERT_GE(per_level.size(), 4u);
  for (std::size_t l = 1; l < per_level.size(); ++l) {
    EXPECT_LE(per_level[l], per_level[l - 1] * 0.7) << "level " << l;
  }
  EXPECT_LT(dag->stats.stored_triangles, 2.3 * m.triangles.size());
}

TEST(BuildPatchDag, EveryCutHasExactlyTheInputBoundary) {
  Mesh m = testing::makeHeightField(120, 80);
  auto dag = buildPatchDag(m, smallCells());
  ASSERT_TRUE(dag.isOk());
  const auto input_boundary = boundaryEdges(inputTriangles(m));
  std::vector<std::vector<bool>> cuts = {testing::finestCut(*dag), testing::coarsestCut(*dag)};
  for (std::uint32_t seed = 1; seed <= 8; ++seed) cuts.push_back(testing::randomCut(*dag, seed, 0.1 * seed));
  for (std::size_t c = 0; c < cuts.size(); ++c) {
    ASSERT_TRUE(validateCut(*dag, cuts[c]).isOk()) << c;
    auto tris = cutTriangles(*dag, cuts[c]);
    EXPECT_EQ(boundaryEdges(tris), input_boundary) << "cut " << c;
    EXPECT_EQ(testing::oddEdges(tris), input_boundary) << "cut " << c;
  }
}

TEST(BuildPatchDag, ErrorsAndSpheresAreSaturated) {
  Mesh m = testing::makeHeightField(120, 80, 2.0);
  auto dag = buildPatchDag(m, smallCells());
  ASSERT_TRUE(dag.isOk());
  for (const PatchNode& n : dag->nodes) {
    for (std::uint32_t c : n.children) {
      const PatchNode& child = dag->nodes[c];
      EXPECT_GE(n.error, child.error);
      double d = std::sqrt(std::pow(n.sphere[0] - child.sphere[0], 2) + std::pow(n.sphere[1] - child.sphere[1], 2) +
                           std::pow(n.sphere[2] - child.sphere[2], 2));
      EXPECT_GE(n.sphere[3] + 1e-9, d + child.sphere[3]);
    }
    for (const Vec3f& p : n.positions) {
      double d = std::sqrt(std::pow(p[0] - n.sphere[0], 2) + std::pow(p[1] - n.sphere[1], 2) +
                           std::pow(p[2] - n.sphere[2], 2));
      EXPECT_LE(d, n.sphere[3]);
    }
  }
  EXPECT_GT(dag->nodes[0].error, 0.0);
}

// The stated error bounds the distance of a node's surface from the full-resolution surface:
// points on the node's triangles (centroids and edge midpoints) lie within `error` of the input.
TEST(BuildPatchDag, ErrorBoundsDistanceToTheFullResolutionSurface) {
  Mesh m = testing::makeHeightField(80, 60, 3.0);
  auto dag = buildPatchDag(m, smallCells());
  ASSERT_TRUE(dag.isOk());
  std::vector<std::array<std::uint32_t, 3>> full(m.triangles.begin(), m.triangles.end());
  TriangleGrid grid(m.positions, full);
  int checked = 0;
  for (const PatchNode& n : dag->nodes) {
    if (n.level == 0) continue;
    double worst = 0;
    for (const auto& t : n.triangles) {
      for (int k = 0; k < 3; ++k) {
        const Vec3f& a = n.positions[t[k]];
        const Vec3f& b = n.positions[t[(k + 1) % 3]];
        const Vec3f& c = n.positions[t[(k + 2) % 3]];
        Vec3f mid{(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2};
        Vec3f third{(2 * a[0] + b[0] + c[0]) / 4, (2 * a[1] + b[1] + c[1]) / 4, (2 * a[2] + b[2] + c[2]) / 4};
        worst = std::max({worst, grid.distance(mid), grid.distance(third)});
      }
    }
    EXPECT_LE(worst, n.error * 1.05 + 1e-6) << "node " << n.id << " level " << n.level;
    ++checked;
  }
  EXPECT_GT(checked, 3);
}

TEST(BuildPatchDag, RejectsAnEmptyMesh) {
  Mesh m;
  auto dag = buildPatchDag(m);
  ASSERT_FALSE(dag.isOk());
  EXPECT_EQ(dag.status().message(), "buildHierarchy: the mesh has no triangles");
}

TEST(BuildPatchDag, StopsWhenCancelled) {
  Mesh m = testing::makeHeightField(100, 60);
  HierarchyOptions o = smallCells();
  o.cancelled = [] { return true; };
  auto dag = buildPatchDag(m, o);
  ASSERT_FALSE(dag.isOk());
  EXPECT_EQ(dag.status().message(), "bake cancelled");
}

TEST(ValidateCut, RejectsANodeWithoutItsParent) {
  Mesh m = testing::makeHeightField(100, 60);
  auto dag = buildPatchDag(m, smallCells());
  ASSERT_TRUE(dag.isOk());
  std::vector<bool> s(dag->nodes.size(), false);
  EXPECT_EQ(validateCut(*dag, s).message(), "cut: root node 0 is not selected");
  s[0] = true;
  const PatchNode& leaf = dag->nodes.back();
  s[leaf.id] = true;
  EXPECT_EQ(validateCut(*dag, s).message(), "cut: node " + std::to_string(leaf.id) +
                                                " is selected without its parent " + std::to_string(leaf.parents[0]));
}

}  // namespace
}  // namespace patina::bake
