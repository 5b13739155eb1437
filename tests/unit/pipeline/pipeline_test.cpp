#include "pipeline.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "generate/generate.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/scene.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

class PipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_pipeline_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto mesh = generateMesh({"grid", 20000, 3});
    ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
    ASSERT_TRUE(writePly(*mesh, dir_ / "grid.ply").isOk());
    triangles_ = mesh->triangleCount();
  }
  void TearDown() override { fs::remove_all(dir_); }

  BakeInputs geometryOnly() {
    BakeInputs in;
    in.mesh = dir_ / "grid.ply";
    in.out = dir_ / "model.sqlite";
    auto scene = protocol::parseScene(R"({"version":1,"kind":"object","units":"mm","effects":{}})");
    EXPECT_TRUE(scene.isOk()) << scene.status().message();
    in.scene = *scene;
    return in;
  }

  // Files in the output folder other than the mesh (no temporaries may be left behind).
  std::set<std::string> outputs() const {
    std::set<std::string> names;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().filename() != "grid.ply") names.insert(e.path().filename().string());
    return names;
  }

  fs::path dir_;
  std::size_t triangles_ = 0;
};

TEST(PlanStages, ListsOnlyTheEffectsTheSceneHasInOrder) {
  using V = std::vector<std::string>;
  EXPECT_EQ(planStages(protocol::scenePreset(protocol::SceneKind::kObject)),
            (V{"ingest", "buildHierarchy", "bakeColor", "bakeAmbientOcclusion", "encodePatches", "publish"}));
  EXPECT_EQ(planStages(protocol::scenePreset(protocol::SceneKind::kPrint)),
            (V{"ingest", "buildHierarchy", "bakeAmbientOcclusion", "encodePatches", "publish"}));
  EXPECT_EQ(planStages(protocol::scenePreset(protocol::SceneKind::kSite)),
            (V{"ingest", "buildHierarchy", "bakeShOcclusion", "bakeSunShadows", "encodeSky", "encodePatches", "publish"}));
  protocol::Scene none;
  none.color.reset();
  EXPECT_EQ(planStages(none), (V{"ingest", "buildHierarchy", "encodePatches", "publish"}));
}

TEST_F(PipelineTest, GeometryOnlyBakePublishesAReadableModelFile) {
  std::vector<std::string> progress_stages;
  BakeObserver observer;
  observer.on_progress = [&](std::string_view stage, double fraction) {
    if (fraction == 1.0) progress_stages.emplace_back(stage);
  };
  auto reports = runBake(geometryOnly(), observer);
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  std::vector<std::string> names;
  for (const StageReport& r : *reports) names.push_back(r.name);
  EXPECT_EQ(names, (std::vector<std::string>{"ingest", "buildHierarchy", "encodePatches", "publish"}));
  EXPECT_EQ(std::set<std::string>(progress_stages.begin(), progress_stages.end()),
            std::set<std::string>(names.begin(), names.end()));
  EXPECT_EQ((*reports)[1].metrics["inputTriangles"], triangles_);
  EXPECT_EQ(outputs(), std::set<std::string>{"model.sqlite"});
  EXPECT_EQ((*reports)[0].metrics["colors"], true);  // the grid has colours ...

  // Read back with the catalog's reader (what the server serves from).
  auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
  ASSERT_TRUE(file.isOk()) << file.status().message();
  auto index = nlohmann::json::parse((*file)->indexJson());
  EXPECT_EQ(index["format"], "patina-model/1");
  EXPECT_EQ(index["triangles"], triangles_);
  EXPECT_EQ(nlohmann::json::parse((*file)->sceneJson())["units"], "mm");
  // ... but the scene has no colour effect, so none are stored.
  for (const auto& a : index["attributes"]) EXPECT_NE(a["name"], "color");
  std::size_t finest = 0;
  for (const auto& node : index["nodes"]) {
    auto chunk = (*file)->chunk(node["id"].get<std::int64_t>());
    ASSERT_TRUE(chunk.isOk()) << chunk.status().message();
    EXPECT_EQ(chunk->bytes->size(), node["bytes"].get<std::size_t>());
    EXPECT_EQ(chunk->sha256.size(), 64u);
    for (const auto& p : node["patches"])
      if (p["child"].is_null()) finest += p["triangles"].get<std::size_t>();
  }
  EXPECT_EQ(finest, triangles_);
}

TEST_F(PipelineTest, AFailedIngestNamesTheStageAndWritesNothing) {
  BakeInputs in = geometryOnly();
  in.mesh = dir_ / "missing.ply";
  auto reports = runBake(in, {});
  ASSERT_FALSE(reports.isOk());
  EXPECT_EQ(reports.status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(reports.status().message(), "ingest: " + in.mesh.string() + ": no such file");
  EXPECT_TRUE(outputs().empty());
}

TEST_F(PipelineTest, ACancelledBakeStopsAndWritesNothing) {
  int polls = 0;
  BakeObserver observer;
  observer.cancelled = [&] { return ++polls > 2; };  // after ingest has started
  auto reports = runBake(geometryOnly(), observer);
  ASSERT_FALSE(reports.isOk());
  EXPECT_EQ(reports.status().code(), protocol::StatusCode::kFailedPrecondition);
  EXPECT_EQ(reports.status().message(), "bake cancelled");
  EXPECT_TRUE(outputs().empty());
}

TEST_F(PipelineTest, APublishIntoAMissingFolderFailsWithoutLeftovers) {
  BakeInputs in = geometryOnly();
  in.out = dir_ / "no" / "such" / "model.sqlite";
  auto reports = runBake(in, {});
  ASSERT_FALSE(reports.isOk());
  EXPECT_EQ(reports.status().code(), protocol::StatusCode::kIoError);
  EXPECT_EQ(reports.status().message(), "publish: " + in.out.string() + ": folder does not exist");
  EXPECT_TRUE(outputs().empty());
}

TEST_F(PipelineTest, RepublishingReplacesTheFileAtomically) {
  ASSERT_TRUE(runBake(geometryOnly(), {}).isOk());
  BakeSettings coarse;
  coarse.position_bits = 12;
  ASSERT_TRUE(runBake(geometryOnly(), {}, coarse).isOk());
  auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
  ASSERT_TRUE(file.isOk());
  EXPECT_EQ(nlohmann::json::parse((*file)->indexJson())["grid"]["bits"], 12);
  EXPECT_EQ(outputs(), std::set<std::string>{"model.sqlite"});
}

// The index crosses into JavaScript: the web client's own parser (web-client/src/core/
// PatchIndex.js, run by node) must accept what encodePatches writes, with the same DAG.
TEST_F(PipelineTest, TheWebClientsIndexParserAcceptsThePublishedIndex) {
  ASSERT_EQ(std::system("command -v node > /dev/null"), 0) << "node is needed for this test";
  ASSERT_TRUE(runBake(geometryOnly(), {}).isOk());
  auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
  ASSERT_TRUE(file.isOk());
  const fs::path index_file = dir_ / "index.json";
  std::ofstream(index_file) << (*file)->indexJson();
  const auto index = nlohmann::json::parse((*file)->indexJson());
  const fs::path out = dir_ / "node.out";
  const std::string script =
      "import {PatchIndex} from '" + (fs::path(PATINA_SOURCE_DIR) / "web-client/src/core/PatchIndex.js").string() +
      "'; import fs from 'fs'; const i = PatchIndex.parse(fs.readFileSync('" + index_file.string() +
      "', 'utf8'), 'index'); console.log(i.nodes.length + ' ' + i.roots.join(',') + ' ' + i.attributes.map(a => a.name).join(','));";
  const std::string cmd = "node --input-type=module -e \"" + script + "\" > '" + out.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(rc, 0) << line;
  EXPECT_EQ(line, std::to_string(index["nodes"].size()) + " 0 position,normal");
}

TEST_F(PipelineTest, BakeCommandRejectsBadOptionsWithTheUsageExitCode) {
  EXPECT_EQ(runBakeCommand({"--mesh", "x.ply"}), kExitUsage);
  EXPECT_EQ(runBakeCommand({"--mesh", "x.ply", "--scene", "s.json", "--out", "o", "--position-bits", "40"}), kExitUsage);
  EXPECT_EQ(runBakeCommand({"--bogus"}), kExitUsage);
  EXPECT_EQ(runBakeCommand({"--mesh", "x.ply", "--scene", (dir_ / "none.json").string(), "--out", "o"}), 66);
}

TEST_F(PipelineTest, BakeCommandWritesTheModel) {
  const fs::path scene = dir_ / "scene.json";
  {
    std::ofstream(scene) << R"({"version":1,"kind":"print","units":"mm","effects":{}})";
  }
  const fs::path out = dir_ / "cli.sqlite";
  EXPECT_EQ(runBakeCommand({"--mesh", (dir_ / "grid.ply").string(), "--scene", scene.string(), "--out", out.string(),
                            "--quiet", "--draco-level", "4"}),
            kExitOk);
  EXPECT_TRUE(catalog::ModelFile::open(out).isOk());
}

}  // namespace
}  // namespace patina::bake
