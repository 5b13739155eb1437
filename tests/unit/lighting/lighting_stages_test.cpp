// bakeAmbientOcclusion / bakeShOcclusion over a real patch DAG: every node, coarse ones
// included, gets the attribute, decoded values equal the full-resolution kernel's for the same
// vertex, and nothing is NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "analytic_meshes.h"
#include "hierarchy/hierarchy.h"
#include "lighting/attribute_encoding.h"
#include "lighting/occlusion_transfer.h"
#include "pipeline.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"

namespace patina::bake {
namespace {

struct StageFixture {
  BakeInputs inputs;
  BakeState state;
  BakeObserver observer;

  explicit StageFixture(int grid) {
    state.inputs = &inputs;
    state.mesh = testing::relief(grid);
    state.mesh.normals = lighting::areaWeightedNormals(state.mesh);
    HierarchyOptions options;
    options.max_cell_triangles = 2048;
    options.root_triangles = 512;
    auto dag = buildPatchDag(state.mesh, options);
    if (!dag.isOk()) throw std::runtime_error(dag.status().message());
    state.dag = std::move(dag).value();
  }
};

const VertexAttribute* findAttribute(const PatchNode& node, const std::string& name) {
  for (const VertexAttribute& a : node.attributes) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

TEST(LightingStages, ambientOcclusionReachesEveryNodeAndMatchesTheKernel) {
  StageFixture f(96);
  ASSERT_GT(f.state.dag.nodes.size(), 3u);  // several levels: coarse nodes exist
  protocol::AmbientOcclusionEffect effect;
  effect.rays = 64;
  f.inputs.scene.ambient_occlusion = effect;
  const StageContext context("bakeAmbientOcclusion", f.observer);
  const nlohmann::json metrics = bakeAmbientOcclusion(f.state, context);
  EXPECT_EQ(metrics["raysPerVertex"], 64);
  EXPECT_EQ(metrics["vertices"], f.state.mesh.vertexCount());

  // The kernel on the full-resolution vertices with the same ids gives the same numbers.
  const RayScene scene(f.state.mesh);
  std::vector<std::uint64_t> ids(f.state.mesh.vertexCount());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  lighting::TransferOptions options;
  options.rays = 64;
  const auto expected = lighting::computeAmbientOcclusion(scene, f.state.mesh,
                                                          {f.state.mesh.positions, f.state.mesh.normals, ids}, options);
  int coarse = 0;
  for (const PatchNode& node : f.state.dag.nodes) {
    const VertexAttribute* ao = findAttribute(node, "ao");
    ASSERT_NE(ao, nullptr) << "node " << node.id;
    EXPECT_EQ(ao->type, AttributeType::kUint8);
    EXPECT_EQ(ao->components, 1);
    EXPECT_EQ(ao->encoding["encoding"], "unorm8");
    ASSERT_EQ(ao->data.size(), node.vertexCount());
    for (std::size_t i = 0; i < node.vertexCount(); ++i) {
      const float v = lighting::decodeAoUnorm(ao->data, 8, i);
      ASSERT_NEAR(v, expected[node.source_vertices[i]], 0.5 / 255 + 1e-6);
    }
    coarse += node.level > 0;
  }
  EXPECT_GT(coarse, 0);
}

TEST(LightingStages, shOcclusionStoresScaledInt16ThatDecodesToTheTransfer) {
  StageFixture f(64);
  protocol::ShOcclusionEffect effect;
  effect.order = 2;
  effect.rays = 32;
  effect.bounces = 1;
  f.inputs.scene.sh_occlusion = effect;
  const StageContext context("bakeShOcclusion", f.observer);
  const nlohmann::json metrics = bakeShOcclusion(f.state, context);
  EXPECT_EQ(metrics["coefficients"], 9);
  const double scale = metrics["scale"];
  EXPECT_GT(scale, 0.0);
  const RayScene scene(f.state.mesh);
  std::vector<std::uint64_t> ids(f.state.mesh.vertexCount());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  lighting::TransferOptions options;
  options.rays = 32;
  options.bounces = 1;
  options.sh_order = 2;
  const auto expected =
      lighting::computeTransfer(scene, f.state.mesh, {f.state.mesh.positions, f.state.mesh.normals, ids}, options);
  for (const PatchNode& node : f.state.dag.nodes) {
    const VertexAttribute* sh = findAttribute(node, "sh");
    ASSERT_NE(sh, nullptr) << "node " << node.id;
    EXPECT_EQ(sh->type, AttributeType::kInt16);
    EXPECT_EQ(sh->components, 9);
    EXPECT_EQ(sh->encoding["scale"], scale);
    EXPECT_EQ(sh->encoding["order"], 2);
    ASSERT_EQ(sh->data.size(), node.vertexCount() * 9 * 2);
    for (std::size_t i = 0; i < node.vertexCount(); ++i) {
      // Unit sky: E = 2 sqrt(pi) t_0 is the irradiance; E / pi is in the AO range.
      const float e = 2.0f * std::sqrt(std::numbers::pi_v<float>) * lighting::decodeShInt16(sh->data, scale, i * 9) /
                      std::numbers::pi_v<float>;
      ASSERT_TRUE(std::isfinite(e));
      for (int j = 0; j < 9; ++j) {
        ASSERT_NEAR(lighting::decodeShInt16(sh->data, scale, i * 9 + j),
                    std::numbers::pi * expected[node.source_vertices[i] * 9 + j], 0.5 * scale + 1e-6);
      }
      ASSERT_GE(e, -1e-3f);
      ASSERT_LE(e, 1.0f + 1e-3f);
    }
  }
}

TEST(LightingStages, stageWithoutItsEffectRefuses) {
  StageFixture f(16);
  const StageContext context("bakeAmbientOcclusion", f.observer);
  try {
    (void)bakeAmbientOcclusion(f.state, context);
    FAIL() << "no throw";
  } catch (const StageError& e) {
    EXPECT_EQ(e.status().message(), "the scene has no ambientOcclusion effect");
  }
}

TEST(LightingStages, cancellationFailsTheStage) {
  StageFixture f(32);
  f.inputs.scene.ambient_occlusion = protocol::AmbientOcclusionEffect{};
  f.observer.cancelled = [] { return true; };
  const StageContext context("bakeAmbientOcclusion", f.observer);
  try {
    (void)bakeAmbientOcclusion(f.state, context);
    FAIL() << "no throw";
  } catch (const StageError& e) {
    EXPECT_EQ(e.status().message(), "bake cancelled");
    EXPECT_EQ(e.status().code(), protocol::StatusCode::kFailedPrecondition);
  }
}

}  // namespace
}  // namespace patina::bake
