#include "hierarchy/patch_encoder.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "dag_checks.h"

namespace patina::bake {
namespace {

using testing::boundaryEdges;
using testing::GridKey;

HierarchyOptions smallCells() {
  HierarchyOptions o;
  o.max_cell_triangles = 2000;
  o.root_triangles = 500;
  o.threads = 2;
  return o;
}

struct Encoded {
  Mesh mesh;
  PatchDag dag;
  EncodedModel model;
};

Encoded encodeHeightField(int nx, int ny, const PatchEncoding& encoding = {}) {
  Encoded e;
  e.mesh = testing::makeHeightField(nx, ny, 2.0);
  auto dag = buildPatchDag(e.mesh, smallCells());
  EXPECT_TRUE(dag.isOk());
  e.dag = std::move(dag).value();
  auto model = encodePatchDag(e.dag, encoding, "mm");
  EXPECT_TRUE(model.isOk()) << model.status().message();
  e.model = std::move(model).value();
  return e;
}

TEST(EncodePatchDag, IndexDescribesEveryNodeAndPatch) {
  Encoded e = encodeHeightField(80, 50);
  const auto& index = e.model.index;
  EXPECT_EQ(index["format"], "patina-model/1");
  EXPECT_EQ(index["units"], "mm");
  EXPECT_EQ(index["roots"], nlohmann::json::array({0}));
  ASSERT_EQ(index["nodes"].size(), e.dag.nodes.size());
  const auto& attributes = index["attributes"];
  ASSERT_EQ(attributes.size(), 3u);
  EXPECT_EQ(attributes[0]["name"], "position");
  EXPECT_EQ(attributes[1]["name"], "normal");
  EXPECT_EQ(attributes[2]["name"], "color");
  for (const auto& node : index["nodes"]) {
    const std::uint32_t id = node["id"];
    EXPECT_EQ(node["url"], "nodes/" + std::to_string(id));
    EXPECT_EQ(node["bytes"], e.model.chunks[id].size());
    std::size_t end = 0, triangles = 0;
    for (const auto& p : node["patches"]) {
      EXPECT_EQ(p["offset"], end);  // patches are concatenated in order
      end += p["size"].get<std::size_t>();
      triangles += p["triangles"].get<std::size_t>();
    }
    EXPECT_EQ(end, e.model.chunks[id].size());
    EXPECT_EQ(triangles, node["triangles"].get<std::size_t>());
  }
}

TEST(EncodePatchDag, PositionsDecodeOnTheGlobalGridWithinHalfAStep) {
  Encoded e = encodeHeightField(60, 40);
  const double step = e.model.index["grid"]["step"];
  for (const PatchNode& node : e.dag.nodes) {
    std::size_t offset = 0;
    for (const Patch& patch : node.patches) {
      std::size_t size = e.model.index["nodes"][node.id]["patches"][&patch - node.patches.data()]["size"];
      std::string error;
      auto decoded = testing::decodePatch(e.model.chunks[node.id].data() + offset, size, &error);
      ASSERT_TRUE(decoded.mesh) << error;
      ASSERT_EQ(decoded.triangles.size(), patch.triangle_count);
      // Every decoded point is within half a grid step (per axis) of one of the node's vertices.
      for (const auto& p : decoded.positions) {
        double best = 1e30;
        for (const Vec3f& v : node.positions)
          best =
              std::min<double>(best, std::max({std::abs(p[0] - v[0]), std::abs(p[1] - v[1]), std::abs(p[2] - v[2])}));
        ASSERT_LE(best, 0.5 * step * 1.001);
      }
      offset += size;
    }
  }
}

TEST(EncodePatchDag, DecodedCutsAreCrackFree) {
  Encoded e = encodeHeightField(120, 80);
  std::map<GridKey, std::uint32_t> weld;
  const auto input = testing::weldedInput(e.mesh, e.model.index["grid"], weld);
  const auto input_boundary = boundaryEdges(input);
  std::vector<std::vector<bool>> cuts = {testing::finestCut(e.dag), testing::coarsestCut(e.dag)};
  for (std::uint32_t seed = 1; seed <= 6; ++seed) cuts.push_back(testing::randomCut(e.dag, seed, 0.15 * seed));
  for (std::size_t c = 0; c < cuts.size(); ++c) {
    auto cut = testing::decodeCut(e.model.index, e.model.chunks, cuts[c], weld);
    EXPECT_EQ(cut.degenerate, 0u);
    EXPECT_EQ(boundaryEdges(cut.triangles), input_boundary) << "cut " << c;
    EXPECT_EQ(testing::oddEdges(cut.triangles), input_boundary) << "cut " << c;
    if (c == 0) EXPECT_EQ(cut.triangles.size(), e.mesh.triangles.size());
  }
}

TEST(EncodePatchDag, WritesAttachedAttributesLosslessly) {
  Mesh mesh = testing::makeHeightField(60, 40, 1.0);
  auto dag = buildPatchDag(mesh, smallCells());
  ASSERT_TRUE(dag.isOk());
  // A uint16 x2 attribute holding each vertex's input id (low, high 16 bits).
  forEachNode(*dag, [](PatchNode& node) {
    VertexAttribute a{"sourceId", AttributeType::kUint16, 2, {}, {{"scale", 1}}};
    a.data.resize(node.vertexCount() * 4);
    for (std::size_t i = 0; i < node.vertexCount(); ++i) {
      std::uint16_t v[2] = {static_cast<std::uint16_t>(node.source_vertices[i] & 0xffff),
                            static_cast<std::uint16_t>(node.source_vertices[i] >> 16)};
      std::memcpy(a.data.data() + 4 * i, v, 4);
    }
    node.attributes.push_back(std::move(a));
  });
  auto model = encodePatchDag(*dag, {}, "mm");
  ASSERT_TRUE(model.isOk()) << model.status().message();
  const auto& entry = model->index["attributes"][3];
  EXPECT_EQ(entry, nlohmann::json(
                       {{"name", "sourceId"}, {"dracoId", 3}, {"type", "uint16"}, {"components", 2}, {"scale", 1}}));
  const PositionGrid grid = positionGridFor(*dag, 16);
  for (const PatchNode& node : dag->nodes) {
    std::size_t offset = 0;
    for (const auto& p : model->index["nodes"][node.id]["patches"]) {
      auto decoded = testing::decodePatch(model->chunks[node.id].data() + offset, p["size"]);
      ASSERT_TRUE(decoded.mesh);
      const draco::PointAttribute* att = decoded.mesh->GetAttributeByUniqueId(3);
      ASSERT_NE(att, nullptr);
      ASSERT_EQ(att->data_type(), draco::DT_UINT16);
      for (draco::PointIndex i(0); i < decoded.mesh->num_points(); ++i) {
        std::uint16_t v[2];
        att->GetMappedValue(i, v);
        const std::uint32_t source = v[0] | (static_cast<std::uint32_t>(v[1]) << 16);
        ASSERT_LT(source, mesh.positions.size());
        // The decoded position is the quantized position of that very input vertex.
        auto q = quantizePosition(grid, mesh.positions[source]);
        EXPECT_EQ(testing::gridKey(model->index["grid"], decoded.positions[i.value()]), q);
      }
      offset += p["size"].get<std::size_t>();
    }
  }
}

// Issue 17: a baked `color` (encoding normalized) is a normalised Draco COLOR attribute, as the
// index declares, so Google's draco_decoder keeps it in the PLY it writes.
TEST(EncodePatchDag, BakedColourIsANormalisedDracoColourThatDracoDecoderKeeps) {
  Mesh mesh = testing::makeHeightField(40, 30, 1.0);
  auto dag = buildPatchDag(mesh, smallCells());
  ASSERT_TRUE(dag.isOk());
  forEachNode(*dag, [](PatchNode& node) {
    VertexAttribute a{"color", AttributeType::kUint8, 4, {}, {{"encoding", "srgb8+coverage"}, {"normalized", true}}};
    a.data.assign(node.vertexCount() * 4, 200);
    node.attributes.push_back(std::move(a));
  });
  auto model = encodePatchDag(*dag, {}, "mm");
  ASSERT_TRUE(model.isOk()) << model.status().message();
  const auto& entry = model->index["attributes"][2];
  ASSERT_EQ(entry["name"], "color");
  EXPECT_EQ(entry["normalized"], true);
  const int draco_id = entry["dracoId"];
  const auto& patch = model->index["nodes"][0]["patches"][0];
  auto decoded = testing::decodePatch(model->chunks[0].data(), patch["size"]);
  ASSERT_TRUE(decoded.mesh);
  const draco::PointAttribute* att = decoded.mesh->GetAttributeByUniqueId(draco_id);
  ASSERT_NE(att, nullptr);
  EXPECT_EQ(att->attribute_type(), draco::GeometryAttribute::COLOR);
  EXPECT_TRUE(att->normalized());

  ASSERT_EQ(std::system("command -v draco_decoder > /dev/null"), 0) << "draco_decoder (Debian 'draco') is not on PATH";
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("patina_color_draco_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  {
    std::ofstream out(dir / "p.drc", std::ios::binary);
    out.write(reinterpret_cast<const char*>(model->chunks[0].data()), patch["size"].get<std::streamsize>());
  }
  const std::string cmd =
      "draco_decoder -i '" + (dir / "p.drc").string() + "' -o '" + (dir / "p.ply").string() + "' > /dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(dir / "p.ply", std::ios::binary);
  std::string line, header;
  while (std::getline(in, line) && line != "end_header") header += line + "\n";
  std::filesystem::remove_all(dir);
  EXPECT_NE(header.find("property uchar red"), std::string::npos) << header;
  EXPECT_NE(header.find("property uchar alpha"), std::string::npos) << header;
}

TEST(EncodePatchDag, RejectsOutOfRangeOptions) {
  Mesh mesh = testing::makeHeightField(10, 10);
  auto dag = buildPatchDag(mesh);
  ASSERT_TRUE(dag.isOk());
  PatchEncoding bad;
  bad.position_bits = 9;
  EXPECT_EQ(encodePatchDag(*dag, bad, "mm").status().message(),
            "encodePatches: position bits must be in [10, 30], got 9");
  bad = {};
  bad.draco_level = 11;
  EXPECT_EQ(encodePatchDag(*dag, bad, "mm").status().message(),
            "encodePatches: Draco level must be in [0, 10], got 11");
}

TEST(EncodePatchDag, ReportsProgressAndStopsWhenCancelled) {
  Mesh mesh = testing::makeHeightField(80, 50);
  auto dag = buildPatchDag(mesh, smallCells());
  ASSERT_TRUE(dag.isOk());
  PatchEncoding e;
  double last = 0;
  e.on_progress = [&](double f) {
    EXPECT_GE(f, last);
    last = f;
  };
  ASSERT_TRUE(encodePatchDag(*dag, e, "mm").isOk());
  EXPECT_EQ(last, 1.0);
  e.cancelled = [] { return true; };
  auto cancelled = encodePatchDag(*dag, e, "mm");
  ASSERT_FALSE(cancelled.isOk());
  EXPECT_EQ(cancelled.status().message(), "bake cancelled");
}

TEST(EncodePatchDag, RejectsAttributesThatDifferBetweenNodes) {
  Mesh mesh = testing::makeHeightField(60, 40);
  auto dag = buildPatchDag(mesh, smallCells());
  ASSERT_TRUE(dag.isOk());
  ASSERT_GT(dag->nodes.size(), 2u);
  for (PatchNode& node : dag->nodes)
    node.attributes.push_back({"ao", AttributeType::kUint8, 1, std::vector<std::uint8_t>(node.vertexCount(), 255), {}});
  dag->nodes[2].attributes[0].data.pop_back();
  EXPECT_EQ(encodePatchDag(*dag, {}, "mm").status().message(),
            "encodePatches: node 2: attribute \"ao\" has " + std::to_string(dag->nodes[2].vertexCount() - 1) +
                " bytes, expected " + std::to_string(dag->nodes[2].vertexCount()));
  dag->nodes[2].attributes[0].type = AttributeType::kUint16;
  EXPECT_EQ(encodePatchDag(*dag, {}, "mm").status().message(),
            "encodePatches: node 2: attribute \"ao\" differs from node 0's attribute 0 \"ao\"");
}

}  // namespace
}  // namespace patina::bake
