// Chunks (DESIGN.md "Chunks", a contract): a node's chunk is the concatenation of standalone
// Draco bitstreams, one per patch, in the order of the node's patches. Every bitstream has the
// same attributes with the same Draco unique ids, listed in the index `attributes` array:
//   position  float32 x3 on ONE global grid for the model: positions are pre-quantized
//             (snapToGrid) and encoded with Draco's explicit quantization on the same origin
//             and range (`bits` bits), so a border vertex shared by several nodes decodes to
//             bit-identical floats in all of them; decoders read float32, relative to the
//             index `origin` (world = origin + position, in double).
//   normal    float32 x3, Draco octahedral quantization (`bits`).
//   color     uint8 x4 (sRGB + alpha), lossless, when the input has colours and no bake stage
//             attached its own "color".
//   <name>    every VertexAttribute a bake stage attached, lossless in its declared type, with
//             its `encoding` members merged into the index entry.
// Decodable by Google's reference `draco_decoder` and by draco3d in the browser.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct PatchEncoding {
  int position_bits = 16;  // 10..30
  int normal_bits = 10;    // 4..30 (octahedral)
  int draco_level = 7;     // 0..10; Draco encoder/decoder speed = 10 - level
  int threads = 0;         // 0 = all cores
  // Streamed output (issue 20): each node's chunk goes to an anonymous file in chunk_dir (empty:
  // $TMPDIR, else /tmp) as soon as it is encoded (EncodedModel::chunk_store) instead of memory.
  bool spill_chunks = false;
  std::filesystem::path chunk_dir;
  std::function<void(double)> on_progress;  // fraction of nodes encoded, from worker threads
  std::function<bool()> cancelled;          // true stops the encode: kFailedPrecondition("bake cancelled")
};

// The model-wide position grid: quantized q = round((p - origin) / step), step = range / (2^bits - 1).
struct PositionGrid {
  std::array<float, 3> origin{0, 0, 0};  // relative to the mesh origin
  float range = 1;                       // the largest bounding-box extent
  int bits = 16;
  double step() const { return static_cast<double>(range) / static_cast<double>((1u << bits) - 1u); }
};

// The grid cell of a position: q = round((p - origin) / step) in double, clamped to
// [0, 2^bits - 1]. This is the model's quantization; Draco only ever sees grid points.
std::array<std::int32_t, 3> quantizePosition(const PositionGrid& grid, const Vec3f& p);

// The grid point of p's cell as Draco dequantizes it (origin + float(q) * (range / (2^bits - 1)),
// in float). encodePatchDag hands these to Draco, whose explicit quantization with the same
// origin and range maps them back to exactly q.
Vec3f snapToGrid(const PositionGrid& grid, const Vec3f& p);

// The grid covering every vertex of every node (of the finest level: every other vertex is one of
// them), from dag.finest_bounds when the builder set them.
PositionGrid positionGridFor(const PatchDag& dag, int bits);

struct EncodedModel {
  std::vector<std::vector<std::uint8_t>> chunks;  // by node id (empty with spill_chunks)
  std::shared_ptr<RecordStore> chunk_store;       // by node id (with spill_chunks)
  // The model index (protocol/model_index.h: protocol::ModelIndex, built as that type and
  // written with its toJson); urls are "nodes/<id>". Later stages add extensions (encodeSky's
  // "sky") to this JSON before publish.
  nlohmann::json index;
  double seconds = 0;
  std::uint64_t bytes = 0;
};

// Encodes every patch of every node; a streamed DAG (PatchDag::geometry) is read back one node per
// thread, and the chunks are the same bytes either way. Errors: kInvalidArgument for out-of-range options or node
// attributes that differ between nodes / have the wrong data size; kInternal when Draco fails;
// kFailedPrecondition("bake cancelled") when encoding.cancelled() says so.
protocol::StatusOr<EncodedModel> encodePatchDag(const PatchDag& dag, const PatchEncoding& encoding,
                                                const std::string& units);

}  // namespace patina::bake
