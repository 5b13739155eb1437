// PLY reader (Turk's format as written by scanners, MeshLab, VCG and Nexus): ASCII and binary
// little-/big-endian; any scalar or list count/index types; `face` lists (polygons are fan
// triangulated) and `tristrips` lists (-1 restarts, alternating winding); per-vertex normals
// (nx, ny, nz) and colours (red, green, blue[, alpha]) kept; other elements and properties
// skipped. Safe for untrusted input: every count is checked against the bytes present before
// memory is reserved, and errors name the element and its 0-based number.
#pragma once

#include <string>
#include <string_view>

#include "ingest/parsed_mesh.h"

namespace patina::bake {

// `bytes` must start with "ply". `name` prefixes every message ("<name>: face 7: ...").
protocol::StatusOr<ParsedMesh> readPly(std::string_view bytes, const std::string& name,
                                       const ReadOptions& options = {});

}  // namespace patina::bake
