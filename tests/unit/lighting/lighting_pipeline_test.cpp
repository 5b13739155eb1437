// The lighting stages inside runBake: a published model carries `ao` and `sh` exactly as the
// index declares them, every patch of every node decodes with finite values in range (no NaN
// anywhere in any chunk), and a scene without the effects ships no such attribute.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <numbers>

#include <draco/compression/decode.h>
#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "lighting/occlusion_transfer.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

class LightingPipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_lighting_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto generated = generateMesh({"relief", 30000, 5});
    ASSERT_TRUE(generated.isOk()) << generated.status().message();
    Mesh mesh = *generated;
    // Hostile but valid input: zero-length normals, sliver triangles, and a coincident copy
    // of part of the surface (the stability rules: finite values in [0,1], no NaN in any chunk).
    mesh.normals = lighting::areaWeightedNormals(mesh);
    for (std::size_t i = 0; i < mesh.normals.size(); i += 97) mesh.normals[i] = {0.0f, 0.0f, 0.0f};
    const std::size_t t = mesh.triangles.size();
    for (std::size_t i = 0; i < t / 10; ++i) mesh.triangles.push_back(mesh.triangles[i]);
    for (std::size_t i = 0; i + 2 < 300; i += 3) {
      const auto a = std::uint32_t(mesh.positions.size());
      const Vec3f p = mesh.positions[i * 11];
      mesh.positions.push_back(p);
      mesh.positions.push_back({p[0] + 1e-3f, p[1], p[2]});
      mesh.positions.push_back({p[0] + 2e-3f, p[1] + 1e-9f, p[2]});
      mesh.normals.push_back({0.0f, 0.0f, 0.0f});
      mesh.normals.push_back({0.0f, 0.0f, 1.0f});
      mesh.normals.push_back({0.0f, 0.0f, 1.0f});
      if (mesh.hasColors()) mesh.colors.insert(mesh.colors.end(), 3, Rgba8{200, 200, 200, 255});
      mesh.triangles.push_back({a, a + 1, a + 2});
    }
    ASSERT_TRUE(writePly(mesh, dir_ / "relief.ply").isOk());
  }
  void TearDown() override { fs::remove_all(dir_); }

  BakeInputs inputs(const char* scene_json) {
    BakeInputs in;
    in.mesh = dir_ / "relief.ply";
    in.out = dir_ / "model.sqlite";
    auto scene = protocol::parseScene(scene_json);
    EXPECT_TRUE(scene.isOk()) << scene.status().message();
    in.scene = *scene;
    return in;
  }

  fs::path dir_;
};

const nlohmann::json* attributeEntry(const nlohmann::json& index, const std::string& name) {
  for (const auto& a : index["attributes"]) {
    if (a["name"] == name) return &a;
  }
  return nullptr;
}

TEST_F(LightingPipelineTest, publishedChunksCarryFiniteAoAndShOnEveryNode) {
  auto reports = runBake(inputs(R"({"version":1,"kind":"object","units":"mm","effects":{
      "ambientOcclusion":{"rays":16},"shOcclusion":{"order":2,"rays":16,"bounces":1}}})"),
                         {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  std::vector<std::string> names;
  for (const StageReport& r : *reports) names.push_back(r.name);
  EXPECT_EQ(names, (std::vector<std::string>{"ingest", "buildHierarchy", "bakeAmbientOcclusion", "bakeShOcclusion",
                                             "encodePatches", "publish"}));
  auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
  ASSERT_TRUE(file.isOk()) << file.status().message();
  const auto index = nlohmann::json::parse((*file)->indexJson());
  const nlohmann::json* ao = attributeEntry(index, "ao");
  const nlohmann::json* sh = attributeEntry(index, "sh");
  ASSERT_NE(ao, nullptr);
  ASSERT_NE(sh, nullptr);
  EXPECT_EQ((*ao)["type"], "uint8");
  EXPECT_EQ((*ao)["components"], 1);
  EXPECT_EQ((*ao)["encoding"], "unorm8");
  EXPECT_DOUBLE_EQ((*ao)["scale"].get<double>(), 1.0 / 255.0);
  EXPECT_EQ((*sh)["type"], "int16");
  EXPECT_EQ((*sh)["components"], 9);
  const double sh_scale = (*sh)["scale"];
  const int ao_id = (*ao)["dracoId"], sh_id = (*sh)["dracoId"];

  std::size_t points = 0, nodes = 0;
  double ao_sum = 0.0;
  for (const auto& node : index["nodes"]) {
    auto chunk = (*file)->chunk(node["id"].get<std::int64_t>());
    ASSERT_TRUE(chunk.isOk()) << chunk.status().message();
    ++nodes;
    for (const auto& patch : node["patches"]) {
      draco::DecoderBuffer buffer;
      buffer.Init(reinterpret_cast<const char*>(chunk->bytes->data()) + patch["offset"].get<std::size_t>(),
                  patch["size"].get<std::size_t>());
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg_string();
      const draco::Mesh& mesh = *decoded.value();
      for (int a = 0; a < mesh.num_attributes(); ++a) {
        const draco::PointAttribute* attribute = mesh.attribute(a);
        const int uid = int(attribute->unique_id());
        for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
          if (attribute->data_type() == draco::DT_FLOAT32) {
            float v[4] = {};
            attribute->GetMappedValue(i, v);
            for (int c = 0; c < attribute->num_components(); ++c) ASSERT_TRUE(std::isfinite(v[c]));
          } else if (uid == ao_id) {
            std::uint8_t q = 0;
            attribute->GetMappedValue(i, &q);
            ao_sum += q / 255.0;
            ++points;
          } else if (uid == sh_id) {
            std::int16_t q[9] = {};
            attribute->GetMappedValue(i, q);
            // Unit sky: E / pi = 2 sqrt(pi) t_0 / pi is in the AO range.
            const double e = 2.0 * std::sqrt(std::numbers::pi) * q[0] * sh_scale / std::numbers::pi;
            ASSERT_GE(e, -1e-3);
            ASSERT_LE(e, 1.0 + 1e-3);
            for (int c = 0; c < 9; ++c) ASSERT_TRUE(std::isfinite(q[c] * sh_scale));
          }
        }
      }
    }
  }
  EXPECT_GT(nodes, 1u);
  ASSERT_GT(points, 0u);
  const double mean = ao_sum / double(points);
  EXPECT_GT(mean, 0.3);  // a relief: mostly open, never all black
  EXPECT_LE(mean, 1.0);
}

TEST_F(LightingPipelineTest, sceneWithoutTheEffectsShipsNoLightingAttributes) {
  auto reports = runBake(inputs(R"({"version":1,"kind":"object","units":"mm","effects":{}})"), {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  for (const StageReport& r : *reports) {
    EXPECT_NE(r.name, "bakeAmbientOcclusion");
    EXPECT_NE(r.name, "bakeShOcclusion");
  }
  auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
  ASSERT_TRUE(file.isOk());
  const auto index = nlohmann::json::parse((*file)->indexJson());
  EXPECT_EQ(attributeEntry(index, "ao"), nullptr);
  EXPECT_EQ(attributeEntry(index, "sh"), nullptr);
}

}  // namespace
}  // namespace patina::bake
