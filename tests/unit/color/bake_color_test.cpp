// The bakeColor stage over a real patch DAG, and through runBake into a published model file.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include <unistd.h>

#include "color/synthetic_photos.h"
#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/camera.h"
#include "pipeline.h"
#include "stages/stages.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

class BakeColorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    relief_ = new color::TexturedMesh(color::makeTexturedRelief(110));
    // One folder per test process: ctest runs each TEST in its own process, possibly in parallel.
    dir_ = new fs::path(fs::path(PATINA_BINARY_DIR) / "test-data" / ("bake_color-" + std::to_string(::getpid())));
    RayScene scene(relief_->mesh);
    auto shots = color::orbitShots(relief_->mesh, 6, 240, 180, {0, 0, 1}, 50, 2.6, -0.03, 0.0, 3);
    auto rig = color::writePhotoSet(*relief_, scene, shots, *dir_ / "photos", 2);
    ASSERT_TRUE(rig.isOk()) << rig.status().toString();
    ASSERT_TRUE(writePly(relief_->mesh, *dir_ / "relief.ply").isOk());
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(*dir_, ec);
    delete relief_;
    delete dir_;
  }

  static BakeInputs inputs(const std::string& scene_json, bool photos) {
    BakeInputs in;
    in.mesh = *dir_ / "relief.ply";
    in.out = *dir_ / "model.sqlite";
    if (photos) {
      in.photos_dir = *dir_ / "photos";
      in.cameras = *dir_ / "photos" / "cameras.json";
    }
    auto scene = protocol::parseScene(scene_json);
    EXPECT_TRUE(scene.isOk()) << scene.status().toString();
    in.scene = *scene;
    return in;
  }

  static color::TexturedMesh* relief_;
  static fs::path* dir_;
};
color::TexturedMesh* BakeColorTest::relief_ = nullptr;
fs::path* BakeColorTest::dir_ = nullptr;

const VertexAttribute* findAttribute(const PatchNode& node, const std::string& name) {
  for (const VertexAttribute& a : node.attributes)
    if (a.name == name) return &a;
  return nullptr;
}

TEST_F(BakeColorTest, everyNodeGetsTheSameColourForTheSameVertex) {
  BakeInputs in = inputs(R"({"effects":{"color":{"masks":["angle","depth","border","focus","stencil"]}}})", true);
  BakeState state;
  state.inputs = &in;
  state.mesh = relief_->mesh;
  HierarchyOptions h;
  h.max_cell_triangles = 4096;  // several levels on this small mesh
  h.root_triangles = 1024;
  auto dag = buildPatchDag(state.mesh, h);
  ASSERT_TRUE(dag.isOk()) << dag.status().toString();
  state.dag = std::move(*dag);
  ASSERT_GT(state.dag.nodes.size(), 3u);
  BakeObserver observer;
  StageContext context("bakeColor", observer);
  const nlohmann::json metrics = bakeColor(state, context);
  EXPECT_EQ(metrics["source"], "photos");
  EXPECT_EQ(metrics["photos"], 6);
  EXPECT_EQ(metrics["images"].size(), 6u);
  EXPECT_GT(metrics["coveredPoints"].get<std::size_t>(), relief_->mesh.vertexCount() * 9 / 10);

  std::map<std::uint32_t, std::array<std::uint8_t, 4>> seen;
  double error = 0;
  std::size_t covered = 0;
  for (const PatchNode& node : state.dag.nodes) {
    const VertexAttribute* a = findAttribute(node, "color");
    ASSERT_NE(a, nullptr) << "node " << node.id;
    ASSERT_EQ(a->type, AttributeType::kUint8);
    ASSERT_EQ(a->components, 4);
    ASSERT_EQ(a->data.size(), node.vertexCount() * 4);
    EXPECT_EQ(a->encoding["encoding"], "srgb8+coverage");
    for (std::size_t v = 0; v < node.vertexCount(); ++v) {
      const std::array<std::uint8_t, 4> c{a->data[v * 4], a->data[v * 4 + 1], a->data[v * 4 + 2], a->data[v * 4 + 3]};
      auto [it, fresh] = seen.emplace(node.source_vertices[v], c);
      EXPECT_EQ(it->second, c) << "vertex " << node.source_vertices[v] << " differs between nodes";
      if (!fresh || c[3] == 0) {
        if (c[3] == 0)
          EXPECT_EQ((std::array<std::uint8_t, 3>{c[0], c[1], c[2]}), (std::array<std::uint8_t, 3>{0, 0, 0}));
        continue;
      }
      ++covered;
      const color::Rgb mapped{color::srgb8ToLinear(c[0]), color::srgb8ToLinear(c[1]), color::srgb8ToLinear(c[2])};
      error += color::deltaE76(mapped, relief_->truth[node.source_vertices[v]]);
    }
  }
  ASSERT_GT(covered, 0u);
  EXPECT_LT(error / static_cast<double>(covered), 8.0);  // mean ΔE*ab of the stored sRGB8 colours
}

TEST_F(BakeColorTest, withoutPhotosKeepsTheScanColours) {
  BakeInputs in = inputs(R"({"effects":{"color":{}}})", false);
  BakeState state;
  state.inputs = &in;
  state.mesh = relief_->mesh;
  state.mesh.colors.assign(state.mesh.vertexCount(), Rgba8{10, 20, 30, 255});
  auto dag = buildPatchDag(state.mesh);
  ASSERT_TRUE(dag.isOk());
  state.dag = std::move(*dag);
  BakeObserver observer;
  StageContext context("bakeColor", observer);
  const nlohmann::json metrics = bakeColor(state, context);
  EXPECT_EQ(metrics["source"], "scan");
  for (const PatchNode& node : state.dag.nodes) {
    const VertexAttribute* a = findAttribute(node, "color");
    ASSERT_NE(a, nullptr);
    for (std::size_t v = 0; v < node.vertexCount(); ++v) {
      ASSERT_EQ(
          (std::array<std::uint8_t, 4>{a->data[v * 4], a->data[v * 4 + 1], a->data[v * 4 + 2], a->data[v * 4 + 3]}),
          (std::array<std::uint8_t, 4>{10, 20, 30, 255}));
    }
  }
}

// The colour stage run alone on a mesh's hierarchy: its report, or its error (message and code),
// and how many nodes came out with a colour attribute.
struct ColorRun {
  nlohmann::json metrics;
  std::string error;
  protocol::StatusCode code = protocol::StatusCode::kOk;
  std::size_t colored_nodes = 0;
};
ColorRun runColorStage(const BakeInputs& in, const Mesh& mesh) {
  BakeState state;
  state.inputs = &in;
  state.mesh = mesh;
  auto dag = buildPatchDag(state.mesh);
  EXPECT_TRUE(dag.isOk());
  state.dag = std::move(*dag);
  BakeObserver observer;
  StageContext context("bakeColor", observer);
  ColorRun run;
  try {
    run.metrics = bakeColor(state, context);
  } catch (const StageError& e) {
    run.error = e.status().message();
    run.code = e.status().code();
  }
  for (const PatchNode& node : state.dag.nodes)
    if (findAttribute(node, "color") != nullptr) ++run.colored_nodes;
  return run;
}

// Issue 16: with neither photos nor scan colours there is nothing to map, and photos without
// their registration (or the reverse) cannot be mapped: the stage fails naming what is missing
// and attaches nothing, instead of publishing a model whose every vertex is "no data".
TEST_F(BakeColorTest, nothingToMapFailsTheStageNamingTheMissingInput) {
  struct Case {
    bool photos;
    bool cameras;
    const char* message;
  };
  const BakeInputs with_photos = inputs(R"({"effects":{"color":{}}})", true);
  for (const Case& c : {Case{false, false, "nothing to map: the model has no photos and the scan has no colour"},
                        Case{true, false, "the model has photos but no camera registration"},
                        Case{false, true, "the model has a camera registration but no photos"}}) {
    BakeInputs in = inputs(R"({"effects":{"color":{}}})", false);
    if (c.photos) in.photos_dir = with_photos.photos_dir;
    if (c.cameras) in.cameras = with_photos.cameras;
    const ColorRun run = runColorStage(in, relief_->mesh);
    EXPECT_EQ(run.code, protocol::StatusCode::kFailedPrecondition) << c.message << ": " << run.error;
    EXPECT_NE(run.error.find(c.message), std::string::npos) << run.error;
    EXPECT_EQ(run.error.rfind("effects.color: ", 0), 0u) << run.error;
    EXPECT_EQ(run.colored_nodes, 0u);
  }
}

// Issue 17: a registration in the OpenGL convention (y and z flipped) sees nothing of the model:
// the stage fails naming the axis convention instead of publishing an all-"no data" colour.
TEST_F(BakeColorTest, camerasInAnotherAxisConventionFailTheStageNamingIt) {
  std::ifstream in(*dir_ / "photos" / "cameras.json");
  std::stringstream text;
  text << in.rdbuf();
  auto rig = protocol::parsePatinaCameras(text.str());
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  for (protocol::Camera& c : rig->cameras) {
    for (int k = 3; k < 9; ++k) c.rotation[static_cast<std::size_t>(k)] = -c.rotation[static_cast<std::size_t>(k)];
    c.translation[1] = -c.translation[1];
    c.translation[2] = -c.translation[2];
  }
  std::ofstream(*dir_ / "photos" / "flipped.json") << protocol::cameraRigToJson(*rig).dump();
  BakeInputs in_flipped = inputs(R"({"effects":{"color":{}}})", true);
  in_flipped.cameras = *dir_ / "photos" / "flipped.json";
  const ColorRun run = runColorStage(in_flipped, relief_->mesh);
  EXPECT_EQ(run.code, protocol::StatusCode::kFailedPrecondition) << run.error;
  EXPECT_NE(run.error.find("the cameras probably use another axis convention"), std::string::npos) << run.error;
  EXPECT_EQ(run.error.rfind("effects.color: the 6 photos see 0 of ", 0), 0u) << run.error;
  EXPECT_EQ(run.colored_nodes, 0u);
}

TEST_F(BakeColorTest, badCamerasFailTheStageNamingTheCamera) {
  fs::create_directories(*dir_ / "bad");
  std::ofstream(*dir_ / "bad" / "cameras.json")
      << R"({"version":1,"cameras":[{"image":"shot_0.png","width":240,"height":180,"fx":200,"fy":200,"cx":120,"cy":90,)"
         R"("R":[[1,0,0],[0,1,0],[0,0,2]],"t":[0,0,3]}]})";
  BakeInputs in = inputs(R"({"effects":{"color":{}}})", true);
  in.cameras = *dir_ / "bad" / "cameras.json";
  in.out = *dir_ / "bad" / "model.sqlite";
  auto result = runBake(in, {});
  ASSERT_FALSE(result.isOk());
  EXPECT_EQ(result.status().message(),
            "bakeColor: cameras.json: camera 0 (shot_0.png): rotation is not orthonormal (|R R^T - I| = 3)");
  EXPECT_FALSE(fs::exists(in.out));
}

TEST_F(BakeColorTest, staffAdjustmentsScaleExcludeAndCorrectPhotosAndTheReportSaysSo) {
  const ColorRun plain = runColorStage(
      inputs(R"({"effects":{"color":{"masks":["angle","depth","border","stencil","focus"]}}})", true), relief_->mesh);
  ASSERT_TRUE(plain.error.empty()) << plain.error;
  const ColorRun run = runColorStage(
      inputs(
          R"({"effects":{"color":{"masks":["angle","depth","border","stencil","focus"],"images":{"shot_2.png":{"weight":0.25},"shot_4.png":{"excluded":true},)"
          R"("shot_1.png":{"correction":[0.7,0,0,0, 0,0.75,0,0, 0,0,0.9,0, 0,0,0,1]}}}}})",
          true),
      relief_->mesh);
  ASSERT_TRUE(run.error.empty()) << run.error;
  EXPECT_EQ(run.metrics["photos"], 5);
  EXPECT_EQ(run.metrics["excludedPhotos"], 1);
  const nlohmann::json& images = run.metrics["images"];
  ASSERT_EQ(images.size(), 6u) << "excluded photos stay in the report, in camera order";
  for (std::size_t i = 0; i < images.size(); ++i) {
    EXPECT_EQ(images[i]["photo"], "shot_" + std::to_string(i) + ".png");
    EXPECT_EQ(images[i]["image"], images[i]["photo"]);
  }
  // excluded: contributes to no vertex
  EXPECT_EQ(images[4]["excluded"], true);
  EXPECT_EQ(images[4]["points"], 0);
  EXPECT_EQ(images[4]["weightScale"], 0.0);
  EXPECT_EQ(images[4]["flagged"], false);
  EXPECT_GT(plain.metrics["images"][4]["points"].get<int>(), 0);
  // x1/4: the same vertices, a quarter of the weight
  EXPECT_EQ(images[2]["weight"], 0.25);
  EXPECT_EQ(images[2]["weightScale"], 0.25);
  EXPECT_EQ(images[2]["points"], plain.metrics["images"][2]["points"]);
  EXPECT_NEAR(images[2]["maxWeight"].get<double>(), 0.25 * plain.metrics["images"][2]["maxWeight"].get<double>(), 1e-6);
  // the accepted correction is applied and recorded
  EXPECT_EQ(images[1]["appliedCorrection"], nlohmann::json::parse("[[0.7,0,0,0],[0,0.75,0,0],[0,0,0.9,0],[0,0,0,1]]"));
  EXPECT_TRUE(images[0]["appliedCorrection"].is_null());
  EXPECT_EQ(images[0]["adjusted"], false);
  EXPECT_EQ(images[1]["adjusted"], true);
  EXPECT_EQ(images[0]["excluded"], false);
  EXPECT_EQ(images[0]["weight"], 1.0);
  // shot_1 is the exposure-biased photo (x1.45, synthetic_photos.h): darkening it by about
  // 1/1.45 brings its samples closer to the blend
  EXPECT_LT(images[1]["coherenceDeltaE"].get<double>(), plain.metrics["images"][1]["coherenceDeltaE"].get<double>());
  EXPECT_EQ(plain.metrics["images"][1]["flagged"], true);
}

TEST_F(BakeColorTest, anAdjustmentOfANameThatIsNoPhotoFailsTheStage) {
  const ColorRun run =
      runColorStage(inputs(R"({"effects":{"color":{"images":{"nope.png":{"excluded":true}}}}})", true), relief_->mesh);
  EXPECT_EQ(run.error, R"(scene.effects.color.images["nope.png"]: nope.png is no photo of cameras.json)");
}

TEST_F(BakeColorTest, aPhotoWithoutACameraFailsTheStageNamingIt) {
  const fs::path dir = *dir_ / "stray";
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(*dir_ / "photos"))
    fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing);
  fs::copy_file(*dir_ / "photos" / "shot_0.png", dir / "extra_b.png", fs::copy_options::overwrite_existing);
  fs::copy_file(*dir_ / "photos" / "shot_0.png", dir / "extra_a.JPG", fs::copy_options::overwrite_existing);
  std::ofstream(dir / "notes.txt") << "not a photo\n";
  BakeInputs in = inputs(R"({"effects":{"color":{}}})", true);
  in.photos_dir = dir;
  in.cameras = dir / "cameras.json";
  const ColorRun run = runColorStage(in, relief_->mesh);
  EXPECT_EQ(
      run.error,
      "cameras.json: no camera for photos extra_a.JPG, extra_b.png (every photo needs a camera with its file name as image)");
}

nlohmann::json publishedIndex(const fs::path& file) {
  auto model = catalog::ModelFile::open(file);
  EXPECT_TRUE(model.isOk()) << model.status().toString();
  return model.isOk() ? nlohmann::json::parse((*model)->indexJson()) : nlohmann::json();
}

bool hasAttribute(const nlohmann::json& index, const std::string& name) {
  for (const auto& a : index["attributes"])
    if (a["name"] == name) return true;
  return false;
}

TEST_F(BakeColorTest, runBakePublishesColourOnlyWhenTheSceneAsksForIt) {
  BakeInputs with = inputs(R"({"effects":{"color":{}}})", true);
  auto reports = runBake(with, {});
  ASSERT_TRUE(reports.isOk()) << reports.status().toString();
  bool ran = false;
  for (const StageReport& r : *reports) ran = ran || r.name == "bakeColor";
  EXPECT_TRUE(ran);
  nlohmann::json index = publishedIndex(with.out);
  ASSERT_TRUE(hasAttribute(index, "color"));
  for (const auto& a : index["attributes"]) {
    if (a["name"] != "color") continue;
    EXPECT_EQ(a["type"], "uint8");
    EXPECT_EQ(a["components"], 4);
    EXPECT_EQ(a["encoding"], "srgb8+coverage");
  }

  BakeInputs without = inputs(R"({"effects":{}})", true);
  without.out = *dir_ / "plain.sqlite";
  auto plain = runBake(without, {});
  ASSERT_TRUE(plain.isOk()) << plain.status().toString();
  for (const StageReport& r : *plain) EXPECT_NE(r.name, "bakeColor");
  EXPECT_FALSE(hasAttribute(publishedIndex(without.out), "color"));  // no colour stage, no colour bytes
}

}  // namespace
}  // namespace patina::bake
