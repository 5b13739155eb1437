// Hard cases of the patch DAG (issue 3): every one must build, keep its limits, and give
// crack-free decoded cuts (odd-use edges == the input's boundary edges).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "../unit/hierarchy/dag_checks.h"
#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "hierarchy/patch_encoder.h"
#include "ingest/ingest.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

struct Built {
  PatchDag dag;
  EncodedModel model;
};

Built buildAndEncode(const Mesh& mesh, HierarchyOptions options = {}, const PatchEncoding& encoding = {}) {
  Built b;
  options.threads = 2;
  auto dag = buildPatchDag(mesh, options);
  EXPECT_TRUE(dag.isOk()) << dag.status().message();
  if (!dag.isOk()) return b;
  b.dag = std::move(dag).value();
  auto model = encodePatchDag(b.dag, encoding, "mm");
  EXPECT_TRUE(model.isOk()) << model.status().message();
  if (model.isOk()) b.model = std::move(model).value();
  return b;
}

// Limits, finest = input, and crack-freeness of finest, coarsest and random decoded cuts.
void expectSoundModel(const Mesh& mesh, const Built& b, int random_cuts = 4) {
  ASSERT_FALSE(b.dag.nodes.empty());
  for (const PatchNode& n : b.dag.nodes) {
    EXPECT_LE(n.vertexCount(), 65535u);
    EXPECT_LE(n.triangleCount(), 32768u);
  }
  std::map<testing::GridKey, std::uint32_t> weld;
  const auto input = testing::weldedInput(mesh, b.model.index["grid"], weld);
  const auto input_boundary = testing::boundaryEdges(input);
  std::vector<std::vector<bool>> cuts = {testing::finestCut(b.dag), testing::coarsestCut(b.dag)};
  for (int seed = 1; seed <= random_cuts; ++seed)
    cuts.push_back(testing::randomCut(b.dag, static_cast<std::uint32_t>(seed), 0.8 * seed / random_cuts));
  for (std::size_t c = 0; c < cuts.size(); ++c) {
    ASSERT_TRUE(validateCut(b.dag, cuts[c]).isOk());
    auto cut = testing::decodeCut(b.model.index, b.model.chunks, cuts[c], weld);
    EXPECT_EQ(testing::oddEdges(cut.triangles), input_boundary) << "cut " << c;
    if (c == 0) EXPECT_EQ(cut.triangles.size(), input.size());
  }
}

// A 20 m x 20 m scanned surface at UTM-like coordinates (metres): positions survive ingest
// (double PLY -> float relative to the origin) and the 16-bit global grid within 0.5 mm.
TEST(HierarchyHardCases, UtmOffsetKeepsSubMillimetrePositions) {
  const fs::path dir = fs::temp_directory_path() / ("patina_hier_utm_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const int n = 150;
  const Vec3d world0{512345.678, 4212345.321, 312.25};
  std::vector<Vec3d> world;
  Mesh mesh;
  mesh.origin = world0;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) {
      Vec3d w{world0[0] + 20.0 * x / n, world0[1] + 20.0 * y / n,
              world0[2] + 0.4 * std::sin(x * 0.3) * std::cos(y * 0.2)};
      world.push_back(w);
      mesh.positions.push_back({float(w[0] - world0[0]), float(w[1] - world0[1]), float(w[2] - world0[2])});
    }
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      auto id = [&](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
      mesh.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      mesh.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  // The file carries world coordinates in double; ingest chooses its own origin.
  ASSERT_TRUE(writePly(mesh, dir / "utm.ply").isOk());
  auto ingested = ingestMesh(dir / "utm.ply");
  fs::remove_all(dir);
  ASSERT_TRUE(ingested.isOk()) << ingested.status().message();
  const Mesh& in = ingested->mesh;
  ASSERT_EQ(in.vertexCount(), world.size());
  Built b = buildAndEncode(in);
  expectSoundModel(in, b, 2);
  // Decode the finest level; each decoded point names its input vertex through its grid cell.
  std::map<testing::GridKey, std::uint32_t> vertex_of_cell;
  const PositionGrid grid = positionGridFor(b.dag, 16);
  for (std::uint32_t i = 0; i < in.vertexCount(); ++i) vertex_of_cell[quantizePosition(grid, in.positions[i])] = i;
  const auto& origin = b.model.index["origin"];
  double worst = 0;
  for (const auto& node : b.model.index["nodes"]) {
    if (node["level"] != 0) continue;
    for (const auto& p : node["patches"]) {
      auto decoded = testing::decodePatch(
          b.model.chunks[node["id"].get<std::size_t>()].data() + p["offset"].get<std::size_t>(), p["size"]);
      ASSERT_TRUE(decoded.mesh);
      for (const auto& q : decoded.positions) {
        const auto key = testing::gridKey(b.model.index["grid"], q);
        auto it = vertex_of_cell.find(key);
        ASSERT_NE(it, vertex_of_cell.end())
            << key[0] << " " << key[1] << " " << key[2] << " from " << q[0] << " " << q[1] << " " << q[2];
        for (int k = 0; k < 3; ++k)
          worst = std::max(worst, std::abs(origin[k].get<double>() + static_cast<double>(q[k]) - world[it->second][k]));
      }
    }
  }
  EXPECT_LT(worst, 0.0005) << "metres";
  EXPECT_GT(worst, 0.0);  // quantization is real
}

// Zero thickness: every quadric error is 0, so meshoptimizer 0.18 collapses freely and, left
// alone, folds coplanar triangles over each other (its flip test lets degenerate triangles
// through). The build rejects folds (hierarchy.cpp simplifyCell), so every simplified node covers
// exactly its region of the plane: no folded triangle, every stated error 0 (no in-plane
// displacement), and every cut crack-free.
TEST(HierarchyHardCases, FlatMeshBuildsCrackFreeWithoutFoldsOrError) {
  Mesh mesh = testing::makeHeightField(200, 120, 0.0);
  HierarchyOptions o;
  o.max_cell_triangles = 4000;
  o.root_triangles = 1000;
  Built b = buildAndEncode(mesh, o);
  expectSoundModel(mesh, b);
  ASSERT_EQ(b.dag.roots.size(), 1u);
  std::size_t coarse = 0;
  for (const PatchNode& n : b.dag.nodes) {
    EXPECT_LE(n.error, 1e-6) << "node " << n.id << " level " << n.level;
    for (const Vec3f& p : n.positions) EXPECT_EQ(p[2], 0.0f);
    if (n.level == 0) continue;
    for (const auto& t : n.triangles) {
      const Vec3f& p0 = n.positions[t[0]];
      const Vec3f& p1 = n.positions[t[1]];
      const Vec3f& p2 = n.positions[t[2]];
      const double z =
          (double(p1[0]) - p0[0]) * (double(p2[1]) - p0[1]) - (double(p1[1]) - p0[1]) * (double(p2[0]) - p0[0]);
      EXPECT_GE(z, 0.0) << "folded triangle in node " << n.id;
      ++coarse;
    }
  }
  EXPECT_GT(coarse, 20000u);
  EXPECT_LE(b.dag.nodes[0].triangleCount(), 1000u);
}

// 3,000 closed tetrahedra and 3,000 open two-triangle squares, all disconnected: the squares'
// vertices are all on a border (locked), so simplification stalls; the model keeps one root per
// remaining node instead of duplicating triangles level after level.
TEST(HierarchyHardCases, ThousandsOfTinyComponents) {
  Mesh mesh;
  for (int i = 0; i < 6000; ++i) {
    const int column = i % 80, row = i / 80;
    const float x = float(column) * 3.0f, y = float(row) * 3.0f;
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    if (i % 2 == 0) {
      mesh.positions.insert(mesh.positions.end(), {{x, y, 0}, {x + 1, y, 0}, {x, y + 1, 0}, {x, y, 1}});
      mesh.triangles.insert(mesh.triangles.end(), {{base, base + 2, base + 1},
                                                   {base, base + 1, base + 3},
                                                   {base + 1, base + 2, base + 3},
                                                   {base, base + 3, base + 2}});
    } else {
      mesh.positions.insert(mesh.positions.end(), {{x, y, 0}, {x + 1, y, 0}, {x + 1, y + 1, 0.2f}, {x, y + 1, 0}});
      mesh.triangles.insert(mesh.triangles.end(), {{base, base + 1, base + 2}, {base, base + 2, base + 3}});
    }
  }
  HierarchyOptions o;
  o.max_cell_triangles = 4000;
  o.root_triangles = 1000;
  Built b = buildAndEncode(mesh, o);
  expectSoundModel(mesh, b);
  EXPECT_LT(b.dag.stats.stored_triangles, 3 * mesh.triangleCount());
}

TEST(HierarchyHardCases, MeshSmallerThanOneCellIsOneRootLeaf) {
  Mesh mesh = testing::makeHeightField(10, 5);  // 100 triangles
  Built b = buildAndEncode(mesh);
  ASSERT_EQ(b.dag.nodes.size(), 1u);
  EXPECT_EQ(b.dag.roots, std::vector<std::uint32_t>{0});
  ASSERT_EQ(b.dag.nodes[0].patches.size(), 1u);
  EXPECT_EQ(b.dag.nodes[0].patches[0].child, kSinkNode);
  EXPECT_EQ(b.dag.nodes[0].error, 0.0);
  expectSoundModel(mesh, b, 0);
}

// 21,845 disjoint triangles have exactly 65,535 vertices: one cell at the 16-bit limit. One
// triangle more (65,538 vertices) must split the cell.
Mesh disjointTriangles(int count) {
  Mesh mesh;
  for (int i = 0; i < count; ++i) {
    const int column = i % 200, row = i / 200;
    const float x = float(column), y = float(row);
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    mesh.positions.insert(mesh.positions.end(), {{x, y, 0}, {x + 0.5f, y, 0.1f}, {x, y + 0.5f, 0.2f}});
    mesh.triangles.push_back({base, base + 1, base + 2});
  }
  return mesh;
}

TEST(HierarchyHardCases, CellAtThe65535VertexLimit) {
  Mesh mesh = disjointTriangles(21845);
  ASSERT_EQ(mesh.vertexCount(), 65535u);
  Built b = buildAndEncode(mesh);
  ASSERT_EQ(b.dag.nodes.size(), 1u);
  EXPECT_EQ(b.dag.nodes[0].vertexCount(), 65535u);
  expectSoundModel(mesh, b, 0);

  Mesh over = disjointTriangles(21846);
  Built c = buildAndEncode(over);
  EXPECT_GE(c.dag.nodes.size(), 2u);
  expectSoundModel(over, c, 0);
}

// A generated 1M-triangle scan-like relief: the full-size crack check of the issue.
TEST(HierarchyHardCases, Generated1MTriangleReliefIsCrackFree) {
  auto mesh = generateMesh({"relief", 1000000, 7});
  ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
  Built b = buildAndEncode(*mesh);
  ASSERT_EQ(b.dag.roots.size(), 1u);
  expectSoundModel(*mesh, b, 2);
}

}  // namespace
}  // namespace patina::bake
