// The C++ side of the golden vectors (tests/golden/README.md): the encoder, run on a small
// deterministic mesh, must reproduce the checked-in index and chunks byte for byte, and the
// protocol reader must read that index and write back the same bytes. The web client's Node test
// (tests/web/golden_vectors.test.js) reads the same files through PatchIndex.js and the Draco
// decoder. Regenerate after a deliberate format change with
//   PATINA_REGENERATE_GOLDEN=1 build/tests/golden_vectors_test
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "hierarchy/hierarchy.h"
#include "hierarchy/model_writer.h"
#include "hierarchy/patch_encoder.h"
#include "patina/protocol/model_index.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using testsupport::readFile;

const fs::path kGolden = fs::path(PATINA_SOURCE_DIR) / "tests" / "golden";

// 32 x 24 quads; every coordinate and colour is exact in float, so no libm call shapes the bytes.
Mesh goldenMesh() {
  constexpr int kNx = 32, kNy = 24;
  Mesh mesh;
  mesh.origin = {1000.0, -250.0, 12.5};
  for (int y = 0; y <= kNy; ++y) {
    for (int x = 0; x <= kNx; ++x) {
      const float z = 0.25f * static_cast<float>((x * 7 + y * 3) % 5);
      mesh.positions.push_back({static_cast<float>(x), static_cast<float>(y), z});
      mesh.colors.push_back({static_cast<std::uint8_t>(x * 8), static_cast<std::uint8_t>(y * 8), 128, 255});
    }
  }
  auto id = [](int x, int y) { return static_cast<std::uint32_t>(y * (kNx + 1) + x); };
  for (int y = 0; y < kNy; ++y) {
    for (int x = 0; x < kNx; ++x) {
      mesh.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      mesh.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  }
  return mesh;
}

// The hierarchy of the golden model (the thread count does not change its bytes).
HierarchyOptions goldenOptions(int threads) {
  HierarchyOptions options;
  options.max_cell_triangles = 512;
  options.root_triangles = 256;
  options.threads = threads;
  return options;
}

// The golden model's "nodeTag" attribute of `node`: uint16, the node's id on every vertex, so the
// client test can tell that attribute ids map to the right data.
VertexAttribute nodeTag(const PatchNode& node) {
  VertexAttribute tag;
  tag.name = "nodeTag";
  tag.type = AttributeType::kUint16;
  tag.components = 1;
  for (std::size_t v = 0; v < node.vertexCount(); ++v) {
    tag.data.push_back(static_cast<std::uint8_t>(node.id & 0xff));
    tag.data.push_back(static_cast<std::uint8_t>(node.id >> 8));
  }
  tag.encoding = {{"encoding", "node-id"}};
  return tag;
}

// The golden model: the DAG of goldenMesh() with the nodeTag attribute on every node.
EncodedModel encodeGolden() {
  auto dag = buildPatchDag(goldenMesh(), goldenOptions(1));
  EXPECT_TRUE(dag.isOk()) << dag.status().toString();
  for (PatchNode& node : dag->nodes) node.attributes.push_back(nodeTag(node));
  PatchEncoding encoding;
  encoding.threads = 1;
  auto model = encodePatchDag(*dag, encoding, "mm");
  EXPECT_TRUE(model.isOk()) << model.status().toString();
  return std::move(model).value();
}

void writeFile(const fs::path& file, const std::string& bytes) {
  fs::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes;
}

TEST(GoldenVectors, encoderReproducesTheCheckedInIndexAndChunksByteForByte) {
  const EncodedModel model = encodeGolden();
  const std::string index = model.index.dump();
  if (std::getenv("PATINA_REGENERATE_GOLDEN") != nullptr) {
    fs::remove_all(kGolden / "nodes");
    writeFile(kGolden / "index.json", index);
    for (std::size_t id = 0; id < model.chunks.size(); ++id) {
      writeFile(kGolden / "nodes" / std::to_string(id), std::string(model.chunks[id].begin(), model.chunks[id].end()));
    }
    // The same model as a patina-model/2 folder, written by the worker's own writer.
    fs::remove_all(kGolden / "pack");
    ModelFileContents contents;
    contents.index = *protocol::ModelIndex::fromJson(model.index);
    contents.scene = nullptr;
    contents.chunks = &model.chunks;
    EXPECT_TRUE(writeModelFile(kGolden / "pack", contents).isOk());
  }
  ASSERT_TRUE(fs::is_regular_file(kGolden / "index.json")) << "see tests/golden/README.md to generate it";
  EXPECT_EQ(readFile(kGolden / "index.json"), index);
  std::size_t files = 0;
  for (const auto& entry : fs::directory_iterator(kGolden / "nodes")) files += entry.is_regular_file();
  ASSERT_EQ(files, model.chunks.size());
  for (std::size_t id = 0; id < model.chunks.size(); ++id) {
    const std::string expected(model.chunks[id].begin(), model.chunks[id].end());
    EXPECT_TRUE(readFile(kGolden / "nodes" / std::to_string(id)) == expected) << "chunk of node " << id << " differs";
  }
}

// The streamed pipeline (issue 20): the DAG's geometry in a spill, the attribute attached through
// forEachNode, the chunks streamed to a spill and published from it. The checked-in vectors were
// made by the in-memory code before streaming existed; every byte must still match.
TEST(GoldenVectors, theStreamedBuildEncodeAndPublishReproduceTheGoldenBytes) {
  HierarchyOptions options = goldenOptions(2);
  options.spill_nodes = true;
  auto dag = buildPatchDag(goldenMesh(), options);
  ASSERT_TRUE(dag.isOk()) << dag.status().toString();
  ASSERT_TRUE(dag->streamed());
  forEachNode(*dag, [](PatchNode& node) { node.attributes.push_back(nodeTag(node)); });
  PatchEncoding encoding;
  encoding.threads = 2;
  encoding.spill_chunks = true;
  auto model = encodePatchDag(*dag, encoding, "mm");
  ASSERT_TRUE(model.isOk()) << model.status().toString();
  ASSERT_NE(model->chunk_store, nullptr);
  EXPECT_EQ(model->index.dump(), readFile(kGolden / "index.json"));
  ASSERT_EQ(model->chunk_store->count(), model->index["nodes"].size());
  for (std::size_t id = 0; id < model->chunk_store->count(); ++id) {
    const std::vector<std::uint8_t> chunk = model->chunk_store->read(id);
    EXPECT_TRUE(readFile(kGolden / "nodes" / std::to_string(id)) == std::string(chunk.begin(), chunk.end()))
        << "chunk of node " << id << " differs";
  }
  const fs::path written = fs::path(::testing::TempDir()) / "golden-streamed-pack";
  fs::remove_all(written);
  ModelFileContents contents;
  contents.index = *protocol::ModelIndex::fromJson(model->index);
  contents.scene = nullptr;
  contents.chunk_store = model->chunk_store.get();
  ASSERT_TRUE(writeModelFile(written, contents).isOk());
  EXPECT_EQ(readFile(written / "index.json"), readFile(kGolden / "pack" / "index.json"));
  EXPECT_TRUE(readFile(written / "chunks.pack") == readFile(kGolden / "pack" / "chunks.pack"));
  fs::remove_all(written);
}

TEST(GoldenVectors, protocolReadsTheGoldenIndexAndWritesBackTheSameBytes) {
  const std::string text = readFile(kGolden / "index.json");
  auto index = protocol::ModelIndex::parse(text);
  ASSERT_TRUE(index.isOk()) << index.status().toString();
  EXPECT_EQ(index->toJson().dump(), text);
  EXPECT_GE(index->nodes.size(), 4u);
  EXPECT_EQ(index->finestTriangles(), 32u * 24u * 2u);
  EXPECT_EQ(index->triangles, 32u * 24u * 2u);
  ASSERT_NE(index->attribute("nodeTag"), nullptr);
  EXPECT_EQ(index->attribute("nodeTag")->type, "uint16");
  ASSERT_NE(index->attribute("color"), nullptr);
  std::uint64_t bytes = 0;
  for (const protocol::IndexNode& node : index->nodes) {
    EXPECT_EQ(fs::file_size(kGolden / "nodes" / std::to_string(node.id)), node.bytes);
    bytes += node.bytes;
  }
  EXPECT_EQ(bytes, index->totalBytes());
}

// patina-model/2 (tests/golden/pack/): the writer's index is the /1 index plus "format", "pack" and
// node offsets, and its pack is every golden chunk back to back at those offsets.
TEST(GoldenVectors, packWriterReproducesTheCheckedInPackIndexAndPack) {
  const EncodedModel model = encodeGolden();
  const fs::path written = fs::path(::testing::TempDir()) / "golden-pack";
  fs::remove_all(written);
  ModelFileContents contents;
  contents.index = *protocol::ModelIndex::fromJson(model.index);
  contents.scene = nullptr;
  contents.chunks = &model.chunks;
  ASSERT_TRUE(writeModelFile(written, contents).isOk());
  ASSERT_TRUE(fs::is_regular_file(kGolden / "pack" / "index.json")) << "see tests/golden/README.md to generate it";
  EXPECT_EQ(readFile(written / "index.json"), readFile(kGolden / "pack" / "index.json"));
  EXPECT_TRUE(readFile(written / "chunks.pack") == readFile(kGolden / "pack" / "chunks.pack"));
  fs::remove_all(written);

  const std::string pack = readFile(kGolden / "pack" / "chunks.pack");
  auto index = protocol::ModelIndex::parse(readFile(kGolden / "pack" / "index.json"));
  ASSERT_TRUE(index.isOk()) << index.status().toString();
  EXPECT_EQ(index->format, "patina-model/2");
  EXPECT_EQ(index->pack, "chunks.pack");
  EXPECT_EQ(index->toJson().dump(), readFile(kGolden / "pack" / "index.json"));
  ASSERT_EQ(index->nodes.size(), model.chunks.size());
  for (const protocol::IndexNode& node : index->nodes) {
    ASSERT_TRUE(node.offset.has_value()) << "node " << node.id;
    EXPECT_TRUE(pack.substr(*node.offset, node.bytes) == readFile(kGolden / "nodes" / std::to_string(node.id)))
        << "node " << node.id << " in the pack differs from its /1 chunk";
  }
  EXPECT_EQ(pack.size(), index->totalBytes());
}

}  // namespace
}  // namespace patina::bake
