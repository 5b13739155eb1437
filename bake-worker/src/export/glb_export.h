// The GLB export of one published version (issue 16; DESIGN.md "Inspection tools",
// GET /api/models/{id}/export.glb?error=E): the cut of its patch DAG at geometric error E
// (protocol/model_export.h cutAtError), decoded from its model file (cut_mesh.h) and written as one
// Draco-compressed GLB (glb_writer.h). docs/export.md describes the file.
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

#include "export/glb_writer.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct GlbExport {
  GlbResult glb;
  double requested_error = 0;  // model units
  double cut_error = 0;        // the largest error the cut draws (model units)
  std::uint64_t patches = 0;
  double decode_seconds = 0, encode_seconds = 0;
};

// `provenance` (model id, version, whatever the caller knows) goes into asset.extras.patina with
// the units, the scene, the cut and the Patina version. Errors name the model file.
protocol::StatusOr<GlbExport> exportCutGlb(const std::filesystem::path& model, double error,
                                           const nlohmann::json& provenance, int threads = 0, int draco_speed = 3);

// The provenance every export carries: {"patinaVersion": ...} merged with `given`.
nlohmann::json exportProvenance(const nlohmann::json& given);

}  // namespace patina::bake
