// Exports (issue 16): cutAtError against the client's rule on a small DAG with a shared child,
// the export job inputs, the GLB writer's frame and attributes read back with Draco, and the GLB
// and 3D Tiles exports of a model baked by the real pipeline.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>
#include <nlohmann/json.hpp>

#include "export/cut_mesh.h"
#include "export/glb_export.h"
#include "export/glb_writer.h"
#include "export/tileset_writer.h"
#include "generate/generate.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Root 0 (error 4) over 1 and 2 (error 2), which share the finest node 3 (error 0).
protocol::ModelIndex diamond() {
  protocol::ModelIndex index;
  auto node = [](std::uint32_t id, double error, std::vector<std::uint32_t> children,
                 std::vector<protocol::IndexPatch> patches) {
    protocol::IndexNode n;
    n.id = id;
    n.error = error;
    n.children = std::move(children);
    n.patches = std::move(patches);
    for (const auto& p : n.patches) n.triangles += p.triangles;
    return n;
  };
  index.nodes.push_back(node(0, 4, {1, 2}, {{1, 10, 0, 0}, {2, 10, 0, 0}}));
  index.nodes.push_back(node(1, 2, {3}, {{3, 5, 0, 0}}));
  index.nodes.push_back(node(2, 2, {3}, {{3, 5, 0, 0}}));
  index.nodes.push_back(node(3, 0, {}, {{std::nullopt, 20, 0, 0}}));
  index.roots = {0};
  return index;
}

TEST(CutAtError, refinesWhereTheParentsErrorExceedsTheRequest) {
  const protocol::ModelIndex index = diamond();
  const protocol::ModelCut coarse = protocol::cutAtError(index, 5);
  EXPECT_EQ(coarse.triangles, 20u);
  EXPECT_EQ(coarse.error, 4);
  ASSERT_EQ(coarse.patches.size(), 2u);
  EXPECT_EQ(coarse.patches[0].node, 0u);

  const protocol::ModelCut middle = protocol::cutAtError(index, 3);
  EXPECT_EQ(middle.triangles, 10u);  // nodes 1 and 2 draw their patches onto 3
  EXPECT_EQ(middle.error, 2);
  EXPECT_FALSE(middle.selected[3]);

  const protocol::ModelCut finest = protocol::cutAtError(index, 0);
  EXPECT_EQ(finest.triangles, 20u);
  EXPECT_EQ(finest.error, 0);
  ASSERT_EQ(finest.patches.size(), 1u);
  EXPECT_EQ(finest.patches[0].node, 3u);
}

TEST(CutAtError, canonicalErrorNamesTheSameCut) {
  const protocol::ModelIndex index = diamond();
  EXPECT_EQ(protocol::canonicalCutError(index, 3.5), 2);
  EXPECT_EQ(protocol::canonicalCutError(index, 1), 0);
  EXPECT_EQ(protocol::canonicalCutError(index, 100), 4);
  for (double e : {0.0, 1.0, 2.0, 3.9, 4.0, 7.0}) {
    EXPECT_EQ(protocol::cutAtError(index, e).triangles,
              protocol::cutAtError(index, protocol::canonicalCutError(index, e)).triangles)
        << e;
  }
  EXPECT_EQ(protocol::shortestDecimal(0.1), "0.1");
  EXPECT_EQ(protocol::shortestDecimal(0), "0");
}

TEST(ExportJobInputs, roundTripsAndRefusesOtherFiles) {
  protocol::ExportJobInputs inputs;
  inputs.error = 0.25;
  inputs.model = 3;
  inputs.version = 2;
  inputs.file = "models/3/2";
  auto back = protocol::ExportJobInputs::parse(inputs.toJson().dump());
  ASSERT_TRUE(back.isOk()) << back.status().message();
  EXPECT_EQ(back->toJson(), inputs.toJson());
  EXPECT_EQ(back->key(), "exports/3/2/glb/cut-0.25.glb");
  EXPECT_TRUE(protocol::ExportJobInputs::isExportJob(inputs.toJson().dump()));
  inputs.format = protocol::ExportFormat::kTiles;
  EXPECT_EQ(inputs.key(), "exports/3/2/tiles/tileset.json");

  auto other = protocol::ExportJobInputs::parse(
      R"({"export":{"format":"glb","error":1},"version":{"model":3,"version":2,"file":"models/4/../3/2"}})");
  EXPECT_EQ(other.status().message(),
            "inputs.version.file: must be a path under models/3/ without . or .. segments, got \"models/4/../3/2\"");
  auto format = protocol::ExportJobInputs::parse(
      R"({"export":{"format":"obj"},"version":{"model":3,"version":2,"file":"models/3/2"}})");
  EXPECT_EQ(format.status().message(), "inputs.export.format: must be one of glb, 3dtiles, got \"obj\"");
  auto negative = protocol::ExportJobInputs::parse(
      R"({"export":{"format":"glb","error":-1},"version":{"model":3,"version":2,"file":"models/3/2"}})");
  EXPECT_EQ(negative.status().message(), "inputs.export.error: must be a number >= 0, got -1");
}

struct Glb {
  json gltf;
  std::string bin;
};

Glb readGlb(const std::string& bytes) {
  Glb out;
  EXPECT_EQ(bytes.substr(0, 4), "glTF");
  std::uint32_t header[3], json_length = 0, bin_length = 0;
  std::memcpy(header, bytes.data(), 12);
  EXPECT_EQ(header[1], 2u);
  EXPECT_EQ(header[2], bytes.size());
  std::memcpy(&json_length, bytes.data() + 12, 4);
  EXPECT_EQ(bytes.substr(16, 4), "JSON");
  out.gltf = json::parse(bytes.substr(20, json_length));
  std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
  EXPECT_EQ(bytes.substr(24 + json_length, 4), std::string("BIN\0", 4));
  out.bin = bytes.substr(28 + json_length, bin_length);
  EXPECT_EQ(json_length % 4, 0u);
  EXPECT_EQ(bin_length % 4, 0u);
  return out;
}

TEST(Glb, writesMetresTheOriginAndTheBakedAttributes) {
  protocol::ModelIndex index;
  index.units = "cm";
  index.origin = {100, 200, 300};
  index.grid = {16, {0, 0, 0}, 10, 10.0 / 65535};
  index.extensions["up"] = {{"vector", {0, 0, 1}}, {"source", "scene"}};
  auto frame = exportFrame(index);
  ASSERT_TRUE(frame.isOk());
  EXPECT_DOUBLE_EQ(frame->metres_per_unit, 0.01);
  // +z up turns to +Y: a quarter turn about -X; the origin (1, 2, 3) m goes to (1, 3, -2).
  EXPECT_NEAR(frame->rotation[0], -std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(frame->rotation[3], std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(frame->translation[0], 1, 1e-12);
  EXPECT_NEAR(frame->translation[1], 3, 1e-12);
  EXPECT_NEAR(frame->translation[2], -2, 1e-12);

  CutMesh mesh;
  mesh.positions = {{0, 0, 0}, {10, 0, 0}, {10, 10, 0}, {0, 10, 5}};
  mesh.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  mesh.colors = {{255, 0, 0, 3}, {0, 255, 0, 255}, {0, 0, 255, 1}, {7, 7, 7, 0}};
  mesh.ao = {1.0f, 0.5f, 0.0f, 0.25f};
  mesh.sh_components = 4;
  mesh.sh = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  mesh.deviation = {0.5f, -1.0f, NAN, 0.0f};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  auto glb = encodeGlb(mesh, *frame, {{"patina", {{"units", "cm"}}}});
  ASSERT_TRUE(glb.isOk()) << glb.status().message();
  EXPECT_EQ(glb->triangles, 2u);
  const Glb file = readGlb(glb->bytes);
  EXPECT_EQ(file.gltf["asset"]["version"], "2.0");
  EXPECT_EQ(file.gltf["asset"]["extras"]["patina"]["units"], "cm");
  EXPECT_EQ(file.gltf["extensionsRequired"], json::array({"KHR_draco_mesh_compression"}));
  const json& primitive = file.gltf["meshes"][0]["primitives"][0];
  const json& ids = primitive["extensions"]["KHR_draco_mesh_compression"]["attributes"];
  for (const char* name : {"POSITION", "NORMAL", "COLOR_0", "_COVERAGE", "_AO", "_SH0", "_SH3", "_DEVIATION"})
    EXPECT_TRUE(ids.contains(name)) << name;
  const json& position_accessor = file.gltf["accessors"][primitive["attributes"]["POSITION"].get<int>()];
  EXPECT_NEAR(position_accessor["max"][0].get<double>(), 0.1, 1e-6);
  EXPECT_NEAR(position_accessor["max"][2].get<double>(), 0.05, 1e-6);

  draco::DecoderBuffer buffer;
  buffer.Init(file.bin.data(), glb->bytes.size());
  buffer.Init(file.bin.data(), file.gltf["bufferViews"][0]["byteLength"].get<std::size_t>());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
  ASSERT_TRUE(decoded.ok());
  const draco::Mesh& back = *decoded.value();
  ASSERT_EQ(back.num_faces(), 2u);
  ASSERT_EQ(back.num_points(), 4u);
  auto attribute = [&](const char* name) { return back.GetAttributeByUniqueId(ids[name].get<std::uint32_t>()); };
  // Points keep no order through Draco: find each by its position.
  for (draco::PointIndex i(0); i < back.num_points(); ++i) {
    float p[3];
    attribute("POSITION")->GetMappedValue(i, p);
    int v = -1;
    for (int k = 0; k < 4; ++k)
      if (std::abs(p[0] - mesh.positions[k][0] * 0.01f) < 1e-4 &&
          std::abs(p[1] - mesh.positions[k][1] * 0.01f) < 1e-4 && std::abs(p[2] - mesh.positions[k][2] * 0.01f) < 1e-4)
        v = k;
    ASSERT_GE(v, 0);
    std::uint16_t rgb[3];
    attribute("COLOR_0")->ConvertValue<std::uint16_t, 3>(attribute("COLOR_0")->mapped_index(i), rgb);
    const auto linear = [](int c) {
      const double s = c / 255.0;
      return std::lround((s <= 0.04045 ? s / 12.92 : std::pow((s + 0.055) / 1.055, 2.4)) * 65535);
    };
    if (mesh.colors[v][3] == 0) {
      EXPECT_EQ(rgb[0], 14004);  // "no data": neutral grey, not the zeros stored
    } else {
      for (int c = 0; c < 3; ++c) EXPECT_EQ(rgb[c], linear(mesh.colors[v][c])) << v;
    }
    std::uint8_t coverage = 0;
    attribute("_COVERAGE")->ConvertValue<std::uint8_t, 1>(attribute("_COVERAGE")->mapped_index(i), &coverage);
    EXPECT_EQ(coverage, mesh.colors[v][3]);
    std::uint16_t ao = 0;
    attribute("_AO")->ConvertValue<std::uint16_t, 1>(attribute("_AO")->mapped_index(i), &ao);
    EXPECT_NEAR(ao / 65535.0, mesh.ao[v], 1e-5);
    float sh3 = 0, deviation = 0;
    attribute("_SH3")->ConvertValue<float, 1>(attribute("_SH3")->mapped_index(i), &sh3);
    EXPECT_EQ(sh3, mesh.sh[v * 4 + 3]);
    attribute("_DEVIATION")->ConvertValue<float, 1>(attribute("_DEVIATION")->mapped_index(i), &deviation);
    if (std::isnan(mesh.deviation[v])) {
      EXPECT_TRUE(std::isnan(deviation));
    } else {
      EXPECT_FLOAT_EQ(deviation, mesh.deviation[v] * 0.01f);  // metres
    }
  }
}

TEST(Tiles, eastNorthUpToEcefAtTheEquatorAndThePole) {
  const auto m = eastNorthUpToEcef(0, 0);
  // Columns: east, north, up, position.
  EXPECT_NEAR(m[1], 1, 1e-12);          // east = +Y
  EXPECT_NEAR(m[6], 1, 1e-12);          // north = +Z
  EXPECT_NEAR(m[8], 1, 1e-12);          // up = +X
  EXPECT_NEAR(m[12], 6378137.0, 1e-6);  // on the equator at the semi-major axis
  const auto pole = eastNorthUpToEcef(90, 0);
  EXPECT_NEAR(pole[10], 1, 1e-12);           // up = +Z
  EXPECT_NEAR(pole[14], 6356752.314, 1e-3);  // the semi-minor axis
}

class ExportOfABake : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("patina-export-test-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    GenerateOptions options;
    options.kind = "relief";
    options.triangles = 60000;
    options.origin = {1000.0, 2000.0, 30.0};  // a UTM-like offset: the origin goes to the root transform
    auto mesh = generateMesh(options);
    ASSERT_TRUE(mesh.isOk());
    ASSERT_TRUE(writePly(*mesh, *dir_ / "relief.ply").isOk());
    BakeInputs in;
    in.mesh = *dir_ / "relief.ply";
    in.out = *dir_ / "relief";
    auto scene =
        protocol::parseScene(R"({"kind":"site","units":"m","up":"+z","effects":{"ambientOcclusion":{"rays":4},)"
                             R"("sun":{"latitude":43.7,"longitude":10.4,"steps":4,"northAzimuthDeg":90}}})");
    ASSERT_TRUE(scene.isOk()) << scene.status().message();
    in.scene = *scene;
    auto reports = runBake(in, {});
    ASSERT_TRUE(reports.isOk()) << reports.status().message();
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static protocol::ModelIndex index() {
    auto file = catalog::ModelFile::open(*dir_ / "relief");
    EXPECT_TRUE(file.isOk());
    auto parsed = protocol::ModelIndex::parse((*file)->indexJson());
    EXPECT_TRUE(parsed.isOk());
    return *parsed;
  }
  static fs::path* dir_;
};
fs::path* ExportOfABake::dir_ = nullptr;

TEST_F(ExportOfABake, glbOfEachCutHasItsTriangles) {
  const protocol::ModelIndex idx = index();
  ASSERT_GT(idx.nodes.size(), 1u);
  for (const protocol::IndexNode& node : idx.nodes) {
    const double e = node.error;
    auto exported = exportCutGlb(*dir_ / "relief", e, {{"model", 1}});
    ASSERT_TRUE(exported.isOk()) << exported.status().message();
    EXPECT_EQ(exported->glb.triangles, protocol::cutAtError(idx, e).triangles) << e;
    const Glb file = readGlb(exported->glb.bytes);
    EXPECT_EQ(file.gltf["asset"]["extras"]["patina"]["cut"]["triangles"], exported->glb.triangles);
    EXPECT_EQ(file.gltf["asset"]["extras"]["patina"]["model"], 1);
  }
  auto finest = exportCutGlb(*dir_ / "relief", 0, {});
  ASSERT_TRUE(finest.isOk());
  EXPECT_EQ(finest->glb.triangles, idx.finestTriangles());
  // Merged patch borders: far fewer vertices than three per triangle.
  EXPECT_LT(finest->glb.vertices, finest->glb.triangles);
  EXPECT_EQ(exportCutGlb(*dir_ / "relief", -1, {}).status().message(),
            "error: must be a finite number >= 0 (model units)");
}

TEST_F(ExportOfABake, tilesetHasATilePerNodeAndTheSiteTransform) {
  const protocol::ModelIndex idx = index();
  auto written = writeTileset(*dir_ / "relief", *dir_ / "tiles", {});
  ASSERT_TRUE(written.isOk()) << written.status().message();
  EXPECT_TRUE(written->georeferenced);
  EXPECT_EQ(written->contents, idx.nodes.size());
  std::ifstream in(*dir_ / "tiles" / "tileset.json");
  std::stringstream text;
  text << in.rdbuf();
  const json tileset = json::parse(text.str());
  EXPECT_EQ(tileset["asset"]["version"], "1.1");
  std::size_t tiles = 0;
  std::function<void(const json&, double)> walk = [&](const json& tile, double parent_error) {
    ++tiles;
    EXPECT_EQ(tile["refine"], "REPLACE");
    EXPECT_LE(tile["geometricError"].get<double>(), parent_error);
    if (tile.contains("content")) EXPECT_TRUE(fs::exists(*dir_ / "tiles" / tile["content"]["uri"].get<std::string>()));
    for (const json& c : tile.value("children", json::array())) walk(c, tile["geometricError"].get<double>());
  };
  walk(tileset["root"], tileset["geometricError"].get<double>());
  EXPECT_EQ(tiles, written->tiles);
  EXPECT_EQ(tiles, idx.nodes.size() + (idx.roots.size() > 1 ? 1 : 0));
  // The root transform: east-north-up at the site, the model's +y (north azimuth 90: +x is north)
  // pointing west. Its columns: the model's x, y, z in ECEF.
  const json& t = tileset["root"]["transform"];
  const auto enu = eastNorthUpToEcef(43.7, 10.4);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(t[0 + k].get<double>(), enu[4 + k], 1e-9);   // model +x = north
    EXPECT_NEAR(t[4 + k].get<double>(), -enu[0 + k], 1e-9);  // model +y = west
    EXPECT_NEAR(t[8 + k].get<double>(), enu[8 + k], 1e-9);   // model +z = up
  }
  // The box's horizontal centre at model z = 0 lies at the site's point: relative to the origin
  // (what the tiles' positions are), (centre x, centre y, -origin z).
  const double c[3] = {(idx.bounds_min[0] + idx.bounds_max[0]) / 2, (idx.bounds_min[1] + idx.bounds_max[1]) / 2,
                       -idx.origin[2]};
  for (int k = 0; k < 3; ++k) {
    const double at = t[0 + k].get<double>() * c[0] + t[4 + k].get<double>() * c[1] + t[8 + k].get<double>() * c[2] +
                      t[12 + k].get<double>();
    EXPECT_NEAR(at, enu[12 + k], 1e-6) << k;
  }
}

}  // namespace
}  // namespace patina::bake
