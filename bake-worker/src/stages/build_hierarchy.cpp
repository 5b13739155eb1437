// buildHierarchy: the patch DAG of the full-resolution mesh (hierarchy/hierarchy.h).
// Based on: Cignoni et al. 2005, "Batched Multi Triangulation"; Ponchio's Nexus.
#include <algorithm>
#include <filesystem>
#include <system_error>

#include <malloc.h>

#include "hierarchy/hierarchy.h"
#include "ingest/streamed_ply.h"
#include "stages/stages.h"

namespace patina::bake {

nlohmann::json buildHierarchy(BakeState& state, const StageContext& context) {
  HierarchyOptions options = state.settings.hierarchy;
  if (options.threads == 0) options.threads = state.settings.threads;
  // Spill files next to the output (the disk that will hold the model) unless told otherwise;
  // when that folder does not exist, $TMPDIR (publish then reports the missing folder).
  options.temp_dir = spillFolderOf(state);
  // Streamed output: each node's geometry goes to the spill as it is built (issue 20).
  options.spill_nodes = true;
  const bool release = context.releasesMesh();
  // A streamed ingest's arrays (ingest/streamed_ply.h) when it made them, else the Mesh.
  const MeshView input = state.streamed_mesh ? state.streamed_mesh->view() : viewOf(state.mesh);
  const std::size_t mesh_vertices = input.vertex_count;
  if (release) {
    // No later stage reads the full-resolution mesh (runBake says): it is dead once the build
    // has spilled it.
    options.on_input_released = [&state] {
      state.mesh = Mesh{};
      state.streamed_mesh.reset();
      malloc_trim(0);
    };
  }
  options.on_progress = [&](double f) { context.progress(f); };
  options.cancelled = [&] { return context.cancelled(); };
  auto dag = buildPatchDag(input, options);
  if (!dag.isOk()) throw StageError(dag.status());
  state.dag = std::move(dag).value();
  nlohmann::json metrics = state.dag.stats.toJson();
  metrics["nodes"] = state.dag.nodes.size();
  metrics["roots"] = state.dag.roots.size();
  metrics["inputVertices"] = mesh_vertices;
  metrics["inputMeshReleased"] = release;
  double max_error = 0;
  for (std::uint32_t r : state.dag.roots) max_error = std::max(max_error, state.dag.nodes[r].error);
  metrics["rootError"] = max_error;
  return metrics;
}

}  // namespace patina::bake
