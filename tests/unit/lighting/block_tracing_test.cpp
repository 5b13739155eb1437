// Bakes by blocks (lighting/block_tracing.h, issue 20 item 2) against the single full BVH: AO,
// SH transfer and sun masks on the igea scan and on a relief, within the stated tolerance (RMS
// and max difference), the RMS below the Monte-Carlo error of the same rays, bit-identical
// results at 1 and 2 threads, and exact agreement when the near field reaches every occluder
// (an AO maxDistance).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "analytic_meshes.h"
#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "lighting/block_tracing.h"
#include "lighting/dag_vertices.h"
#include "lighting/occlusion_transfer.h"
#include "lighting/spherical_harmonics.h"
#include "raycast/ray_scene.h"
#include "raycast/shared_ray_scene.h"
#include "sun/sun_shadows.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

struct Model {
  Mesh mesh;
  PatchDag dag;
};

// A streamed DAG (node geometry in the spill store, as runBake builds it).
Model modelOf(Mesh mesh, std::uint32_t cell_triangles) {
  Model m;
  m.mesh = std::move(mesh);
  if (m.mesh.normals.size() != m.mesh.positions.size()) m.mesh.normals = lighting::areaWeightedNormals(m.mesh);
  HierarchyOptions options;
  options.max_cell_triangles = cell_triangles;
  options.spill_nodes = true;
  auto dag = buildPatchDag(m.mesh, options);
  if (!dag.isOk()) throw std::runtime_error(dag.status().message());
  m.dag = std::move(dag).value();
  return m;
}

const Model& igea() {
  static Model* model = [] {
    const fs::path file = fs::path(PATINA_SHARED_DATA) / "igea.ply";
    if (!fs::exists(file)) {
      ADD_FAILURE() << file << " is missing: the shared data folder is needed for this test";
      return new Model;
    }
    auto ingested = ingestMesh(file);
    if (!ingested.isOk()) {
      ADD_FAILURE() << ingested.status().message();
      return new Model;
    }
    return new Model(modelOf(std::move(ingested->mesh), 32768));
  }();
  return *model;
}

// The single-BVH values per full-resolution vertex (NaN where no node uses it).
std::vector<float> single(const Model& m, const lighting::TransferOptions& options) {
  const lighting::TracingSetup tracing = lighting::prepareTracing(m.dag, m.mesh);
  const auto& p = tracing.points;
  const std::vector<float> values =
      lighting::computeTransfer(*tracing.scene, m.mesh, {p.positions, p.normals, p.ids}, options);
  const int c = options.sh_order < 0 ? 1 : lighting::shCoefficientCount(options.sh_order);
  std::vector<float> out(m.mesh.vertexCount() * std::size_t(c), std::numeric_limits<float>::quiet_NaN());
  for (std::size_t i = 0; i < p.source.size(); ++i)
    std::copy_n(values.data() + i * c, c, out.data() + std::size_t(p.source[i]) * c);
  releaseSharedRayScene(m.mesh);
  return out;
}

std::vector<float> blocked(const Model& m, const lighting::BlockSettings& settings,
                           const lighting::TransferOptions& options, nlohmann::json* metrics = nullptr) {
  lighting::BlockTracer tracer(m.dag, settings, options.max_distance, options.threads);
  std::uint64_t rays = 0;
  std::vector<float> values = lighting::blockedTransfer(tracer, options, {}, rays);
  if (metrics) *metrics = tracer.metrics();
  return values;
}

struct Difference {
  double rms = 0, max = 0;
  std::size_t count = 0;
};

// Over every component of every vertex both have.
Difference differenceOf(const std::vector<float>& a, const std::vector<float>& b) {
  Difference d;
  double sum = 0;
  EXPECT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
    EXPECT_EQ(std::isnan(a[i]), std::isnan(b[i])) << "value " << i;
    if (std::isnan(a[i]) || std::isnan(b[i])) continue;
    const double e = double(a[i]) - double(b[i]);
    sum += e * e;
    d.max = std::max(d.max, std::fabs(e));
    ++d.count;
  }
  d.rms = d.count ? std::sqrt(sum / double(d.count)) : 0.0;
  return d;
}

lighting::BlockSettings smallBlocks() {
  lighting::BlockSettings s;
  s.block_triangles = 32768;  // igea: 9 blocks
  return s;
}

// Stated tolerance of the default blocks (docs/benchmarks.md "Bakes by blocks"): the RMS
// difference stays below half the Monte-Carlo RMS error of the rays, the largest below 0.15.
constexpr double kMaxDifference = 0.15;

TEST(BlockTracing, igeaAoMatchesTheSingleBvhWithinTheMonteCarloError) {
  const Model& m = igea();
  ASSERT_GT(m.mesh.vertexCount(), 100000u);
  lighting::TransferOptions options;
  options.rays = 64;
  const std::vector<float> reference = single(m, options);
  nlohmann::json metrics;
  const std::vector<float> by_blocks = blocked(m, smallBlocks(), options, &metrics);
  EXPECT_GT(metrics["blocks"].get<int>(), 4) << metrics.dump();
  EXPECT_FALSE(metrics["farLevel"].is_null()) << metrics.dump();
  // The Monte-Carlo error of 64 rays: two independent direction sets differ by sqrt(2) x it.
  lighting::TransferOptions other = options;
  other.seed ^= 0x9e3779b97f4a7c15ull;
  const Difference mc = differenceOf(reference, single(m, other));
  const Difference d = differenceOf(reference, by_blocks);
  const double mc_rms = mc.rms / std::sqrt(2.0);
  std::cout << "igea AO 64 rays: blocked vs single RMS " << d.rms << " max " << d.max << "; Monte-Carlo RMS " << mc_rms
            << "; " << metrics.dump() << "\n";
  EXPECT_EQ(d.count, mc.count);
  EXPECT_LT(d.rms, 0.5 * mc_rms);
  EXPECT_LT(d.max, kMaxDifference);
}

TEST(BlockTracing, resultsAreIdenticalAtOneAndTwoThreads) {
  const Model& m = igea();
  lighting::TransferOptions options;
  options.rays = 16;
  options.threads = 1;
  const std::vector<float> one = blocked(m, smallBlocks(), options);
  options.threads = 2;
  const std::vector<float> two = blocked(m, smallBlocks(), options);
  ASSERT_EQ(one.size(), two.size());
  EXPECT_EQ(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)), 0);
}

TEST(BlockTracing, igeaShTransferMatchesTheSingleBvhWithinTheMonteCarloError) {
  const Model& m = igea();
  lighting::TransferOptions options;
  options.rays = 32;
  options.sh_order = 1;
  const std::vector<float> reference = single(m, options);
  const std::vector<float> by_blocks = blocked(m, smallBlocks(), options);
  lighting::TransferOptions other = options;
  other.seed ^= 0x9e3779b97f4a7c15ull;
  const Difference mc = differenceOf(reference, single(m, other));
  const Difference d = differenceOf(reference, by_blocks);
  std::cout << "igea SH1 32 rays: blocked vs single RMS " << d.rms << " max " << d.max << "; Monte-Carlo RMS "
            << mc.rms / std::sqrt(2.0) << "\n";
  EXPECT_LT(d.rms, 0.5 * mc.rms / std::sqrt(2.0));
  EXPECT_LT(d.max, kMaxDifference);
}

TEST(BlockTracing, igeaSunMasksAgreeWithTheSingleBvh) {
  const Model& m = igea();
  std::vector<sun::SunStepDirection> steps;
  for (int i = 0; i < 24; ++i) {
    const double az = 0.26 * i, el = 0.15 + 0.05 * (i % 6);
    steps.push_back(
        {{float(std::cos(az) * std::cos(el)), float(std::sin(az) * std::cos(el)), float(std::sin(el))}, true});
  }
  const lighting::TracingSetup tracing = lighting::prepareTracing(m.dag, m.mesh);
  const auto& p = tracing.points;
  const std::vector<std::uint32_t> reference = sun::computeSunMasks(*tracing.scene, p.positions, p.normals, steps);
  releaseSharedRayScene(m.mesh);
  lighting::BlockTracer tracer(m.dag, smallBlocks(), std::nullopt, 0);
  std::size_t differing = 0, compared = 0;
  ASSERT_TRUE(tracer.forEachBlock(
      [&](const RayScene& scene, const lighting::BlockPoints& points, const std::function<bool(double)>&) {
        const auto masks = sun::computeSunMasks(scene, points.positions, points.normals, steps);
        for (std::size_t i = 0; i < points.ids.size(); ++i) {
          const std::uint32_t want = reference[p.point_of_source[points.ids[i]]];
          differing += std::size_t(std::popcount(want ^ masks[i]));
          compared += steps.size();
        }
        return true;
      }));
  EXPECT_EQ(compared, p.positions.size() * steps.size());
  const double fraction = double(differing) / double(compared);
  std::cout << "igea sun 24 steps: " << differing << " of " << compared << " bits differ (" << fraction << ")\n";
  EXPECT_LT(fraction, 0.005);
}

TEST(BlockTracing, aoMaxDistanceWithinTheHaloIsExact) {
  const Model m = modelOf(testing::relief(160), 2048);
  lighting::TransferOptions options;
  options.rays = 32;
  options.max_distance = 0.2f;
  lighting::BlockSettings settings;
  settings.block_triangles = 8192;
  nlohmann::json metrics;
  const std::vector<float> by_blocks = blocked(m, settings, options, &metrics);
  EXPECT_GT(metrics["blocks"].get<int>(), 4) << metrics.dump();
  EXPECT_TRUE(metrics["farLevel"].is_null()) << metrics.dump();
  const Difference d = differenceOf(single(m, options), by_blocks);
  EXPECT_EQ(d.max, 0.0) << "RMS " << d.rms;
}

TEST(BlockTracing, bouncesAndObscuranceMatchTheSingleBvhOnARelief) {
  const Model m = modelOf(testing::relief(160), 2048);
  lighting::BlockSettings settings;
  settings.block_triangles = 8192;
  for (const bool obscurance : {false, true}) {
    lighting::TransferOptions options;
    options.rays = 32;
    options.bounces = obscurance ? 0 : 1;
    options.obscurance = obscurance;
    const std::vector<float> reference = single(m, options);
    lighting::TransferOptions other = options;
    other.seed ^= 0x9e3779b97f4a7c15ull;
    const Difference mc = differenceOf(reference, single(m, other));
    const Difference d = differenceOf(reference, blocked(m, settings, options));
    std::cout << (obscurance ? "obscurance" : "1 bounce") << ": blocked vs single RMS " << d.rms << " max " << d.max
              << "; Monte-Carlo RMS " << mc.rms / std::sqrt(2.0) << "\n";
    EXPECT_LT(d.rms, 0.5 * mc.rms / std::sqrt(2.0));
    EXPECT_LT(d.max, kMaxDifference);
  }
}

TEST(BlockTracing, refusesBadSettings) {
  const Model m = modelOf(testing::relief(32), 2048);
  lighting::BlockSettings settings;
  settings.block_triangles = 0;
  EXPECT_THROW(lighting::BlockTracer(m.dag, settings, std::nullopt, 1), std::invalid_argument);
  settings.block_triangles = 100;
  settings.halo_factor = 0;
  EXPECT_THROW(lighting::BlockTracer(m.dag, settings, std::nullopt, 1), std::invalid_argument);
}

}  // namespace
}  // namespace patina::bake
