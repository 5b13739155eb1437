// The model index (protocol/model_index.h): the encoder writes it, server and client read it.
#include "patina/protocol/model_index.h"

#include <gtest/gtest.h>

namespace patina::protocol {
namespace {

using nlohmann::json;

// A root (node 0) refined by one finer node (node 1) that points to the sink.
json twoNodeIndex() {
  return {{"version", 1},
          {"format", "patina-model/1"},
          {"units", "mm"},
          {"origin", {10.0, 20.0, 30.0}},
          {"bounds", {{"min", {0.0, 0.0, 0.0}}, {"max", {1.0, 2.0, 3.0}}}},
          {"grid", {{"bits", 16}, {"origin", {0.0, 0.0, 0.0}}, {"range", 3.0}, {"step", 3.0 / 65535}}},
          {"attributes",
           {{{"name", "position"},
             {"dracoId", 0},
             {"type", "float32"},
             {"components", 3},
             {"quantization", {{"bits", 16}}}},
            {{"name", "ao"},
             {"dracoId", 2},
             {"type", "uint8"},
             {"components", 1},
             {"encoding", "unorm8"},
             {"scale", 1.0 / 255}}}},
          {"roots", {0}},
          {"triangles", 40},
          {"nodes",
           {{{"id", 0},
             {"level", 1},
             {"error", 0.5},
             {"sphere", {0.5, 1.0, 1.5, 2.0}},
             {"triangles", 10},
             {"vertices", 8},
             {"bytes", 300},
             {"url", "nodes/0"},
             {"children", {1}},
             {"patches", {{{"child", 1}, {"triangles", 10}, {"offset", 0}, {"size", 300}}}}},
            {{"id", 1},
             {"level", 0},
             {"error", 0.0},
             {"sphere", {0.5, 1.0, 1.5, 1.9}},
             {"triangles", 40},
             {"vertices", 30},
             {"bytes", 900},
             {"url", "nodes/1"},
             {"children", json::array()},
             {"patches",
              {{{"child", nullptr}, {"triangles", 25}, {"offset", 0}, {"size", 500}},
               {{"child", nullptr}, {"triangles", 15}, {"offset", 500}, {"size", 400}}}}}}},
          {"sky", {{"basis", "sh-real-orthonormal"}}}};
}

std::string messageFor(const json& doc) { return ModelIndex::fromJson(doc).status().message(); }

TEST(ModelIndex, readsEveryMemberAndWritesTheSameDocument) {
  auto index = ModelIndex::fromJson(twoNodeIndex());
  ASSERT_TRUE(index.isOk()) << index.status().toString();
  EXPECT_EQ(index->units, "mm");
  EXPECT_EQ(index->grid.bits, 16);
  ASSERT_EQ(index->nodes.size(), 2u);
  EXPECT_EQ(index->nodes[0].patches[0].child, std::optional<std::uint32_t>(1));
  EXPECT_FALSE(index->nodes[1].patches[1].child.has_value());
  EXPECT_EQ(index->attribute("ao")->encoding["encoding"], "unorm8");
  EXPECT_EQ(index->attribute("sunmask"), nullptr);
  EXPECT_EQ(index->extensions["sky"]["basis"], "sh-real-orthonormal");
  EXPECT_EQ(index->totalBytes(), 1200u);
  EXPECT_EQ(index->finestTriangles(), 40u);
  EXPECT_EQ(index->toJson(), twoNodeIndex());
  EXPECT_EQ(index->toJson().dump(), twoNodeIndex().dump());
  EXPECT_EQ(index->attributesJson(), twoNodeIndex()["attributes"]);
}

TEST(ModelIndex, refusesOtherVersionsAndFormats) {
  json doc = twoNodeIndex();
  doc["version"] = 2;
  auto v2 = ModelIndex::fromJson(doc);
  EXPECT_EQ(v2.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(v2.status().message(), "index.version: version 2 is not supported (this build reads version 1)");
  doc = twoNodeIndex();
  doc["format"] = "nexus/4";
  EXPECT_EQ(messageFor(doc), "index.format: 'nexus/4' is not patina-model/1 or patina-model/2");
  EXPECT_EQ(ModelIndex::parse("{").status().message(), "index: not valid JSON");
}

// twoNodeIndex() as patina-model/2: node 0's 300 bytes then node 1's 900 in "chunks.pack".
json twoNodePackIndex() {
  json doc = twoNodeIndex();
  doc["format"] = "patina-model/2";
  doc["pack"] = "chunks.pack";
  doc["nodes"][0]["offset"] = 0;
  doc["nodes"][1]["offset"] = 300;
  return doc;
}

TEST(ModelIndex, readsAPackIndexAndWritesTheSameDocument) {
  const json doc = twoNodePackIndex();
  auto index = ModelIndex::fromJson(doc);
  ASSERT_TRUE(index.isOk()) << index.status().toString();
  EXPECT_EQ(index->format, "patina-model/2");
  EXPECT_EQ(index->pack, "chunks.pack");
  EXPECT_EQ(index->nodes[1].offset, std::optional<std::uint64_t>(300));
  EXPECT_FALSE(index->extensions.contains("pack"));
  EXPECT_EQ(index->toJson(), doc);
}

TEST(ModelIndex, packIndexRejectsMissingOffsetsOverlapsAndPacksOutsideTheFolder) {
  json doc = twoNodePackIndex();
  doc["nodes"][1].erase("offset");
  EXPECT_EQ(messageFor(doc), "index.nodes[1].offset: missing");
  doc = twoNodePackIndex();
  doc["nodes"][1]["offset"] = 299;
  EXPECT_EQ(messageFor(doc), "index.nodes[1].offset: overlaps node 0 (which ends at byte 300 of the pack)");
  doc = twoNodePackIndex();
  doc["nodes"][0]["offset"] = 1200;  // after node 1: allowed, in any order
  EXPECT_TRUE(ModelIndex::fromJson(doc).isOk());
  doc["nodes"][0]["offset"] = UINT64_MAX;
  EXPECT_EQ(messageFor(doc), "index.nodes[0].offset: offset + bytes overflows 64 bits");
  doc = twoNodePackIndex();
  doc.erase("pack");
  EXPECT_EQ(messageFor(doc), "index.pack: missing");
  for (const char* pack : {"", "/data/chunks.pack", "../1/chunks.pack", "https://cdn/x.pack", "a/../../b"}) {
    doc["pack"] = pack;
    EXPECT_EQ(messageFor(doc), std::string("index.pack: '") + pack + "' is not a relative path below the index");
  }
  // A patina-model/1 index has no offsets.
  doc = twoNodeIndex();
  doc["nodes"][0]["offset"] = 0;
  EXPECT_EQ(ModelIndex::fromJson(doc).status().code(), StatusCode::kInvalidArgument);
}

TEST(ModelIndex, rejectsMalformedNodesNamingThePath) {
  json doc = twoNodeIndex();
  doc["nodes"][1].erase("sphere");
  EXPECT_EQ(messageFor(doc), "index.nodes[1].sphere: missing");
  doc = twoNodeIndex();
  doc["nodes"][1]["vertices"] = 70000;
  EXPECT_EQ(messageFor(doc), "index.nodes[1].vertices: must be an integer in [0, 65535], got 70000");
  doc = twoNodeIndex();
  doc["nodes"][0]["sphere"] = {1, 2, 3};
  EXPECT_EQ(messageFor(doc), "index.nodes[0].sphere: must be 4 finite numbers, got [1,2,3]");
  doc = twoNodeIndex();
  doc["nodes"][0]["colour"] = 1;
  EXPECT_EQ(
      messageFor(doc),
      "index.nodes[0].colour: unknown field (expected one of id, level, error, sphere, triangles, vertices, bytes, "
      "url, children, patches)");
  doc = twoNodeIndex();
  doc["nodes"][1]["id"] = 7;
  EXPECT_EQ(messageFor(doc), "index.nodes[1].id: is 7, expected 1 (ids are positions)");
  doc = twoNodeIndex();
  doc["nodes"][0]["children"] = {5};
  doc["nodes"][0]["patches"][0]["child"] = 5;
  EXPECT_EQ(messageFor(doc), "index.nodes[0].children: node 5 does not exist");
}

TEST(ModelIndex, rejectsPatchesOutsideTheirChunk) {
  json doc = twoNodeIndex();
  doc["nodes"][1]["patches"][1]["offset"] = 400;
  EXPECT_EQ(messageFor(doc), "index.nodes[1].patches[1].offset: overlaps the previous patch (which ends at byte 500)");
  doc = twoNodeIndex();
  doc["nodes"][1]["patches"][1]["size"] = 401;
  EXPECT_EQ(messageFor(doc), "index.nodes[1].patches[1]: ends past the chunk's 900 bytes");
  doc = twoNodeIndex();
  doc["nodes"][0]["patches"][0]["child"] = 0;
  EXPECT_EQ(messageFor(doc), "index.nodes[0].patches[0].child: node 0 is not among the node's children");
  doc = twoNodeIndex();
  doc["nodes"][0]["patches"][0]["child"] = "1";
  EXPECT_EQ(messageFor(doc), "index.nodes[0].patches[0].child: must be null (the sink) or a node id, got \"1\"");
  doc = twoNodeIndex();
  doc["nodes"][1]["triangles"] = 41;
  EXPECT_EQ(messageFor(doc), "index.nodes[1].triangles: is 41, but the patches hold 40");
  doc = twoNodeIndex();
  doc["nodes"][1]["patches"] = json::array();
  EXPECT_EQ(messageFor(doc), "index.nodes[1].patches: a node has at least one patch");
}

TEST(ModelIndex, rejectsMalformedAttributes) {
  json doc = twoNodeIndex();
  doc["attributes"][1]["type"] = "float64";
  EXPECT_EQ(
      messageFor(doc),
      "index.attributes[1].type: must be one of int8, uint8, int16, uint16, int32, uint32, float32, got \"float64\"");
  doc = twoNodeIndex();
  doc["attributes"][1]["name"] = "position";
  EXPECT_EQ(messageFor(doc), "index.attributes[1].name: duplicate attribute \"position\"");
  doc = twoNodeIndex();
  doc["attributes"][1]["dracoId"] = 0;
  EXPECT_EQ(messageFor(doc), "index.attributes[1].dracoId: duplicate Draco id 0");
  doc = twoNodeIndex();
  doc["attributes"][1]["components"] = 17;
  EXPECT_EQ(messageFor(doc), "index.attributes[1].components: must be an integer in [1, 16], got 17");
  doc = twoNodeIndex();
  doc["attributes"].erase(0);
  EXPECT_EQ(messageFor(doc), "index.attributes: has no \"position\" attribute");
  doc = twoNodeIndex();
  doc["roots"] = {3};
  EXPECT_EQ(messageFor(doc), "index.roots[0]: node 3 does not exist");
}

}  // namespace
}  // namespace patina::protocol
