// The real scan: igea (268,686 triangles) through buildHierarchy + encodePatches with the
// default settings, checked for cracks on decoded cuts and decoded by Google's draco_decoder.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "dag_checks.h"
#include "hierarchy/hierarchy.h"
#include "hierarchy/patch_encoder.h"
#include "ingest/ingest.h"
#include "surface_checks.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

struct IgeaModel {
  Mesh mesh;
  PatchDag dag;
  EncodedModel model;
};

// Built once for all tests of this file (a few seconds).
const IgeaModel& igea() {
  static IgeaModel* model = [] {
    auto* m = new IgeaModel;
    const fs::path file = fs::path(PATINA_SHARED_DATA) / "igea.ply";
    if (!fs::exists(file)) {
      ADD_FAILURE() << file << " is missing: the shared data folder is needed for this test";
      return m;
    }
    auto ingested = ingestMesh(file);
    EXPECT_TRUE(ingested.isOk()) << ingested.status().message();
    if (!ingested.isOk()) return m;
    m->mesh = std::move(ingested->mesh);
    auto dag = buildPatchDag(m->mesh);
    EXPECT_TRUE(dag.isOk()) << dag.status().message();
    m->dag = std::move(dag).value();
    auto encoded = encodePatchDag(m->dag, {}, "mm");
    EXPECT_TRUE(encoded.isOk()) << encoded.status().message();
    m->model = std::move(encoded).value();
    return m;
  }();
  return *model;
}

TEST(Igea, NodesRespectTheLimitsAndTheRootIsSmall) {
  const IgeaModel& m = igea();
  ASSERT_FALSE(m.dag.nodes.empty());
  ASSERT_EQ(m.dag.roots.size(), 1u);
  EXPECT_LE(m.dag.nodes[0].triangleCount(), 4096u);
  for (const PatchNode& n : m.dag.nodes) {
    EXPECT_LE(n.triangleCount(), 32768u);
    EXPECT_LE(n.vertexCount(), 65535u);
  }
  // A batched multi-triangulation of halving levels stores about twice the input.
  EXPECT_LT(m.dag.stats.stored_triangles, 2.2 * m.mesh.triangleCount());
}

TEST(Igea, DecodedCutsAreCrackFreeAndTheFinestIsTheInput) {
  const IgeaModel& m = igea();
  ASSERT_FALSE(m.dag.nodes.empty());
  std::map<testing::GridKey, std::uint32_t> weld;
  const auto input = testing::weldedInput(m.mesh, m.model.index["grid"], weld);
  const auto input_boundary = testing::boundaryEdges(input);
  std::vector<std::vector<bool>> cuts = {testing::finestCut(m.dag), testing::coarsestCut(m.dag)};
  for (std::uint32_t seed = 1; seed <= 4; ++seed) cuts.push_back(testing::randomCut(m.dag, seed, 0.2 * seed));
  for (std::size_t c = 0; c < cuts.size(); ++c) {
    auto cut = testing::decodeCut(m.model.index, m.model.chunks, cuts[c], weld);
    EXPECT_EQ(testing::boundaryEdges(cut.triangles), input_boundary) << "cut " << c;
    EXPECT_EQ(testing::oddEdges(cut.triangles), input_boundary) << "cut " << c;
    if (c == 0) {
      EXPECT_EQ(cut.triangles.size() + cut.degenerate, m.mesh.triangleCount());
      EXPECT_EQ(cut.triangles.size(), input.size());
    }
  }
}

TEST(Igea, GooglesDracoDecoderDecodesEveryPatch) {
  const IgeaModel& m = igea();
  ASSERT_FALSE(m.dag.nodes.empty());
  ASSERT_EQ(std::system("command -v draco_decoder > /dev/null"), 0) << "draco_decoder (Debian 'draco') is not on PATH";
  const fs::path dir = fs::temp_directory_path() / ("patina_igea_draco_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::size_t patches = 0;
  for (const auto& node : m.model.index["nodes"]) {
    const std::uint32_t id = node["id"];
    std::size_t k = 0;
    for (const auto& p : node["patches"]) {
      const fs::path drc = dir / ("n" + std::to_string(id) + "_p" + std::to_string(k) + ".drc");
      const fs::path ply = dir / ("n" + std::to_string(id) + "_p" + std::to_string(k) + ".ply");
      {
        std::ofstream out(drc, std::ios::binary);
        out.write(reinterpret_cast<const char*>(m.model.chunks[id].data()) + p["offset"].get<std::size_t>(),
                  p["size"].get<std::streamsize>());
      }
      const std::string cmd = "draco_decoder -i '" + drc.string() + "' -o '" + ply.string() + "' > /dev/null 2>&1";
      ASSERT_EQ(std::system(cmd.c_str()), 0) << "node " << id << " patch " << k;
      // The decoded PLY declares the patch's face count.
      std::ifstream in(ply, std::ios::binary);
      std::string line, faces;
      while (std::getline(in, line) && line != "end_header")
        if (line.rfind("element face ", 0) == 0) faces = line.substr(13);
      EXPECT_EQ(faces, std::to_string(p["triangles"].get<std::size_t>())) << "node " << id << " patch " << k;
      ++patches;
      ++k;
    }
  }
  fs::remove_all(dir);
  EXPECT_GT(patches, m.dag.nodes.size());
}

// Simplification folds no triangle of the scan over (normal against the full-resolution vertex
// normals of its corners).
TEST(Igea, NoSimplifiedTriangleIsFlipped) {
  const IgeaModel& m = igea();
  ASSERT_FALSE(m.dag.nodes.empty());
  auto flips = testing::countFlips(m.dag, computeVertexNormals(m.mesh));
  EXPECT_GT(flips.checked, 200000u);
  EXPECT_EQ(flips.flipped, 0u);
}

// Full resolution -> node: every sample of the scan inside a coarse node's region lies within
// the node's error of its triangles (surface_checks.h: the region). Tolerance 10%: the stated
// error is itself sampled (removed vertices and centroids of the cell against its
// simplification), so a scan point between those samples may lie a little farther; measured
// worst 1.050 on igea (0.97-0.99 on the generated relief and height field, asserted at 5%).
TEST(Igea, FullResolutionLiesWithinTheErrorOfSampledCoarseNodes) {
  const IgeaModel& m = igea();
  ASSERT_FALSE(m.dag.nodes.empty());
  std::vector<std::uint32_t> ids;
  for (const PatchNode& n : m.dag.nodes)
    if (n.level > 0 && n.id % 2 == 0) ids.push_back(n.id);
  auto bound = testing::reverseErrorBound(m.dag, m.mesh, ids);
  EXPECT_GE(bound.nodes, 4u);
  EXPECT_GT(bound.samples, 100000u);
  EXPECT_LE(bound.worst_ratio, 1.10) << "excess " << bound.worst_excess;
  std::printf("igea: %zu nodes, %zu samples, worst distance / error %.3f\n", bound.nodes, bound.samples,
              bound.worst_ratio);
}

}  // namespace
}  // namespace patina::bake
