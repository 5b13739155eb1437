// The triangles and baked attributes of one cut of a published version (issue 16: exports),
// decoded from its model file (patina-model/1 or /2) as one indexed mesh: the patches the cut
// draws (protocol/model_export.h cutAtError, or one node's patches for a 3D Tiles tile), their
// vertices merged where two patches repeat the same vertex (a patch border: bit-identical position
// on the global grid and the same baked values), so the mesh is as connected as the scan.
// Positions are model units relative to the index's `origin`; attributes are decoded to their
// values (protocol/README.md "Per-vertex attribute encodings").
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/model_index.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct CutMesh {
  std::vector<Vec3f> positions;  // model units, relative to the index's origin
  std::vector<Vec3f> normals;    // unit, model frame
  std::vector<Rgba8> colors;     // the `color` attribute (sRGB8 + coverage), empty when none
  std::vector<float> ao;         // [0, 1], empty when none
  int sh_components = 0;         // 0 (none), 4 or 9
  std::vector<float> sh;         // t_j, vertex-major, sh_components per vertex
  std::vector<float> deviation;  // model units; NaN: no match; empty when none
  std::vector<Triangle> triangles;
  std::uint64_t patches = 0;
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};  // bounds of `positions`
};

// Decodes `patches` of `file` (whose parsed index is `index`) on up to `threads` threads (0:
// every core; the result is the same on any count). Errors name `where` (the file) and the patch:
// "<where>: node 3 patch 0: <reason>".
protocol::StatusOr<CutMesh> decodeCut(catalog::ModelFile& file, const protocol::ModelIndex& index,
                                      const std::vector<protocol::CutPatch>& patches, const std::string& where,
                                      int threads = 0);

}  // namespace patina::bake
