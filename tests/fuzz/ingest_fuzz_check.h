// Shared by the mesh-reader fuzz targets: what must hold for any input a reader accepts, and
// the rest of ingest (weld, drops, edge census, origin) run over it.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "ingest/ingest.h"
#include "ingest/parsed_mesh.h"

namespace patina::bake::fuzz {

inline void checkParsed(const protocol::StatusOr<ParsedMesh>& r) {
  if (!r.isOk()) {
    if (r.status().message().empty()) std::abort();  // every rejection says why
    return;
  }
  const Mesh& m = r->mesh;
  for (const Triangle& t : m.triangles) {
    for (std::uint32_t v : t) {
      if (v >= m.positions.size()) std::abort();
    }
  }
  if (m.hasNormals() && m.normals.size() != m.positions.size()) std::abort();
  if (m.hasColors() && m.colors.size() != m.positions.size()) std::abort();
  for (const Vec3f& p : m.positions) {
    if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) std::abort();
  }
}

inline void checkIngest(std::string_view bytes, const std::string& name) {
  auto r = ingestMeshBytes(bytes, name);
  if (!r.isOk()) return;
  const Mesh& m = r->mesh;
  if (m.triangles.empty()) std::abort();  // "no triangles" is an error, not an empty mesh
  for (const Triangle& t : m.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) std::abort();
    for (std::uint32_t v : t) {
      if (v >= m.positions.size()) std::abort();
    }
  }
  (void)r->report.toJson().dump();
}

}  // namespace patina::bake::fuzz
