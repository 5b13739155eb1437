// The model index (DESIGN.md "HTTP API v1", GET {index}; "Chunks"): the patch DAG of one published
// version and the attributes its chunks carry. The bake worker builds it
// (bake-worker/src/hierarchy/patch_encoder.cpp) and stores it in the model file's meta 'index'
// (model_file_format.h); the server serves those bytes and reads its totals; the web client parses
// it (web-client/src/core/PatchIndex.js). tests/golden/ holds an index and its chunks both sides
// read.
//
//   {"version": 1, "format": "patina-model/1", "units": "mm", "origin": [x,y,z],
//    "bounds": {"min": [x,y,z], "max": [x,y,z]},
//    "grid": {"bits", "origin": [x,y,z], "range", "step"},
//    "attributes": [{"name", "dracoId", "type", "components", ...encoding}],
//    "roots": [0], "triangles": N,
//    "nodes": [{"id", "level", "error", "sphere": [x,y,z,r], "triangles", "vertices", "bytes",
//               "url", "children": [...], "patches": [{"child": id|null, "triangles", "offset", "size"}]}],
//    ...extensions}
//
// A patina-model/2 index (model_file_format.h) has "format": "patina-model/2", "pack": the chunk
// pack's URL relative to the index, and each node an "offset" (its chunk's first byte in the pack;
// "bytes" is its size). A patina-model/1 index has neither.
//
// Extensions are further top-level members a bake stage adds (encodeSky's "sky"); they are kept
// as JSON, by name. An attribute's members beyond the four common ones are its encoding
// (protocol/README.md, one section per attribute). fromJson is safe for untrusted input: every
// rejection names the JSON path (`index.nodes[1].patches[0].offset: ...`).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/protocol/model_file_format.h"
#include "patina/protocol/status.h"

namespace patina::protocol {

inline constexpr int kModelIndexVersion = 1;
inline constexpr std::uint32_t kMaxNodeVertices = 65535;  // 16-bit indices

struct IndexAttribute {
  std::string name;
  std::uint32_t draco_id = 0;                          // the Draco unique id in every patch bitstream
  std::string type;                                    // int8, uint8, int16, uint16, int32, uint32, float32
  int components = 1;                                  // [1, 16]
  nlohmann::json encoding = nlohmann::json::object();  // every other member
};

struct IndexPatch {
  std::optional<std::uint32_t> child;  // nullopt: the sink (the finest level)
  std::uint64_t triangles = 0;
  std::uint64_t offset = 0;  // in the node's chunk
  std::uint64_t size = 0;
};

struct IndexNode {
  std::uint32_t id = 0;
  int level = 0;
  double error = 0;                          // model units, >= 0
  std::array<double, 4> sphere{0, 0, 0, 0};  // x, y, z, r (r >= 0), relative to `origin`
  std::uint64_t triangles = 0;               // = the sum of the patches' triangles
  std::uint32_t vertices = 0;                // <= kMaxNodeVertices
  std::uint64_t bytes = 0;                   // the chunk's size
  std::string url;                           // relative to the index ("nodes/<id>")
  std::vector<std::uint32_t> children;
  std::vector<IndexPatch> patches;      // back to back in the chunk, in order
  std::optional<std::uint64_t> offset;  // patina-model/2: the chunk's first byte in the pack
};

struct IndexGrid {
  int bits = 16;
  std::array<double, 3> origin{0, 0, 0};
  double range = 1;
  double step = 0;
};

struct ModelIndex {
  int version = kModelIndexVersion;
  std::string format = kModelFileFormat;  // kModelFileFormat or kModelPackFormat
  std::string pack;                       // patina-model/2: the pack's URL relative to the index
  std::string units = "mm";
  std::array<double, 3> origin{0, 0, 0};
  std::array<double, 3> bounds_min{0, 0, 0};
  std::array<double, 3> bounds_max{0, 0, 0};
  IndexGrid grid;
  std::vector<IndexAttribute> attributes;
  std::vector<std::uint32_t> roots;
  std::uint64_t triangles = 0;  // of the input mesh
  std::vector<IndexNode> nodes;
  nlohmann::json extensions = nlohmann::json::object();

  const IndexAttribute* attribute(std::string_view name) const;
  // Sum of the nodes' chunk bytes.
  std::uint64_t totalBytes() const;
  // Triangles of the finest cut (the patches that point to the sink).
  std::uint64_t finestTriangles() const;
  // The attributes array alone, as in the document.
  nlohmann::json attributesJson() const;

  nlohmann::json toJson() const;
  // Checks the document and the DAG: known version and format, node ids 0..n-1 in order,
  // children and roots exist, patch children among the node's children, patches within the
  // chunk without overlap, triangle sums; for patina-model/2 a non-empty relative "pack" and
  // every node's "offset", the nodes' pack ranges without overlap. `path` names the document in
  // messages.
  static StatusOr<ModelIndex> fromJson(const nlohmann::json& document, const std::string& path = "index");
  static StatusOr<ModelIndex> parse(std::string_view text, const std::string& path = "index");
};

}  // namespace patina::protocol
