// One mesh as a binary glTF 2.0 file (GLB) with KHR_draco_mesh_compression (issue 16: exports;
// docs/export.md says what every member means). Written by hand (nlohmann-json for the JSON chunk,
// libdraco's encoder for the one primitive's geometry): a GLB is a 12-byte header and two chunks,
// and the Draco extension needs nothing a glTF library adds, so no further dependency.
//
// The glTF scene has one node: `rotation` turns the model's up into glTF's +Y and `translation`
// is the model's double-precision origin in metres (rotated), so the float positions of the mesh
// stay small. Positions are metres (glTF's unit), quantised by Draco on the model's own grid
// (scaled to metres), so they are what the patches store. Attributes: POSITION, NORMAL, COLOR_0
// (linear RGB from the baked sRGB colour) and the baked values as application-specific
// attributes `_COVERAGE`, `_AO`, `_SH0`..`_SH8`, `_DEVIATION` (metres, NaN: no match).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "export/cut_mesh.h"
#include "patina/protocol/model_index.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct GlbFrame {
  double metres_per_unit = 0.001;
  std::array<double, 4> rotation{0, 0, 0, 1};  // x, y, z, w: model frame -> glTF frame
  std::array<double, 3> translation{0, 0, 0};  // metres, glTF frame
  // The Draco quantisation grid of positions, in the mesh's frame and units (model units relative
  // to the origin): the index's `grid`.
  protocol::IndexGrid grid;
  int normal_bits = 10;
  int draco_speed = 3;  // 0 (smallest) .. 10 (fastest)
};

// The frame of a published version's exports: metres from its units, rotation from its `up`
// (index member; absent: +y), translation from its origin. invalidArgument for unknown units.
protocol::StatusOr<GlbFrame> exportFrame(const protocol::ModelIndex& index);

struct GlbResult {
  std::string bytes;  // the .glb file
  std::uint64_t triangles = 0;
  std::uint64_t vertices = 0;                        // after Draco (its point count)
  std::array<double, 3> min{0, 0, 0}, max{0, 0, 0};  // POSITION accessor bounds (metres, mesh frame)
};

// Encodes `mesh` as a GLB in `frame`; `extras` becomes asset.extras. internal for a Draco
// failure (with its message).
protocol::StatusOr<GlbResult> encodeGlb(const CutMesh& mesh, const GlbFrame& frame, const nlohmann::json& extras);

// The `asset.extras.patina.attributes` description of what `mesh` carries (docs/export.md).
nlohmann::json glbAttributeNotes(const CutMesh& mesh);

}  // namespace patina::bake
