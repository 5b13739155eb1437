// Wavefront OBJ reader: `v x y z [w]` (and MeshLab's `v x y z r g b` vertex colours), `vn`,
// `vt`, and `f` with the v, v/vt, v//vn and v/vt/vn corner forms, negative (relative) indices,
// polygons fan triangulated, `mtllib` and `usemtl` (ParsedMesh::texturing: each face's material
// and corner texture coordinates; ingest reads the MTL files and their map_Kd textures). Groups,
// objects, smoothing groups, lines, points and free-form statements are ignored. Normals are
// kept when every face corner names one.
// Safe for untrusted input; errors are "<name>: line <n>: <reason>" with 1-based lines.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ingest/parsed_mesh.h"

namespace patina::bake {

protocol::StatusOr<ParsedMesh> readObj(std::string_view bytes, const std::string& name,
                                       const ReadOptions& options = {});

// True when the first statement of `bytes` (skipping blank and comment lines) is an OBJ one.
bool looksLikeObj(std::string_view bytes);

// One `newmtl` of an MTL file: its name, the diffuse texture (`map_Kd`, the last token of the
// statement, options before it skipped; "" when none) with the line naming it, and the diffuse
// reflectance `Kd r [g b]` (linear RGB; one value is grey, as the MTL spec says; `Kd xyz x [y z]`
// is CIE XYZ, converted to linear sRGB) with its line. The spec multiplies map_Kd by Kd; a
// material with Kd and no map_Kd has the flat colour Kd.
struct MtlMaterial {
  std::string name;
  std::string map_kd;
  std::uint64_t map_kd_line = 0;
  std::array<float, 3> kd{1.0f, 1.0f, 1.0f};
  bool has_kd = false;
  std::uint64_t kd_line = 0;
};

// Parses an MTL file (only what colour needs: newmtl, Kd and map_Kd). Errors name the line:
// a Kd value that is not a finite number >= 0, `Kd spectral` (a reflectance curve file, not
// read), Kd or map_Kd before any newmtl.
protocol::StatusOr<std::vector<MtlMaterial>> readMtl(std::string_view bytes, const std::string& name);

}  // namespace patina::bake
