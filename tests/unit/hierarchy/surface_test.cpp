// The geometric promises of the patch DAG on generated meshes: the stated error bounds the
// distance in both directions (node -> full resolution is in hierarchy_test.cpp; here full
// resolution -> node), and simplification folds no triangle over on flat or near-flat regions.
#include <gtest/gtest.h>

#include <cstdio>

#include "dag_checks.h"
#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "surface_checks.h"

namespace patina::bake {
namespace {

HierarchyOptions smallCells() {
  HierarchyOptions o;
  o.max_cell_triangles = 4000;
  o.root_triangles = 1000;
  o.threads = 2;
  return o;
}

std::vector<std::uint32_t> everyNode(const PatchDag& dag) {
  std::vector<std::uint32_t> ids;
  for (const PatchNode& n : dag.nodes)
    if (n.level > 0) ids.push_back(n.id);
  return ids;
}

// Sampling tolerance of the reverse bound: the stated error is itself a sampled estimate
// (removed vertices, input centroids and edge midpoints against the simplified cell), so a test
// sample between estimator samples may lie a little farther; 5% + 1e-6 absolute, as for the
// node -> full-resolution direction.
constexpr double kTolerance = 1.05;

TEST(SurfaceBound, FullResolutionLiesWithinTheErrorOfEveryCoarseNodeOfARelief) {
  auto mesh = generateMesh({"relief", 60000, 3, {0, 0, 0}});
  ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
  auto dag = buildPatchDag(*mesh, smallCells());
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  auto bound = testing::reverseErrorBound(*dag, *mesh, everyNode(*dag));
  EXPECT_GT(bound.nodes, dag->nodes.size() / 3);
  EXPECT_GT(bound.samples, 100000u);
  EXPECT_LE(bound.worst_ratio, kTolerance) << "excess " << bound.worst_excess;
  std::printf("relief: %zu nodes, %zu samples, worst distance / error %.3f\n", bound.nodes, bound.samples,
              bound.worst_ratio);
}

// The checker must also be able to fail: with every error understated 4x the bound breaks.
TEST(SurfaceBound, FullResolutionLiesWithinTheErrorOfEveryCoarseNodeOfAHeightField) {
  Mesh mesh = testing::makeHeightField(200, 150, 3.0);
  auto dag = buildPatchDag(mesh, smallCells());
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  auto bound = testing::reverseErrorBound(*dag, mesh, everyNode(*dag));
  EXPECT_GT(bound.nodes, dag->nodes.size() / 3);
  EXPECT_LE(bound.worst_ratio, kTolerance) << "excess " << bound.worst_excess;
  std::printf("height field: %zu nodes, %zu samples, worst distance / error %.3f\n", bound.nodes, bound.samples,
              bound.worst_ratio);
  for (PatchNode& n : dag->nodes) n.error *= 0.25;
  EXPECT_GT(testing::reverseErrorBound(*dag, mesh, everyNode(*dag)).worst_ratio, kTolerance);
}

testing::FlipCount flipsOf(const Mesh& mesh, const HierarchyOptions& options) {
  auto dag = buildPatchDag(mesh, options);
  EXPECT_TRUE(dag.isOk()) << dag.status().message();
  if (!dag.isOk()) return {};
  return testing::countFlips(*dag, computeVertexNormals(mesh));
}

TEST(FlatRegions, AnExactlyFlatMeshKeepsEveryTriangleFacingUp) {
  Mesh mesh = testing::makeHeightField(240, 160, 0.0);  // 76,800 coplanar triangles
  auto flips = flipsOf(mesh, smallCells());
  EXPECT_GT(flips.checked, 30000u);
  EXPECT_EQ(flips.flipped, 0u);
}

TEST(FlatRegions, ANearlyFlatMeshKeepsEveryTriangleFacingUp) {
  Mesh mesh = testing::makeHeightField(240, 160, 1e-4);
  auto flips = flipsOf(mesh, smallCells());
  EXPECT_GT(flips.checked, 30000u);
  EXPECT_EQ(flips.flipped, 0u);
}

TEST(FlatRegions, AFlatMeshWithTheDefaultCellsKeepsEveryTriangleFacingUp) {
  Mesh mesh = testing::makeHeightField(300, 300, 0.0);  // 180,000 triangles, 32K cells
  HierarchyOptions o;
  o.threads = 2;
  auto flips = flipsOf(mesh, o);
  EXPECT_GT(flips.checked, 50000u);
  EXPECT_EQ(flips.flipped, 0u);
}

}  // namespace
}  // namespace patina::bake
