// ingest: the first stage. Reads and validates the uploaded mesh (ingest/ingest.h) into the
// full-resolution Mesh every later stage works on.
#include "ingest/ingest.h"

#include "stages/stages.h"

namespace patina::bake {

nlohmann::json ingestStage(BakeState& state, const StageContext& context) {
  auto result = ingestMesh(state.inputs->mesh);
  if (!result.isOk()) throw StageError(result.status());
  state.mesh = std::move(result->mesh);
  state.ingest_report = result->report.toJson();
  context.progress(1.0);
  return state.ingest_report;
}

}  // namespace patina::bake
