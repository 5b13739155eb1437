// The streamed output of the hierarchy (issue 20 item 1, node_store.h): a DAG whose node geometry
// lives in a spill (HierarchyOptions::spill_nodes) holds only metadata in memory, reads every node
// back exactly, and encodes to the same chunk bytes and index as the in-memory DAG, with its
// chunks streamed to a spill too; the bake cache's hierarchy entry is the same bytes from both
// forms and reloads into the streamed form.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "bake_cache.h"
#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "hierarchy/node_store.h"
#include "hierarchy/patch_encoder.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

Mesh reliefWithColours() {
  GenerateOptions g;
  g.kind = "relief";
  g.triangles = 40000;
  g.seed = 3;
  auto mesh = generateMesh(g);
  EXPECT_TRUE(mesh.isOk()) << mesh.status().message();
  Mesh m = std::move(mesh).value();
  if (!m.hasNormals()) m.normals = computeVertexNormals(m);
  m.colors.resize(m.positions.size());
  for (std::size_t v = 0; v < m.colors.size(); ++v)
    m.colors[v] = {std::uint8_t(v * 7), std::uint8_t(v * 13), std::uint8_t(v * 29), 255};
  return m;
}

HierarchyOptions smallCells(bool spill) {
  HierarchyOptions o;
  o.max_cell_triangles = 2000;
  o.root_triangles = 500;
  o.threads = 2;
  o.spill_nodes = spill;
  return o;
}

// An attribute that differs per node and vertex, attached through forEachNode (which loads a
// streamed node's geometry for the call).
void attachTag(PatchDag& dag) {
  forEachNode(dag, [](PatchNode& node) {
    ASSERT_EQ(node.source_vertices.size(), node.vertexCount());
    VertexAttribute tag{"tag", AttributeType::kUint16, 1, {}, {{"encoding", "test"}}};
    for (std::uint32_t s : node.source_vertices) {
      tag.data.push_back(std::uint8_t(s ^ node.id));
      tag.data.push_back(std::uint8_t(s >> 8));
    }
    node.attributes.push_back(std::move(tag));
  });
}

TEST(StreamedDag, HoldsOnlyMetadataAndReadsEveryNodeBackExactly) {
  const Mesh m = reliefWithColours();
  auto memory = buildPatchDag(m, smallCells(false));
  auto streamed = buildPatchDag(m, smallCells(true));
  ASSERT_TRUE(memory.isOk() && streamed.isOk());
  EXPECT_FALSE(memory->streamed());
  ASSERT_TRUE(streamed->streamed());
  ASSERT_EQ(memory->nodes.size(), streamed->nodes.size());
  ASSERT_GT(memory->nodes.size(), 10u);
  EXPECT_EQ(memory->roots, streamed->roots);
  EXPECT_EQ(memory->stats.stored_triangles, streamed->stats.stored_triangles);
  EXPECT_EQ(memory->stats.stored_vertices, streamed->stats.stored_vertices);
  ASSERT_TRUE(memory->finest_bounds && streamed->finest_bounds);
  EXPECT_EQ(*memory->finest_bounds, *streamed->finest_bounds);
  for (std::size_t i = 0; i < memory->nodes.size(); ++i) {
    const PatchNode& a = memory->nodes[i];
    PatchNode b = streamed->nodes[i];
    EXPECT_TRUE(b.positions.empty() && b.triangles.empty() && b.source_vertices.empty()) << "node " << i;
    EXPECT_EQ(a.vertexCount(), b.vertexCount());
    EXPECT_EQ(a.triangleCount(), b.triangleCount());
    EXPECT_EQ(a.error, b.error);
    EXPECT_EQ(a.sphere, b.sphere);
    EXPECT_EQ(a.children, b.children);
    EXPECT_EQ(a.parents, b.parents);
    ASSERT_EQ(a.patches.size(), b.patches.size());
    for (std::size_t k = 0; k < a.patches.size(); ++k) {
      EXPECT_EQ(a.patches[k].child, b.patches[k].child);
      EXPECT_EQ(a.patches[k].triangle_begin, b.patches[k].triangle_begin);
      EXPECT_EQ(a.patches[k].triangle_count, b.patches[k].triangle_count);
    }
    streamed->loadGeometry(b);
    EXPECT_EQ(a.positions, b.positions) << "node " << i;
    EXPECT_EQ(a.normals, b.normals) << "node " << i;
    EXPECT_EQ(a.colors, b.colors) << "node " << i;
    EXPECT_EQ(a.source_vertices, b.source_vertices) << "node " << i;
    EXPECT_EQ(a.triangles, b.triangles) << "node " << i;
  }
}

TEST(StreamedDag, EncodesToTheSameChunkBytesAndIndexAsTheInMemoryDag) {
  const Mesh m = reliefWithColours();
  auto memory = buildPatchDag(m, smallCells(false));
  auto streamed = buildPatchDag(m, smallCells(true));
  ASSERT_TRUE(memory.isOk() && streamed.isOk());
  attachTag(*memory);
  attachTag(*streamed);
  for (const PatchNode& n : streamed->nodes) EXPECT_TRUE(n.positions.empty()) << "forEachNode dropped the geometry";
  PatchEncoding in_memory;
  in_memory.threads = 2;
  PatchEncoding spilled = in_memory;
  spilled.spill_chunks = true;
  spilled.threads = 1;  // the bytes do not depend on the thread count either
  auto a = encodePatchDag(*memory, in_memory, "mm");
  auto b = encodePatchDag(*streamed, spilled, "mm");
  ASSERT_TRUE(a.isOk()) << a.status().message();
  ASSERT_TRUE(b.isOk()) << b.status().message();
  EXPECT_TRUE(b->chunks.empty());
  ASSERT_NE(b->chunk_store, nullptr);
  ASSERT_EQ(b->chunk_store->count(), a->chunks.size());
  for (std::size_t id = 0; id < a->chunks.size(); ++id)
    EXPECT_TRUE(b->chunk_store->read(id) == a->chunks[id]) << "chunk of node " << id << " differs";
  EXPECT_EQ(a->index.dump(), b->index.dump());
  EXPECT_EQ(a->bytes, b->bytes);
}

TEST(StreamedDag, TheCacheEntryIsTheSameBytesAndReloadsStreamed) {
  const Mesh m = reliefWithColours();
  auto memory = buildPatchDag(m, smallCells(false));
  auto streamed = buildPatchDag(m, smallCells(true));
  ASSERT_TRUE(memory.isOk() && streamed.isOk());
  const nlohmann::json metrics = {{"levels", memory->stats.levels}};
  streamed->stats.seconds = memory->stats.seconds;  // the only member that is not the build's result
  const std::vector<std::uint8_t> bytes = encodeHierarchyEntry(metrics, *memory);
  std::vector<std::uint8_t> pieces;
  std::size_t calls = 0;
  ASSERT_TRUE(writeHierarchyEntry(metrics, *streamed, [&](std::span<const std::uint8_t> piece) {
                ++calls;
                pieces.insert(pieces.end(), piece.begin(), piece.end());
                return protocol::Status::ok();
              }).isOk());
  EXPECT_TRUE(pieces == bytes);
  EXPECT_GT(calls, 2 * streamed->nodes.size());  // node by node, never the whole payload

  // Back through a real cache folder, streamed: the same chunks as the in-memory DAG's.
  const fs::path dir = fs::path(::testing::TempDir()) / ("stream_cache_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    BakeCache cache(dir);
    ASSERT_TRUE(cache
                    .stageStream("buildHierarchy", "k",
                                 [&](const PayloadSink& sink) { return writeHierarchyEntry(metrics, *streamed, sink); })
                    .isOk());
    cache.commit();
  }
  BakeCache cache(dir);
  auto source = cache.openPayload("buildHierarchy", "k");
  ASSERT_TRUE(source.isOk()) << source.status().message();
  nlohmann::json back_metrics;
  PatchDag back;
  const fs::path spill = dir;
  ASSERT_TRUE(readHierarchyEntry(**source, back_metrics, back, &spill).isOk());
  EXPECT_EQ(back_metrics, metrics);
  ASSERT_TRUE(back.streamed());
  EXPECT_EQ(cache.read("buildHierarchy", "k").value(), bytes);  // the whole-entry reader agrees
  PatchEncoding encoding;
  auto a = encodePatchDag(*memory, encoding, "mm");
  auto b = encodePatchDag(back, encoding, "mm");
  ASSERT_TRUE(a.isOk() && b.isOk());
  EXPECT_EQ(a->chunks, b->chunks);
  EXPECT_EQ(a->index.dump(), b->index.dump());
  fs::remove_all(dir);
}

// Issue 20 (ingest's peak): the normals computed a block of vertices at a time are bit for bit
// those of one pass.
TEST(StreamedDag, BlockedVertexNormalsAreTheSameBitsAsOnePass) {
  Mesh m = reliefWithColours();
  m.normals.clear();
  const std::vector<Vec3f> one = computeVertexNormals(m, m.positions.size());
  for (const std::size_t block : {std::size_t{97}, std::size_t{997}, m.positions.size() / 4 + 1}) {
    const std::vector<Vec3f> blocked = computeVertexNormals(m, block);
    ASSERT_EQ(blocked.size(), one.size());
    EXPECT_EQ(std::memcmp(blocked.data(), one.data(), one.size() * sizeof(Vec3f)), 0) << "block " << block;
  }
  EXPECT_EQ(computeVertexNormals(m), one);
}

// loadNodeGeometry (node_store.h): a node's geometry alone, from the store of a streamed DAG or
// copied from an in-memory one, the same either way; the attributes the stages attached, the
// patches and the links stay behind.
TEST(StreamedDag, LoadNodeGeometryReadsTheGeometryAloneFromEitherForm) {
  const Mesh m = reliefWithColours();
  auto memory = buildPatchDag(m, smallCells(false));
  auto streamed = buildPatchDag(m, smallCells(true));
  ASSERT_TRUE(memory.isOk() && streamed.isOk());
  attachTag(*memory);
  attachTag(*streamed);
  ASSERT_EQ(memory->nodes.size(), streamed->nodes.size());
  for (std::uint32_t id = 0; id < memory->nodes.size(); ++id) {
    const PatchNode& a = memory->nodes[id];
    for (const PatchDag* dag : {&*memory, &*streamed}) {
      const PatchNode b = loadNodeGeometry(*dag, id);
      const char* form = dag->streamed() ? "streamed" : "in memory";
      EXPECT_EQ(b.id, id) << form;
      EXPECT_EQ(b.level, a.level) << form;
      EXPECT_EQ(a.positions, b.positions) << "node " << id << " " << form;
      EXPECT_EQ(a.normals, b.normals) << "node " << id << " " << form;
      EXPECT_EQ(a.colors, b.colors) << "node " << id << " " << form;
      EXPECT_EQ(a.source_vertices, b.source_vertices) << "node " << id << " " << form;
      EXPECT_EQ(a.triangles, b.triangles) << "node " << id << " " << form;
      EXPECT_TRUE(b.attributes.empty() && b.patches.empty() && b.children.empty() && b.parents.empty())
          << "node " << id << " " << form;
    }
    EXPECT_EQ(streamed->nodes[id].attributes.size(), 1u);  // the DAG keeps its own
    EXPECT_TRUE(streamed->nodes[id].positions.empty());    // and stays streamed
  }
}

}  // namespace
}  // namespace patina::bake
