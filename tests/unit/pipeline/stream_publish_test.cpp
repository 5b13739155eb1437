// Issue 20: the streamed bake (runBake: the DAG's geometry and the chunks in spill files, read
// back one node at a time) publishes exactly the bytes of the in-memory path, an attribute stage
// included; and a `patina-bake bake` killed at any point of the stream leaves no partial version
// and no temporary file in the output's folder (where its spills go).
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "hierarchy/patch_encoder.h"
#include "ingest/ingest.h"
#include "pipeline.h"
#include "stages/stages.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using testsupport::readFile;

struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name)
      : dir(fs::temp_directory_path() / ("patina_stream_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir / "published");
  }
  ~Scratch() { fs::remove_all(dir); }
};

fs::path writeRelief(const fs::path& dir, std::uint64_t triangles) {
  GenerateOptions g;
  g.kind = "relief";
  g.triangles = triangles;
  g.seed = 5;
  auto mesh = generateMesh(g);
  EXPECT_TRUE(mesh.isOk()) << mesh.status().message();
  fs::path file = dir / "relief.ply";
  EXPECT_TRUE(writePly(*mesh, file).isOk());
  return file;
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

// A patina-model/2 folder that is whole: its index reads and its pack holds every node's bytes.
bool completeVersion(const fs::path& folder) {
  const auto index = nlohmann::json::parse(readFile(folder / "index.json"), nullptr, false);
  if (index.is_discarded() || !index.contains("nodes")) return false;
  std::uint64_t bytes = 0;
  for (const auto& node : index["nodes"]) bytes += node.at("bytes").get<std::uint64_t>();
  std::error_code ec;
  return fs::file_size(folder / "chunks.pack", ec) == bytes && !ec;
}

TEST(StreamedBake, publishesTheBytesOfTheInMemoryPathWithAnAttributeStage) {
  Scratch s("identical");
  BakeInputs inputs;
  inputs.mesh = writeRelief(s.dir, 60000);
  auto scene =
      protocol::parseScene(R"({"version":1,"kind":"object","units":"mm","effects":{"ambientOcclusion":{"rays":8}}})");
  ASSERT_TRUE(scene.isOk()) << scene.status().message();
  inputs.scene = *scene;
  inputs.out = s.dir / "published" / "v";
  BakeSettings settings;
  settings.hierarchy.max_cell_triangles = 2000;
  settings.hierarchy.root_triangles = 500;
  settings.threads = 2;
  auto reports = runBake(inputs, BakeObserver{}, settings);
  ASSERT_TRUE(reports.isOk()) << reports.status().message();

  // The in-memory path: the same stages over a DAG and chunks held in memory.
  BakeState state;
  state.inputs = &inputs;
  state.settings = settings;
  auto ingested = ingestMesh(inputs.mesh);
  ASSERT_TRUE(ingested.isOk());
  state.mesh = std::move(ingested->mesh);
  if (!state.mesh.hasNormals()) state.mesh.normals = computeVertexNormals(state.mesh);
  HierarchyOptions options = settings.hierarchy;
  options.threads = 2;
  auto dag = buildPatchDag(state.mesh, options);
  ASSERT_TRUE(dag.isOk());
  ASSERT_FALSE(dag->streamed());
  state.dag = std::move(dag).value();
  BakeObserver observer;
  bakeAmbientOcclusion(state, StageContext("bakeAmbientOcclusion", observer));
  state.dag.has_colors = false;  // no colour effect: the scan's colours are not stored
  PatchEncoding encoding;
  encoding.threads = 1;
  auto model = encodePatchDag(state.dag, encoding, "mm");
  ASSERT_TRUE(model.isOk()) << model.status().message();

  const auto published = nlohmann::json::parse(readFile(inputs.out / "index.json"));
  const std::string pack = readFile(inputs.out / "chunks.pack");
  ASSERT_EQ(published["nodes"].size(), model->chunks.size());
  EXPECT_EQ(published["attributes"], model->index["attributes"]);
  EXPECT_EQ(published["grid"], model->index["grid"]);
  for (std::size_t id = 0; id < model->chunks.size(); ++id) {
    nlohmann::json node = published["nodes"][id];
    const std::size_t offset = node.at("offset").get<std::size_t>();
    node.erase("offset");
    EXPECT_EQ(node, model->index["nodes"][id]) << "node " << id;
    const std::string expected(model->chunks[id].begin(), model->chunks[id].end());
    EXPECT_TRUE(pack.substr(offset, expected.size()) == expected) << "chunk of node " << id << " differs";
  }
  EXPECT_EQ(entries(s.dir / "published"), std::vector<std::string>{"v"});
}

fs::path patinaBake() { return fs::path(PATINA_BINARY_DIR) / "bin" / "patina-bake"; }

// Starts `patina-bake bake ARGS --threads 2 --cell-triangles 4096 --quiet`, quiet, with the
// variables `env` set.
pid_t startBake(const std::vector<std::string>& args, const std::vector<std::pair<std::string, std::string>>& env) {
  std::vector<std::string> argv = {patinaBake().string(), "bake"};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.insert(argv.end(), {"--threads", "2", "--cell-triangles", "4096", "--quiet"});
  std::vector<char*> pointers;
  pointers.reserve(argv.size() + 1);
  for (std::string& a : argv) pointers.push_back(a.data());
  pointers.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    for (const auto& [name, value] : env) ::setenv(name.c_str(), value.c_str(), 1);
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execv(pointers[0], pointers.data());
    ::_exit(127);
  }
  return pid;
}

// Starts `patina-bake bake` of `mesh` into `out` (PATINA_FAILPOINT=failpoint when given).
pid_t startBake(const fs::path& mesh, const fs::path& scene, const fs::path& out, const std::string& failpoint) {
  std::vector<std::pair<std::string, std::string>> env;
  if (!failpoint.empty()) env.emplace_back("PATINA_FAILPOINT", failpoint);
  return startBake({"--mesh", mesh.string(), "--scene", scene.string(), "--out", out.string()}, env);
}

int waitBake(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return status;
}

TEST(StreamedBake, aKilledBakeLeavesNoPartialVersionAndNoTemporaryFiles) {
  Scratch s("kill");
  const fs::path mesh = writeRelief(s.dir, 150000);
  const fs::path scene = s.dir / "geom.json";
  std::ofstream(scene) << R"({"version":1,"kind":"object","units":"mm","effects":{}})";
  const fs::path folder = s.dir / "published", out = folder / "v";

  // Killed at each point of the stream: the DAG spilled, chunks spilled, the pack written.
  for (const char* point : {"buildHierarchy.nodeSpilled", "encodePatches.chunkSpilled", "publish.filesWritten"}) {
    const int status = waitBake(startBake(mesh, scene, out, point));
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << point << ": status " << status;
    EXPECT_EQ(entries(folder), std::vector<std::string>{}) << "after a kill at " << point;
  }
  // Killed between naming the written files and the rename (the only moment a name exists
  // besides the version): no version, only a temporary of whole files, which the next write into
  // the folder removes.
  {
    const int status = waitBake(startBake(mesh, scene, out, "publish.folderLinked"));
    ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
    const auto left = entries(folder);
    ASSERT_EQ(left.size(), 1u);
    EXPECT_EQ(left[0].rfind(".v.tmp-", 0), 0u) << left[0];
    EXPECT_TRUE(completeVersion(folder / left[0]));
  }
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(waitBake(startBake(mesh, scene, out, "")), 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(entries(folder), std::vector<std::string>{"v"});
  ASSERT_TRUE(completeVersion(out));
  const std::string published = readFile(out / "chunks.pack");

  // Killed at moments spread over a whole bake, over an existing version: that version stays
  // whole (or is replaced whole), and nothing else is left but, rarely, a temporary of whole
  // files (killed inside the rename window), removed by the next bake.
  for (const double at : {0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95}) {
    const pid_t pid = startBake(mesh, scene, out, "");
    std::this_thread::sleep_for(std::chrono::duration<double>(at * seconds));
    ::kill(pid, SIGKILL);
    waitBake(pid);
    ASSERT_TRUE(completeVersion(out)) << "killed at " << at;
    EXPECT_TRUE(readFile(out / "chunks.pack") == published) << "killed at " << at;
    for (const std::string& name : entries(folder)) {
      if (name == "v") continue;
      EXPECT_EQ(name.rfind(".v.tmp-", 0), 0u) << name << " left by a kill at " << at;
      EXPECT_TRUE(completeVersion(folder / name)) << name << " is a partial temporary";
    }
  }
  ASSERT_EQ(waitBake(startBake(mesh, scene, out, "")), 0);
  EXPECT_EQ(entries(folder), std::vector<std::string>{"v"});
}

// The photo colour stage by blocks spills its depth/angle maps and packed tiles next to the
// output too (anonymous files: bake-worker/src/color/packed_view_store.h): a colour bake killed
// at moments spread over it, its colour stage included, leaves nothing in the output's folder or
// in $TMPDIR but the version and, rarely, a temporary of whole files.
TEST(StreamedBake, aKilledColourBakeByBlocksLeavesNoTemporaryFiles) {
  Scratch s("kill_color");
  const fs::path photos = s.dir / "photos", tmp = s.dir / "tmp";
  fs::create_directories(tmp);
  const std::string generate = patinaBake().string() + " generate-photos --out " + photos.string() +
                               " --side 160 --shots 6 --size 320x240 > /dev/null 2>&1";
  ASSERT_EQ(std::system(generate.c_str()), 0) << generate;
  const fs::path scene = s.dir / "color.json";
  std::ofstream(scene) << R"({"version":1,"kind":"object","units":"mm","effects":{"color":{}}})";
  const fs::path folder = s.dir / "published", out = folder / "v";
  auto start = [&] {
    return startBake({"--mesh", (photos / "relief.ply").string(), "--photos", photos.string(), "--cameras",
                      (photos / "cameras.json").string(), "--scene", scene.string(), "--out", out.string(),
                      "--block-triangles", "8192"},
                     {{"TMPDIR", tmp.string()}});
  };
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(waitBake(start()), 0);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(completeVersion(out));
  EXPECT_EQ(entries(folder), std::vector<std::string>{"v"});
  EXPECT_EQ(entries(tmp), std::vector<std::string>{});
  for (const double at : {0.1, 0.3, 0.5, 0.6, 0.7, 0.8, 0.9}) {
    const pid_t pid = start();
    std::this_thread::sleep_for(std::chrono::duration<double>(at * seconds));
    ::kill(pid, SIGKILL);
    waitBake(pid);
    ASSERT_TRUE(completeVersion(out)) << "killed at " << at;
    for (const std::string& name : entries(folder)) {
      if (name == "v") continue;
      EXPECT_EQ(name.rfind(".v.tmp-", 0), 0u) << name << " left by a kill at " << at;
    }
    EXPECT_EQ(entries(tmp), std::vector<std::string>{}) << "killed at " << at;
  }
}

}  // namespace
}  // namespace patina::bake
