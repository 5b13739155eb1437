// The out-of-core build (cell_spill.h): spill files are anonymous files in the spill folder, so
// it holds no name during a build, after success, failure and cancellation (nor after a kill); a level partitioned on a
// sample of its centroids (cells over a limit split again in memory) still gives a sound DAG; the input mesh may be
// freed once the build says it has spilled it.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <filesystem>
#include <set>
#include <stdexcept>
#include <string>

#include "dag_checks.h"
#include "hierarchy/cell_spill.h"
#include "hierarchy/hierarchy.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using testsupport::filesOpenIn;

fs::path freshFolder(const std::string& name) {
  fs::path dir = fs::temp_directory_path() / ("patina_ooc_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::size_t entries(const fs::path& dir) {
  return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

HierarchyOptions smallCells(const fs::path& dir) {
  HierarchyOptions o;
  o.max_cell_triangles = 2000;
  o.root_triangles = 500;
  o.threads = 2;
  o.temp_dir = dir;
  return o;
}

void expectSound(const Mesh& m, const PatchDag& dag, std::uint32_t max_triangles) {
  auto finest = testing::cutTriangles(dag, testing::finestCut(dag));
  std::multiset<std::array<std::uint32_t, 3>> a(finest.begin(), finest.end()), b;
  for (const auto& t : m.triangles) b.insert(t);
  EXPECT_EQ(a, b);
  const auto boundary = testing::boundaryEdges(testing::inputTriangles(m));
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    auto cut = testing::randomCut(dag, seed, 0.2 * seed);
    ASSERT_TRUE(validateCut(dag, cut).isOk());
    EXPECT_EQ(testing::oddEdges(testing::cutTriangles(dag, cut)), boundary) << "cut " << seed;
  }
  EXPECT_EQ(testing::oddEdges(testing::cutTriangles(dag, testing::coarsestCut(dag))), boundary);
  for (const PatchNode& n : dag.nodes) {
    EXPECT_LE(n.triangleCount(), max_triangles);
    EXPECT_LE(n.vertexCount(), 65535u);
  }
}

TEST(OutOfCore, SpillFilesNeverHaveANameInTheFolder) {
  for (const bool spill_nodes : {false, true}) {
    const fs::path dir = freshFolder(spill_nodes ? "streamed" : "success");
    Mesh m = testing::makeHeightField(100, 60);
    std::atomic<std::size_t> open_spills{0}, named{0};
    HierarchyOptions o = smallCells(dir);
    o.spill_nodes = spill_nodes;
    // While the build runs its spill files are open in the folder, and none has a name there.
    o.on_progress = [&](double) {
      open_spills = std::max(open_spills.load(), filesOpenIn(dir));
      named = std::max(named.load(), entries(dir));
    };
    auto dag = buildPatchDag(m, o);
    ASSERT_TRUE(dag.isOk()) << dag.status().message();
    EXPECT_GE(open_spills.load(), spill_nodes ? 2u : 1u);
    EXPECT_EQ(named.load(), 0u);
    EXPECT_EQ(entries(dir), 0u);
    // The streamed DAG's store stays open (and nameless) as long as the DAG lives.
    EXPECT_EQ(filesOpenIn(dir), spill_nodes ? 1u : 0u);
    dag = protocol::invalidArgument("dropped");
    EXPECT_EQ(filesOpenIn(dir), 0u);
    fs::remove_all(dir);
  }
}

TEST(OutOfCore, SpillFolderIsGoneAfterACancellationMidBuild) {
  const fs::path dir = freshFolder("cancel");
  Mesh m = testing::makeHeightField(150, 100);
  HierarchyOptions o = smallCells(dir);
  std::atomic<int> polls{0};
  o.cancelled = [&] { return ++polls > 40; };  // after the first level has started
  auto dag = buildPatchDag(m, o);
  ASSERT_FALSE(dag.isOk());
  EXPECT_EQ(dag.status().message(), "bake cancelled");
  EXPECT_GT(polls.load(), 40);
  EXPECT_EQ(entries(dir), 0u);
  fs::remove_all(dir);
}

TEST(OutOfCore, SpillFolderIsGoneAfterAFailure) {
  const fs::path dir = freshFolder("failure");
  Mesh m = testing::makeHeightField(100, 60);
  HierarchyOptions o = smallCells(dir);
  o.on_progress = [](double f) {
    if (f > 0.2) throw std::runtime_error("progress sink failed");
  };
  EXPECT_THROW(buildPatchDag(m, o), std::runtime_error);
  EXPECT_EQ(entries(dir), 0u);
  fs::remove_all(dir);
}

TEST(OutOfCore, AMissingTemporaryFolderIsAnError) {
  Mesh m = testing::makeHeightField(10, 10);
  HierarchyOptions o;
  o.temp_dir = "/nonexistent/patina";
  auto dag = buildPatchDag(m, o);
  ASSERT_FALSE(dag.isOk());
  EXPECT_EQ(dag.status().code(), protocol::StatusCode::kIoError);
  EXPECT_EQ(dag.status().message(),
            "buildHierarchy: cannot create a spill file in /nonexistent/patina: No such file or directory");
}

// 60,000 triangles on 3,000 sampled centroids (weight 20): split planes are estimates, cells over
// 2,000 triangles or the vertex limit are split again in memory; tiny write buffers give many
// blocks per cell. The DAG must be as sound as an exactly partitioned one.
TEST(OutOfCore, ASampledPartitionStillGivesASoundDag) {
  Mesh m = testing::makeHeightField(250, 120, 2.0);
  HierarchyOptions o = smallCells({});
  o.partition_samples = 3000;
  o.spill_buffer_bytes = 1;  // the minimum: 64 triangles per block
  o.max_node_vertices = 1100;
  auto dag = buildPatchDag(m, o);
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  expectSound(m, *dag, 2000);
  for (const PatchNode& n : dag->nodes) EXPECT_LE(n.vertexCount(), 1100u);
  ASSERT_EQ(dag->roots.size(), 1u);
  EXPECT_LT(dag->stats.stored_triangles, 2.3 * m.triangles.size());
}

// The stage frees the input mesh when no later stage needs it: the build calls back once,
// before simplifying anything, and never reads the mesh afterwards.
TEST(OutOfCore, TheInputMayBeFreedOnceReleased) {
  Mesh m = testing::makeHeightField(120, 80, 1.0);
  const Mesh copy = m;
  HierarchyOptions o = smallCells({});
  int released = 0;
  double progress_at_release = -1, last_progress = 0;
  o.on_progress = [&](double f) { last_progress = f; };
  o.on_input_released = [&] {
    ++released;
    progress_at_release = last_progress;
    m = Mesh{};
  };
  auto dag = buildPatchDag(m, o);
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  EXPECT_EQ(released, 1);
  EXPECT_EQ(progress_at_release, 0.0);
  EXPECT_TRUE(m.positions.empty());
  expectSound(copy, *dag, 2000);
  EXPECT_TRUE(dag->has_colors);
  for (const PatchNode& n : dag->nodes)
    for (std::size_t i = 0; i < n.vertexCount(); ++i) {
      ASSERT_EQ(n.positions[i], copy.positions[n.source_vertices[i]]);
      ASSERT_EQ(n.colors[i], copy.colors[n.source_vertices[i]]);
    }
}

// Spill blocks round-trip: a cell read back from several blocks has each vertex once, sorted by
// id, and its triangles in write order.
TEST(CellSpill, BlocksOfACellReadBackAsOneDeduplicatedCell) {
  const fs::path dir = freshFolder("blocks");
  {
    spill::File file(dir, "t.cells");
    EXPECT_EQ(entries(dir), 0u);  // unlinked at once
    spill::Router router(file, 2, 2);
    auto v = [](std::uint32_t id) { return spill::Vertex{id, {float(id), 0, 0}, {0, 0, 1}, {1, 2, 3, 4}}; };
    router.add(1, v(7), v(3), v(9), 11);
    router.add(0, v(1), v(2), v(3), 5);
    router.add(1, v(3), v(9), v(4), 12);  // fills cell 1's buffer: one block
    router.add(1, v(9), v(7), v(4), 13);
    router.finish();
    EXPECT_EQ(router.blocks()[1].size(), 2u);
    spill::CellGeometry cell = spill::readCell(file, router.blocks()[1]);
    ASSERT_EQ(cell.vertices.size(), 4u);
    std::vector<std::uint32_t> ids;
    for (const auto& x : cell.vertices) ids.push_back(x.id);
    EXPECT_EQ(ids, (std::vector<std::uint32_t>{3, 4, 7, 9}));
    ASSERT_EQ(cell.triangles.size(), 3u);
    auto id = [&](const spill::Triangle& t, int k) { return cell.vertices[t.v[k]].id; };
    EXPECT_EQ(id(cell.triangles[0], 0), 7u);
    EXPECT_EQ(id(cell.triangles[1], 2), 4u);
    EXPECT_EQ(id(cell.triangles[2], 1), 7u);
    EXPECT_EQ(cell.triangles[2].source, 13u);
    EXPECT_EQ(cell.vertices[2].position[0], 7.0f);
    EXPECT_EQ(router.triangles(1), 3u);
  }
  fs::remove_all(dir);
}

// A file made with reserved bytes (the colour mapping's depth maps): they read as zeros until
// written in place, appends go after them, and a write past the end is refused.
TEST(CellSpill, ReservedBytesReadAsZerosUntilWrittenInPlace) {
  const fs::path dir = freshFolder("reserved");
  {
    spill::File file(dir, "maps", 64);
    EXPECT_EQ(entries(dir), 0u);
    EXPECT_EQ(file.size(), 64u);
    std::array<std::uint8_t, 8> bytes{};
    bytes.fill(0xff);
    file.read({56, 8}, bytes.data());
    EXPECT_EQ(bytes, (std::array<std::uint8_t, 8>{}));
    const std::array<std::uint8_t, 8> written{1, 2, 3, 4, 5, 6, 7, 8};
    file.write({16, 8}, written.data());
    file.read({16, 8}, bytes.data());
    EXPECT_EQ(bytes, written);
    const spill::Extent appended = file.append(written.data(), written.size());
    EXPECT_EQ(appended.offset, 64u);
    EXPECT_EQ(file.size(), 72u);
    try {
      file.write({68, 8}, written.data());
      ADD_FAILURE() << "a write past the end was accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_EQ(std::string(e.what()), "cannot write past the end of the spill file " + (dir / "maps").string());
    }
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace patina::bake
