// ingest: the first stage. Reads and validates the uploaded mesh (ingest/ingest.h) into the
// full-resolution Mesh every later stage works on. A mesh without normals gets the area-weighted
// ones (computeVertexNormals): buildHierarchy stores them in the chunks, and the colour and
// lighting stages shade with the same normals.
#include "ingest/ingest.h"
#include "hierarchy/hierarchy.h"

#include "stages/stages.h"

namespace patina::bake {

nlohmann::json ingestStage(BakeState& state, const StageContext& context) {
  auto result = ingestMesh(state.inputs->mesh);
  if (!result.isOk()) throw StageError(result.status());
  state.mesh = std::move(result->mesh);
  if (!state.mesh.hasNormals()) state.mesh.normals = computeVertexNormals(state.mesh);
  state.ingest_report = result->report.toJson();
  context.progress(1.0);
  return state.ingest_report;
}

}  // namespace patina::bake
