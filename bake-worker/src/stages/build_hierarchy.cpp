// buildHierarchy: the patch DAG of the full-resolution mesh (hierarchy/hierarchy.h).
// Based on: Cignoni et al. 2005, "Batched Multi Triangulation"; Ponchio's Nexus.
#include "hierarchy/hierarchy.h"

#include "stages/stages.h"

namespace patina::bake {

nlohmann::json buildHierarchy(BakeState& state, const StageContext& context) {
  // Later stages (lighting, colour) shade with the same normals the chunks carry.
  if (!state.mesh.hasNormals()) state.mesh.normals = computeVertexNormals(state.mesh);
  HierarchyOptions options = state.settings.hierarchy;
  if (options.threads == 0) options.threads = state.settings.threads;
  options.on_progress = [&](double f) { context.progress(f); };
  options.cancelled = [&] { return context.cancelled(); };
  auto dag = buildPatchDag(state.mesh, options);
  if (!dag.isOk()) throw StageError(dag.status());
  state.dag = std::move(dag).value();
  nlohmann::json metrics = state.dag.stats.toJson();
  metrics["nodes"] = state.dag.nodes.size();
  metrics["roots"] = state.dag.roots.size();
  double max_error = 0;
  for (std::uint32_t r : state.dag.roots) max_error = std::max(max_error, state.dag.nodes[r].error);
  metrics["rootError"] = max_error;
  return metrics;
}

}  // namespace patina::bake
