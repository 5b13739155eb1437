#include "hierarchy/patch_encoder.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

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

// The vertex element of a PLY file as Google's draco_decoder writes it (ascii or binary little
// endian; scalar properties only before the faces): each property's values, by name.
struct PlyVertices {
  std::string header;
  std::size_t count = 0;
  std::map<std::string, std::vector<double>> values;
  std::map<std::string, std::string> types;
};

PlyVertices readPlyVertices(const std::filesystem::path& file) {
  PlyVertices out;
  std::ifstream in(file, std::ios::binary);
  std::string line, format;
  std::vector<std::pair<std::string, std::string>> properties;  // (type, name) of the vertex element
  bool in_vertex = false;
  while (std::getline(in, line) && line != "end_header") {
    out.header += line + "\n";
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (word == "format") words >> format;
    if (word == "element") {
      std::string name;
      words >> name;
      in_vertex = name == "vertex";
      if (in_vertex) words >> out.count;
    }
    if (word == "property" && in_vertex) {
      std::string type, name;
      words >> type >> name;
      properties.emplace_back(type, name);
      out.types[name] = type;
    }
  }
  const std::map<std::string, int> sizes = {{"char", 1},  {"uchar", 1},  {"short", 2},   {"ushort", 2},
                                            {"int", 4},   {"uint", 4},   {"float", 4},   {"double", 8},
                                            {"int8", 1},  {"uint8", 1},  {"int16", 2},   {"uint16", 2},
                                            {"int32", 4}, {"uint32", 4}, {"float32", 4}, {"float64", 8}};
  for (std::size_t v = 0; v < out.count; ++v) {
    for (const auto& [type, name] : properties) {
      double value = 0;
      if (format == "ascii") {
        in >> value;
      } else {
        EXPECT_EQ(format, "binary_little_endian");
        char b[8] = {};
        in.read(b, sizes.at(type));
        if (type == "float" || type == "float32") {
          float f;
          std::memcpy(&f, b, 4);
          value = f;
        } else if (type == "double" || type == "float64") {
          std::memcpy(&value, b, 8);
        } else if (type == "uchar" || type == "uint8") {
          value = static_cast<unsigned char>(b[0]);
        } else {
          ADD_FAILURE() << "vertex property " << name << " of type " << type << " not read by this test";
        }
      }
      out.values[name].push_back(value);
    }
  }
  EXPECT_TRUE(in) << "PLY ends inside its vertices";
  return out;
}

// Issue 17 item 6: a baked `color` (encoding normalized) is a normalised Draco COLOR attribute, as
// the index declares, so Google's draco_decoder keeps it: the PLY it writes of a chunk has the
// colour properties, and every vertex carries the colour that was baked for it.
TEST(EncodePatchDag, BakedColourIsANormalisedDracoColourThatDracoDecoderKeeps) {
  Mesh mesh = testing::makeHeightField(40, 30, 1.0);
  auto dag = buildPatchDag(mesh, smallCells());
  ASSERT_TRUE(dag.isOk());
  // A colour per input vertex (RGB + coverage, each channel its own function of the vertex), and
  // the vertex's id beside it to know which colour each decoded point should have.
  auto colourOf = [](std::uint32_t source) {
    return std::array<std::uint8_t, 4>{static_cast<std::uint8_t>(source & 0xff), static_cast<std::uint8_t>(source >> 8),
                                       static_cast<std::uint8_t>((source * 37u) & 0xff),
                                       static_cast<std::uint8_t>(1 + source % 254)};
  };
  forEachNode(*dag, [&](PatchNode& node) {
    VertexAttribute a{"color", AttributeType::kUint8, 4, {}, {{"encoding", "srgb8+coverage"}, {"normalized", true}}};
    VertexAttribute id{"sourceId", AttributeType::kUint16, 2, {}, {{"scale", 1}}};
    a.data.resize(node.vertexCount() * 4);
    id.data.resize(node.vertexCount() * 4);
    for (std::size_t i = 0; i < node.vertexCount(); ++i) {
      const std::uint32_t source = node.source_vertices[i];
      const auto rgba = colourOf(source);
      std::memcpy(a.data.data() + 4 * i, rgba.data(), 4);
      const std::uint16_t v[2] = {static_cast<std::uint16_t>(source & 0xffff),
                                  static_cast<std::uint16_t>(source >> 16)};
      std::memcpy(id.data.data() + 4 * i, v, 4);
    }
    node.attributes.push_back(std::move(a));
    node.attributes.push_back(std::move(id));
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
  const draco::PointAttribute* ids = decoded.mesh->GetAttributeByUniqueId(draco_id + 1);
  ASSERT_NE(ids, nullptr);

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
  const PlyVertices ply = readPlyVertices(dir / "p.ply");
  std::filesystem::remove_all(dir);
  for (const char* channel : {"red", "green", "blue", "alpha"}) {
    ASSERT_EQ(ply.types.count(channel), 1u) << channel << " missing from\n" << ply.header;
    EXPECT_EQ(ply.types.at(channel), "uchar") << channel;
  }
  // draco_decoder writes one PLY vertex per decoded point, in order: the same positions, and each
  // the colour of the input vertex it came from.
  ASSERT_EQ(ply.count, decoded.mesh->num_points()) << ply.header;
  ASSERT_EQ(ply.values.count("x"), 1u) << ply.header;
  for (draco::PointIndex p(0); p < decoded.mesh->num_points(); ++p) {
    const std::size_t i = p.value();
    std::uint16_t v[2];
    ids->GetMappedValue(p, v);
    const auto expected = colourOf(v[0] | (static_cast<std::uint32_t>(v[1]) << 16));
    ASSERT_EQ(ply.values.at("x")[i], decoded.positions[i][0]) << "vertex " << i;
    ASSERT_EQ(ply.values.at("y")[i], decoded.positions[i][1]) << "vertex " << i;
    ASSERT_EQ(ply.values.at("z")[i], decoded.positions[i][2]) << "vertex " << i;
    ASSERT_EQ(ply.values.at("red")[i], expected[0]) << "vertex " << i;
    ASSERT_EQ(ply.values.at("green")[i], expected[1]) << "vertex " << i;
    ASSERT_EQ(ply.values.at("blue")[i], expected[2]) << "vertex " << i;
    ASSERT_EQ(ply.values.at("alpha")[i], expected[3]) << "vertex " << i;
  }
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
