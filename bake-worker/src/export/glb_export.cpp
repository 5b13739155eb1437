// The GLB of a cut: see glb_export.h.
#include "export/glb_export.h"

#include <chrono>
#include <cmath>

#include "export/cut_mesh.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/model_index.h"

#ifndef PATINA_VERSION
#define PATINA_VERSION "unknown"
#endif

namespace patina::bake {

using nlohmann::json;
using protocol::Status;
using protocol::StatusOr;

json exportProvenance(const json& given) {
  json out = given.is_object() ? given : json::object();
  out["patinaVersion"] = PATINA_VERSION;
  return out;
}

StatusOr<GlbExport> exportCutGlb(const std::filesystem::path& model, double error, const json& provenance, int threads,
                                 int draco_speed) {
  if (!(error >= 0) || !std::isfinite(error))
    return protocol::invalidArgument("error: must be a finite number >= 0 (model units)");
  const auto started = std::chrono::steady_clock::now();
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<catalog::ModelFile> file, catalog::ModelFile::open(model));
  auto parsed = protocol::ModelIndex::parse(file->indexJson());
  if (!parsed.isOk()) return Status(parsed.status().code(), model.string() + ": " + parsed.status().message());
  const protocol::ModelIndex& index = *parsed;
  auto frame = exportFrame(index);
  if (!frame.isOk()) return Status(frame.status().code(), model.string() + ": " + frame.status().message());
  frame->draco_speed = draco_speed;
  const protocol::ModelCut cut = protocol::cutAtError(index, error);
  PATINA_ASSIGN_OR_RETURN(CutMesh mesh, decodeCut(*file, index, cut.patches, model.string(), threads));
  const auto decoded = std::chrono::steady_clock::now();

  json patina = exportProvenance(provenance);
  patina["units"] = index.units;
  patina["metresPerUnit"] = frame->metres_per_unit;
  patina["origin"] = index.origin;
  if (auto up = index.extensions.find("up"); up != index.extensions.end()) patina["up"] = *up;
  json scene = json::parse(file->sceneJson(), nullptr, false);
  if (!scene.is_discarded()) patina["scene"] = scene;
  patina["cut"] = {{"requestedError", error},
                   {"error", cut.error},
                   {"errorMetres", cut.error * frame->metres_per_unit},
                   {"triangles", cut.triangles},
                   {"patches", cut.patches.size()},
                   {"finestTriangles", index.finestTriangles()}};
  patina["attributes"] = glbAttributeNotes(mesh);
  PATINA_ASSIGN_OR_RETURN(GlbResult glb, encodeGlb(mesh, *frame, {{"patina", patina}}));
  const auto encoded = std::chrono::steady_clock::now();
  GlbExport out;
  out.glb = std::move(glb);
  out.requested_error = error;
  out.cut_error = cut.error;
  out.patches = cut.patches.size();
  out.decode_seconds = std::chrono::duration<double>(decoded - started).count();
  out.encode_seconds = std::chrono::duration<double>(encoded - decoded).count();
  return out;
}

}  // namespace patina::bake
