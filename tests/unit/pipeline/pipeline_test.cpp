#include "pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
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
  EXPECT_EQ(
      planStages(protocol::scenePreset(protocol::SceneKind::kSite)),
      (V{"ingest", "buildHierarchy", "bakeShOcclusion", "bakeSunShadows", "encodeSky", "encodePatches", "publish"}));
  protocol::Scene none;
  none.color.reset();
  EXPECT_EQ(planStages(none), (V{"ingest", "buildHierarchy", "encodePatches", "publish"}));
}

// Issue 11 item 5: the named input files come from the table rows of the planned stages.
TEST(PlanStages, plannedInputFilesAreThoseThePlannedStagesRead) {
  using V = std::vector<std::string>;
  EXPECT_EQ(plannedInputFiles(protocol::scenePreset(protocol::SceneKind::kObject)), V{});
  auto deviation = protocol::parseScene(R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})");
  ASSERT_TRUE(deviation.isOk()) << deviation.status().message();
  EXPECT_EQ(plannedInputFiles(*deviation), V{"reference"});
  // encodeSky reads the captured sky probes (issue 18 item 6); only sky.probes "upload" fills it.
  EXPECT_EQ(plannedInputFiles(protocol::scenePreset(protocol::SceneKind::kSite)), V{"probes"});
  const V all = stageInputFileNames();
  EXPECT_NE(std::find(all.begin(), all.end(), "reference"), all.end());
  EXPECT_NE(std::find(all.begin(), all.end(), "probes"), all.end());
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

// patina-model/2 (the workers' format) and patina-model/1 of the same bake: the same index but for
// "format", "pack" and the offsets, and byte-identical chunks with the same SHA-256 (ETags).
TEST_F(PipelineTest, PackFolderAndSqliteFileOfTheSameBakeHoldByteIdenticalChunks) {
  BakeInputs one = geometryOnly();
  BakeInputs two = geometryOnly();
  two.out = dir_ / "model";
  ASSERT_TRUE(runBake(one, {}).isOk());
  auto reports = runBake(two, {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  EXPECT_EQ(outputs(), (std::set<std::string>{"model", "model.sqlite"}));
  EXPECT_EQ(fs::file_size(dir_ / "model" / "chunks.pack") + fs::file_size(dir_ / "model" / "index.json"),
            reports->back().metrics["bytes"].get<std::uintmax_t>());
  std::set<std::string> files;
  for (const auto& e : fs::directory_iterator(dir_ / "model")) files.insert(e.path().filename().string());
  EXPECT_EQ(files, (std::set<std::string>{"chunks.pack", "index.json"}));

  auto sqlite = catalog::ModelFile::open(dir_ / "model.sqlite");
  auto pack = catalog::ModelFile::open(dir_ / "model");
  ASSERT_TRUE(sqlite.isOk()) << sqlite.status().message();
  ASSERT_TRUE(pack.isOk()) << pack.status().message();
  EXPECT_EQ((*pack)->format(), "patina-model/2");
  EXPECT_EQ(nlohmann::json::parse((*pack)->sceneJson()), nlohmann::json::parse((*sqlite)->sceneJson()));
  auto index1 = nlohmann::json::parse((*sqlite)->indexJson());
  auto index2 = nlohmann::json::parse((*pack)->indexJson());
  EXPECT_EQ(index2["format"], "patina-model/2");
  EXPECT_EQ(index2["pack"], "chunks.pack");
  std::uint64_t offset = 0;
  for (auto& node : index2["nodes"]) {
    EXPECT_EQ(node["offset"], offset);
    offset += node["bytes"].get<std::uint64_t>();
    node.erase("offset");
  }
  EXPECT_EQ((*pack)->packSize(), offset);
  index2.erase("pack");
  index2.erase("scene");
  index2["format"] = "patina-model/1";
  EXPECT_EQ(index2, index1);
  for (std::int64_t id = 0; id < static_cast<std::int64_t>(index1["nodes"].size()); ++id) {
    auto a = (*sqlite)->chunk(id);
    auto b = (*pack)->chunk(id);
    ASSERT_TRUE(a.isOk() && b.isOk()) << id;
    EXPECT_TRUE(*a->bytes == *b->bytes) << "node " << id;
    EXPECT_EQ(a->sha256, b->sha256);
    EXPECT_EQ((*pack)->chunkSha256(id).value(), a->sha256);
  }
  EXPECT_EQ((*pack)->chunk(static_cast<std::int64_t>(index1["nodes"].size())).status().message(),
            "node " + std::to_string(index1["nodes"].size()) + " not found");
}

TEST_F(PipelineTest, PackFolderWithAShortPackOrAnotherFormatIsRefused) {
  BakeInputs in = geometryOnly();
  in.out = dir_ / "model";
  ASSERT_TRUE(runBake(in, {}).isOk());
  const fs::path pack = dir_ / "model" / "chunks.pack";
  const auto size = fs::file_size(pack);
  fs::resize_file(pack, size - 1);
  auto short_pack = catalog::ModelFile::open(dir_ / "model");
  ASSERT_FALSE(short_pack.isOk());
  EXPECT_EQ(short_pack.status().code(), protocol::StatusCode::kUnsupported);
  EXPECT_TRUE(short_pack.status().message().ends_with(", past the pack's " + std::to_string(size - 1) + " bytes"))
      << short_pack.status().message();
  fs::remove(pack);
  EXPECT_EQ(catalog::ModelFile::open(dir_ / "model").status().message(),
            (dir_ / "model" / "chunks.pack").string() + ": no such chunk pack");
  std::ofstream(dir_ / "model" / "index.json", std::ios::trunc) << R"({"format":"patina-model/1"})";
  EXPECT_EQ(catalog::ModelFile::open(dir_ / "model").status().code(), protocol::StatusCode::kUnsupported);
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
  EXPECT_EQ(runBakeCommand({"--mesh", "x.ply", "--scene", "s.json", "--out", "o", "--position-bits", "40"}),
            kExitUsage);
  EXPECT_EQ(runBakeCommand({"--bogus"}), kExitUsage);
  EXPECT_EQ(runBakeCommand({"--mesh", "x.ply", "--scene", (dir_ / "none.json").string(), "--out", "o"}), 66);
}

TEST_F(PipelineTest, BakeCommandWritesTheModel) {
  const fs::path scene = dir_ / "scene.json";
  { std::ofstream(scene) << R"({"version":1,"kind":"print","units":"mm","effects":{}})"; }
  const fs::path out = dir_ / "cli.sqlite";
  EXPECT_EQ(runBakeCommand({"--mesh", (dir_ / "grid.ply").string(), "--scene", scene.string(), "--out", out.string(),
                            "--quiet", "--draco-level", "4"}),
            kExitOk);
  EXPECT_TRUE(catalog::ModelFile::open(out).isOk());
}

// The stage table decides who frees the full-resolution mesh: buildHierarchy may drop it during
// the build only when no later stage that runs reads it — a geometry-only bake, or one whose AO
// traces by blocks from the node store (the default) — never when an attribute stage traces it
// next (AO with one whole-mesh BVH, lighting_blocks.block_triangles = 0).
TEST_F(PipelineTest, TheMeshIsReleasedDuringTheBuildOnlyWhenNoLaterStageReadsIt) {
  auto geometry = runBake(geometryOnly(), {});
  ASSERT_TRUE(geometry.isOk()) << geometry.status().message();
  EXPECT_EQ((*geometry)[1].name, "buildHierarchy");
  EXPECT_EQ((*geometry)[1].metrics["inputMeshReleased"], true);

  BakeInputs ao = geometryOnly();
  ao.scene.ambient_occlusion = protocol::AmbientOcclusionEffect{};
  ao.scene.ambient_occlusion->rays = 4;
  ao.scene.sky = protocol::SkyEffect{};  // reads no mesh: does not keep it alive
  auto blocked = runBake(ao, {});
  ASSERT_TRUE(blocked.isOk()) << blocked.status().message();
  EXPECT_EQ((*blocked)[1].metrics["inputMeshReleased"], true);
  EXPECT_EQ((*blocked)[2].name, "bakeAmbientOcclusion");
  EXPECT_EQ((*blocked)[2].metrics["vertices"].get<std::size_t>() > 0, true);

  BakeSettings single;
  single.lighting_blocks.block_triangles = 0;
  auto lit = runBake(ao, {}, single);
  ASSERT_TRUE(lit.isOk()) << lit.status().message();
  EXPECT_EQ((*lit)[1].metrics["inputMeshReleased"], false);
  EXPECT_EQ((*lit)[2].name, "bakeAmbientOcclusion");
  EXPECT_EQ((*lit)[2].metrics["vertices"].get<std::size_t>() > 0, true);
}

// HierarchyOptions::cacheKey(): every option that shapes the DAG changes the hierarchy's cache
// key (and so every attribute stage's); the ones that only change how it is built do not.
TEST(HierarchyCacheKey, everyOptionThatShapesTheDagChangesTheKey) {
  const HierarchyOptions base;
  const std::string key = base.cacheKey();
  std::vector<std::pair<const char*, HierarchyOptions>> changed;
  auto variant = [&](const char* what, auto change) {
    HierarchyOptions o;
    change(o);
    changed.emplace_back(what, o);
  };
  variant("max_cell_triangles", [](HierarchyOptions& o) { o.max_cell_triangles = 1024; });
  variant("max_node_vertices", [](HierarchyOptions& o) { o.max_node_vertices = 4096; });
  variant("root_triangles", [](HierarchyOptions& o) { o.root_triangles = 512; });
  variant("simplify_ratio", [](HierarchyOptions& o) { o.simplify_ratio = 0.25; });
  variant("error_samples", [](HierarchyOptions& o) { o.error_samples = 3; });
  variant("reject_folds", [](HierarchyOptions& o) { o.reject_folds = !o.reject_folds; });
  variant("partition_samples", [](HierarchyOptions& o) { o.partition_samples = 4096; });
  std::set<std::string> keys{key};
  for (const auto& [what, o] : changed) {
    EXPECT_NE(o.cacheKey(), key) << what << " does not change the key";
    keys.insert(o.cacheKey());
  }
  EXPECT_EQ(keys.size(), changed.size() + 1) << "two options give the same key";

  HierarchyOptions same;
  same.threads = 7;
  same.temp_dir = "/elsewhere";
  same.spill_buffer_bytes = 1 << 20;
  same.on_progress = [](double) {};
  EXPECT_EQ(same.cacheKey(), key);
}

// A bake whose hierarchy options differ in reject_folds or partition_samples only reuses nothing
// of the hierarchy (issue 11: the hand-written key missed both).
TEST_F(PipelineTest, ChangingRejectFoldsOrPartitionSamplesRebuildsTheHierarchy) {
  BakeInputs in = geometryOnly();
  in.cache_dir = dir_ / "cache";
  BakeSettings settings;
  auto first = runBake(in, {}, settings);
  ASSERT_TRUE(first.isOk()) << first.status().message();
  auto again = runBake(in, {}, settings);
  ASSERT_TRUE(again.isOk()) << again.status().message();
  EXPECT_TRUE((*again)[1].reused) << "an unchanged bake reuses the hierarchy";
  settings.hierarchy.reject_folds = false;
  auto folds = runBake(in, {}, settings);
  ASSERT_TRUE(folds.isOk()) << folds.status().message();
  EXPECT_FALSE((*folds)[1].reused);
  settings.hierarchy.partition_samples = 1024;
  auto samples = runBake(in, {}, settings);
  ASSERT_TRUE(samples.isOk()) << samples.status().message();
  EXPECT_FALSE((*samples)[1].reused);
}

}  // namespace
}  // namespace patina::bake
