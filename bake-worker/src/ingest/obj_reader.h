// Wavefront OBJ reader: `v x y z [w]` (and MeshLab's `v x y z r g b` vertex colours), `vn`,
// `vt`, and `f` with the v, v/vt, v//vn and v/vt/vn corner forms, negative (relative) indices,
// polygons fan triangulated. Groups, objects, smoothing groups, materials, lines, points and
// free-form statements are ignored. Normals are kept when every face corner names one.
// Safe for untrusted input; errors are "<name>: line <n>: <reason>" with 1-based lines.
#pragma once

#include <string>
#include <string_view>

#include "ingest/parsed_mesh.h"

namespace patina::bake {

protocol::StatusOr<ParsedMesh> readObj(std::string_view bytes, const std::string& name,
                                       const ReadOptions& options = {});

// True when the first statement of `bytes` (skipping blank and comment lines) is an OBJ one.
bool looksLikeObj(std::string_view bytes);

}  // namespace patina::bake
