// STL reader, ASCII (`solid ... facet normal ... outer loop vertex x y z ... endsolid`) and
// binary (80-byte header, uint32 count, 50 bytes per triangle). STL is a triangle soup: every
// triangle gets its own three vertices here (ParsedMesh::is_soup) and ingest welds them.
// Facet normals are ignored (they are recomputed from the geometry when needed).
// Safe for untrusted input; errors name "triangle <n>" (binary, 0-based) or "line <n>" (ASCII).
#pragma once

#include <string>
#include <string_view>

#include "ingest/parsed_mesh.h"

namespace patina::bake {

// Binary STL is recognised by its size (84 + 50 * count == file size) or, when `named_stl`
// (the file name ends in .stl), by being at least 84 bytes long; ASCII by "solid" + "facet".
bool looksLikeBinaryStl(std::string_view bytes, bool named_stl);
bool looksLikeAsciiStl(std::string_view bytes);

protocol::StatusOr<ParsedMesh> readBinaryStl(std::string_view bytes, const std::string& name,
                                             const ReadOptions& options = {});
protocol::StatusOr<ParsedMesh> readAsciiStl(std::string_view bytes, const std::string& name,
                                            const ReadOptions& options = {});

}  // namespace patina::bake
