// encodePatches: every node's chunk (standalone Draco bitstreams per patch on one global
// position grid) and the index (hierarchy/patch_encoder.h, DESIGN.md "Chunks").
#include "hierarchy/patch_encoder.h"

#include "stages/stages.h"

namespace patina::bake {

nlohmann::json encodePatches(BakeState& state, const StageContext& context) {
  PatchEncoding encoding;
  encoding.position_bits = state.settings.position_bits;
  encoding.normal_bits = state.settings.normal_bits;
  encoding.draco_level = state.settings.draco_level;
  encoding.threads = state.settings.threads;
  // Streamed: each node's chunk goes to a spill as soon as it is encoded; publish copies them.
  encoding.spill_chunks = true;
  encoding.chunk_dir = spillFolderOf(state);
  encoding.on_progress = [&](double f) { context.progress(f); };
  encoding.cancelled = [&] { return context.cancelled(); };
  // "An effect that is absent is not stored": without the colour effect the scan's own colours
  // are not written either (with it, bakeColor attaches the `color` attribute itself).
  if (!state.inputs->scene.color) state.dag.has_colors = false;
  auto model = encodePatchDag(state.dag, encoding, state.inputs->scene.units);
  if (!model.isOk()) throw StageError(model.status());
  auto index = protocol::ModelIndex::fromJson(model->index);
  if (!index.isOk()) {
    throw StageError(
        protocol::internalError("the encoder wrote an index that does not read: " + index.status().message()));
  }
  state.index = std::move(index).value();
  for (const auto& [key, value] : state.index_extensions.items()) state.index.extensions[key] = value;
  // The up direction the viewer opens with (protocol/README.md "up"): the scene's, else the input
  // format's convention. Written here, not by ingest, so a re-bake that changes only `up` (ingest
  // and the bakes reused from the cache) still publishes the new one.
  const auto& scene_up = state.inputs->scene.up;
  const bool from_scene = scene_up.has_value();
  const std::string format = state.ingest_report.is_object() ? state.ingest_report.value("format", "") : "";
  const auto up = from_scene ? *scene_up : protocol::defaultUpForFormat(format);
  state.index.extensions["up"] = {{"vector", up}, {"source", from_scene ? "scene" : "format"}};
  state.chunks = std::move(model->chunks);
  state.chunk_store = std::move(model->chunk_store);
  context.progress(1.0);
  const double triangles = static_cast<double>(state.dag.stats.input_triangles);
  return {{"bytes", model->bytes},
          {"bytesPerInputTriangle", triangles > 0 ? static_cast<double>(model->bytes) / triangles : 0.0},
          {"positionBits", encoding.position_bits},
          {"gridStep", state.index.grid.step},
          {"normalBits", encoding.normal_bits},
          {"dracoLevel", encoding.draco_level},
          {"attributes", state.index.attributes.size()},
          {"up", state.index.extensions["up"]}};
}

}  // namespace patina::bake
