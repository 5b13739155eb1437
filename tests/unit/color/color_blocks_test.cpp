// Colour mapping by blocks (color/color_mapping.h mapPhotoColorsByBlocks, issue 20 item 3)
// against the single-BVH mapping on a generated relief with synthetic photos: with blocks small
// enough that there are many, the colours and coverage are identical bit for bit (the depth map
// is an exact minimum over the blocks, and every per-point computation sees the same samples in
// the same order), the harmonisation gains too, and the quality report agrees to rounding; the
// blocked result does not depend on the thread count; a cancelled mapping leaves no files; and
// the bakeColor stage by blocks needs no state.mesh and attaches the single path's bytes; a
// swapped pair of photos is named by the misassignment test as by the single BVH.
#include <gtest/gtest.h>

#include <unistd.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <map>

#include "color/color_mapping.h"
#include "color/synthetic_photos.h"
#include "hierarchy/hierarchy.h"
#include "lighting/block_tracing.h"
#include "lighting/dag_vertices.h"
#include "patina/protocol/camera.h"
#include "pipeline.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"
#include "test_files.h"

namespace patina::bake::color {
namespace {

namespace fs = std::filesystem;
using protocol::ColorMask;
using testsupport::filesOpenIn;
using testsupport::readFile;

fs::path processDir() {
  return fs::path(PATINA_BINARY_DIR) / "test-data" / ("color-blocks-" + std::to_string(::getpid()));
}

// The relief, its photos, and its DAG in the streamed form runBake builds (several levels).
struct Fixture {
  TexturedMesh textured;
  PatchDag dag;
  fs::path dir;
  std::vector<ColorPhoto> photos;
};

Fixture& fixture() {
  static Fixture* f = [] {
    auto* out = new Fixture;
    out->textured = makeTexturedRelief(150);
    out->dir = processDir() / "photos";
    RayScene scene(out->textured.mesh);
    auto shots = orbitShots(out->textured.mesh, 8, 320, 240, {0, 0, 1}, 50, 2.6, -0.04, 0.01, 11);
    auto rig = writePhotoSet(out->textured, scene, shots, out->dir, 2);
    EXPECT_TRUE(rig.isOk()) << rig.status().toString();
    auto parsed = protocol::parsePatinaCameras(readFile(out->dir / "cameras.json"));
    EXPECT_TRUE(parsed.isOk()) << parsed.status().toString();
    if (parsed.isOk()) {
      for (const protocol::Camera& c : parsed->cameras)
        out->photos.push_back({c, out->dir / c.image, 1.0, std::nullopt});
    }
    HierarchyOptions h;
    h.max_cell_triangles = 2048;
    h.root_triangles = 1024;
    h.spill_nodes = true;
    auto dag = buildPatchDag(out->textured.mesh, h);
    EXPECT_TRUE(dag.isOk()) << dag.status().toString();
    if (dag.isOk()) out->dag = std::move(*dag);
    return out;
  }();
  return *f;
}

class ColorBlocksTest : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(processDir(), ec);
  }
};

// Per full-resolution vertex: linear colour and coverage (coverage 0 and black where unused).
struct ByVertex {
  std::vector<Rgb> colors;
  std::vector<std::uint8_t> coverage;
  std::vector<std::uint8_t> mapped;
  ColorMapping mapping;
};

ColorMappingOptions optionsFor(int variant, int threads) {
  ColorMappingOptions options;
  options.threads = threads;
  if (variant == 1) {  // the thesis's blend with the masks of the report tests: two flagged photos
    options.estimator = BlendEstimator::kMean;
    options.harmonize = false;
    options.masks.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil};
  } else if (variant == 2) {
    options.mode = BlendMode::kBestSingle;
    options.depth_normalization = DepthNormalization::kPhoto;
  } else if (variant == 3) {  // robust blend with every mask and chunks of a few points
    options.masks.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kFocus,
                           ColorMask::kStencil};
    options.depth_normalization = DepthNormalization::kCapped;
    options.sample_bytes = 64 * 1024;
  }
  return options;
}

ByVertex single(const Fixture& f, const ColorMappingOptions& options) {
  const Mesh& mesh = f.textured.mesh;
  const lighting::DagVertices points = lighting::collectDagVertices(f.dag, mesh);
  RayScene scene(mesh);
  auto m = mapPhotoColors(scene, mesh.origin, points.positions, points.normals, f.photos, options);
  EXPECT_TRUE(m.isOk()) << m.status().toString();
  ByVertex out;
  out.colors.assign(mesh.vertexCount(), Rgb{0, 0, 0});
  out.coverage.assign(mesh.vertexCount(), 0);
  out.mapped.assign(mesh.vertexCount(), 0);
  if (!m.isOk()) return out;
  for (std::size_t i = 0; i < points.source.size(); ++i) {
    out.colors[points.source[i]] = m->colors[i];
    out.coverage[points.source[i]] = m->coverage[i];
    out.mapped[points.source[i]] = 1;
  }
  out.mapping = std::move(*m);
  return out;
}

lighting::BlockSettings smallBlocks() {
  lighting::BlockSettings settings;
  settings.block_triangles = 5000;
  return settings;
}

ByVertex blocked(const Fixture& f, const ColorMappingOptions& options, std::size_t* blocks = nullptr) {
  lighting::BlockTracer tracer(f.dag, smallBlocks(), 0.0f, options.threads);
  if (blocks) *blocks = tracer.blockCount();
  ByVertex out;
  const std::size_t n = f.textured.mesh.vertexCount();
  out.colors.assign(n, Rgb{0, 0, 0});
  out.coverage.assign(n, 0);
  out.mapped.assign(n, 0);
  auto m = mapPhotoColorsByBlocks(
      tracer, f.dag.origin, f.photos, options,
      [&](const lighting::BlockPoints& points, std::span<const Rgb> colors, std::span<const std::uint8_t> coverage) {
        for (std::size_t i = 0; i < points.ids.size(); ++i) {
          EXPECT_EQ(out.mapped[points.ids[i]], 0) << "vertex " << points.ids[i] << " mapped twice";
          out.colors[points.ids[i]] = colors[i];
          out.coverage[points.ids[i]] = coverage[i];
          out.mapped[points.ids[i]] = 1;
        }
      });
  EXPECT_TRUE(m.isOk()) << m.status().toString();
  if (m.isOk()) out.mapping = std::move(*m);
  return out;
}

// The report without its timings.
nlohmann::json withoutSeconds(nlohmann::json j) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      if (it.key().rfind("seconds", 0) == 0 || it.key() == "packedTiles") {
        it = j.erase(it);
      } else {
        *it = withoutSeconds(*it);
        ++it;
      }
    }
  } else if (j.is_array()) {
    for (auto& e : j) e = withoutSeconds(e);
  }
  return j;
}

void expectSameColours(const ByVertex& a, const ByVertex& b) {
  ASSERT_EQ(a.colors.size(), b.colors.size());
  std::size_t differing = 0, mapped = 0;
  for (std::size_t v = 0; v < a.colors.size(); ++v) {
    EXPECT_EQ(a.mapped[v], b.mapped[v]) << "vertex " << v;
    mapped += a.mapped[v];
    bool same = a.coverage[v] == b.coverage[v];
    for (int c = 0; c < 3; ++c) {
      same = same && std::bit_cast<std::uint32_t>(a.colors[v][c]) == std::bit_cast<std::uint32_t>(b.colors[v][c]);
    }
    if (!same && differing++ < 5) {
      ADD_FAILURE() << "vertex " << v << ": coverage " << int(a.coverage[v]) << " vs " << int(b.coverage[v])
                    << ", colour " << a.colors[v][0] << " " << a.colors[v][1] << " " << a.colors[v][2] << " vs "
                    << b.colors[v][0] << " " << b.colors[v][1] << " " << b.colors[v][2];
    }
  }
  EXPECT_EQ(differing, 0u) << "of " << mapped << " vertices";
  EXPECT_GT(mapped, a.colors.size() * 9 / 10);
}

void expectSameReport(const ColorMapping& a, const ColorMapping& b) {
  EXPECT_EQ(a.points, b.points);
  EXPECT_EQ(a.covered_points, b.covered_points);
  EXPECT_EQ(a.z_near, b.z_near);
  EXPECT_EQ(a.warnings, b.warnings);
  ASSERT_EQ(a.images.size(), b.images.size());
  for (std::size_t k = 0; k < a.images.size(); ++k) {
    const ImageQuality &qa = a.images[k], &qb = b.images[k];
    SCOPED_TRACE(qa.image);
    EXPECT_EQ(qa.points, qb.points);
    EXPECT_EQ(qa.gain, qb.gain);  // the harmonisation solves from the same samples
    EXPECT_EQ(qa.depth_reference, qb.depth_reference);
    EXPECT_EQ(qa.min_weight, qb.min_weight);
    EXPECT_EQ(qa.max_weight, qb.max_weight);
    // Sums of the same terms in another order.
    EXPECT_NEAR(qa.mean_weight, qb.mean_weight, 1e-12 * qa.mean_weight);
    EXPECT_NEAR(qa.coherence, qb.coherence, 1e-9 * (1 + qa.coherence));
    EXPECT_NEAR(qa.harmonised_coherence, qb.harmonised_coherence, 1e-9 * (1 + qa.harmonised_coherence));
    EXPECT_NEAR(qa.outlier_fraction, qb.outlier_fraction, 1e-9);
    EXPECT_EQ(qa.flagged, qb.flagged);
    EXPECT_EQ(qa.reasons.size(), qb.reasons.size());
    EXPECT_EQ(qa.better_camera, qb.better_camera);
    ASSERT_EQ(qa.correction.has_value(), qb.correction.has_value());
    if (qa.correction) {
      // Two-pass sums there, running moments here: the same fit to rounding.
      EXPECT_EQ(qa.correction->kind, qb.correction->kind);
      EXPECT_NEAR(qa.correction->condition, qb.correction->condition, 1e-6 * qa.correction->condition);
      for (std::size_t e = 0; e < 16; ++e) EXPECT_NEAR(qa.correction->matrix[e], qb.correction->matrix[e], 1e-7) << e;
    }
  }
}

TEST_F(ColorBlocksTest, blockedColoursEqualTheSingleBvhBitForBit) {
  const Fixture& f = fixture();
  ASSERT_EQ(f.photos.size(), 8u);
  for (int variant = 0; variant < 4; ++variant) {
    SCOPED_TRACE("variant " + std::to_string(variant));
    const ColorMappingOptions options = optionsFor(variant, 2);
    std::size_t blocks = 0;
    const ByVertex one = single(f, options);
    const ByVertex many = blocked(f, options, &blocks);
    EXPECT_GE(blocks, 8u);
    expectSameColours(one, many);
    expectSameReport(one.mapping, many.mapping);
    if (variant == 1) {  // the report tests' case: the biased and the blurred photo are flagged
      EXPECT_TRUE(many.mapping.images[1].flagged);
      EXPECT_TRUE(many.mapping.images[1].correction.has_value());
    }
    if (variant == 0) EXPECT_TRUE(many.mapping.harmonization.has_value());
  }
}

// The misassignment test of the report by blocks: two photos swapped between their cameras are
// each named with the other's camera, as the single BVH names them.
TEST_F(ColorBlocksTest, aSwappedPairOfPhotosIsNamedByBlocksAsByTheSingleBvh) {
  const Fixture& f = fixture();
  std::vector<ColorPhoto> swapped = f.photos;
  std::swap(swapped[0].file, swapped[4].file);
  auto runBoth = [&](const ColorMappingOptions& options) {
    const Mesh& mesh = f.textured.mesh;
    const lighting::DagVertices points = lighting::collectDagVertices(f.dag, mesh);
    RayScene scene(mesh);
    auto one = mapPhotoColors(scene, mesh.origin, points.positions, points.normals, swapped, options);
    lighting::BlockTracer tracer(f.dag, smallBlocks(), 0.0f, options.threads);
    auto many = mapPhotoColorsByBlocks(
        tracer, f.dag.origin, swapped, options,
        [](const lighting::BlockPoints&, std::span<const Rgb>, std::span<const std::uint8_t>) {});
    EXPECT_TRUE(one.isOk()) << one.status().toString();
    EXPECT_TRUE(many.isOk()) << many.status().toString();
    if (!one.isOk() || !many.isOk()) return std::make_pair(ColorMapping{}, ColorMapping{});
    return std::make_pair(std::move(*one), std::move(*many));
  };
  const auto [one, many] = runBoth(optionsFor(0, 2));
  ASSERT_EQ(many.images.size(), swapped.size());
  expectSameReport(one, many);
  ASSERT_TRUE(many.images[0].better_camera.has_value());
  ASSERT_TRUE(many.images[4].better_camera.has_value());
  EXPECT_EQ(*many.images[0].better_camera, "shot_4.png");
  EXPECT_EQ(*many.images[4].better_camera, "shot_0.png");
}

TEST_F(ColorBlocksTest, blockedMappingDoesNotDependOnTheThreadCount) {
  const Fixture& f = fixture();
  for (int variant : {0, 1}) {
    SCOPED_TRACE("variant " + std::to_string(variant));
    const ByVertex a = blocked(f, optionsFor(variant, 1));
    const ByVertex b = blocked(f, optionsFor(variant, 2));
    expectSameColours(a, b);
    // The report too, bit for bit: its sums merge in an order fixed by the blocks and the tiles.
    EXPECT_EQ(withoutSeconds(a.mapping.toJson()), withoutSeconds(b.mapping.toJson()));
  }
}

TEST_F(ColorBlocksTest, cancellingLeavesNoTemporaryFiles) {
  const Fixture& f = fixture();
  const fs::path temp = processDir() / "temp";
  fs::create_directories(temp);
  // Cancel early (while the depth maps are traced) and late (while the blocks are blended).
  for (int after : {3, 40}) {
    SCOPED_TRACE("cancelled at check " + std::to_string(after));
    ColorMappingOptions options = optionsFor(0, 2);
    options.temp_dir = temp;
    int checks = 0;
    bool saw_files = false;
    options.cancelled = [&] {
      if (filesOpenIn(temp) > 0) saw_files = true;
      return ++checks >= after;
    };
    lighting::BlockTracer tracer(f.dag, smallBlocks(), 0.0f, 2);
    auto m = mapPhotoColorsByBlocks(
        tracer, f.dag.origin, f.photos, options,
        [](const lighting::BlockPoints&, std::span<const Rgb>, std::span<const std::uint8_t>) {});
    ASSERT_FALSE(m.isOk());
    EXPECT_EQ(m.status().message(), "bake cancelled");
    EXPECT_GE(checks, after);
    EXPECT_TRUE(saw_files);            // the maps were on disk while it ran,
    EXPECT_EQ(filesOpenIn(temp), 0u);  // are closed,
    EXPECT_TRUE(fs::is_empty(temp)) << fs::begin(fs::directory_iterator(temp))->path();  // and never had a name
  }
}

// The stage: by blocks it reads no mesh (a streamed DAG and an empty state.mesh, as runBake leaves
// them once buildHierarchy released the mesh) and attaches the single path's bytes to every node.
TEST_F(ColorBlocksTest, bakeColorByBlocksNeedsNoMeshAndAttachesTheSameBytes) {
  const Fixture& f = fixture();
  BakeInputs in;
  in.photos_dir = f.dir;
  in.cameras = f.dir / "cameras.json";
  auto scene = protocol::parseScene(R"({"effects":{"color":{}}})");
  ASSERT_TRUE(scene.isOk()) << scene.status().toString();
  in.scene = *scene;
  auto bake = [&](std::uint32_t block_triangles, bool with_mesh) {
    HierarchyOptions h;
    h.max_cell_triangles = 2048;
    h.root_triangles = 1024;
    h.spill_nodes = true;
    auto dag = buildPatchDag(f.textured.mesh, h);
    EXPECT_TRUE(dag.isOk());
    BakeState state;
    state.inputs = &in;
    if (with_mesh) state.mesh = f.textured.mesh;
    state.dag = std::move(*dag);
    state.settings.threads = 2;
    state.settings.lighting_blocks.block_triangles = block_triangles;
    BakeObserver observer;
    StageContext context("bakeColor", observer);
    const nlohmann::json metrics = bakeColor(state, context);
    EXPECT_EQ(metrics["blocked"], block_triangles > 0);
    std::map<std::uint32_t, std::vector<std::uint8_t>> by_node;
    forEachNode(
        state.dag,
        [&](PatchNode& node) {
          for (const VertexAttribute& a : node.attributes) {
            if (a.name == "color") by_node[node.id] = a.data;
          }
        },
        1);
    return std::make_pair(by_node, metrics);
  };
  const auto [one, one_metrics] = bake(0, true);
  const auto [many, many_metrics] = bake(5000, false);
  EXPECT_GE(many_metrics["blocks"]["blocks"].get<std::size_t>(), 8u);
  ASSERT_EQ(one.size(), f.dag.nodes.size());
  ASSERT_EQ(many.size(), one.size());
  for (const auto& [id, data] : one) EXPECT_EQ(many.at(id), data) << "node " << id;
  EXPECT_EQ(one_metrics["coveredPoints"], many_metrics["coveredPoints"]);
  EXPECT_EQ(one_metrics["points"], many_metrics["points"]);
}

}  // namespace
}  // namespace patina::bake::color
