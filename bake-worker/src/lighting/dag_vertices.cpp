#include "lighting/dag_vertices.h"

#include "raycast/shared_ray_scene.h"

#include <chrono>
#include <stdexcept>
#include <string>

namespace patina::bake::lighting {

DagVertices collectDagVertices(const PatchDag& dag, const Mesh& mesh) {
  DagVertices out;
  const std::size_t n = mesh.positions.size();
  std::vector<Vec3f> normal_of(n, Vec3f{0, 0, 0});
  std::vector<std::uint8_t> used(n, 0);
  PatchNode loaded;  // a streamed DAG's node, read back one at a time
  for (const PatchNode& stored : dag.nodes) {
    const PatchNode* read = &stored;
    if (dag.streamed()) {
      loaded.id = stored.id;
      loaded.vertex_count = stored.vertex_count;
      loaded.triangle_count = stored.triangle_count;
      dag.loadGeometry(loaded);
      read = &loaded;
    }
    const PatchNode& node = *read;
    for (std::size_t i = 0; i < node.source_vertices.size(); ++i) {
      const std::uint32_t s = node.source_vertices[i];
      if (s >= n) {
        throw std::invalid_argument("node " + std::to_string(node.id) + ": source vertex " + std::to_string(s) +
                                    " out of range (" + std::to_string(n) + " vertices)");
      }
      if (!used[s]) {
        used[s] = 1;
        if (i < node.normals.size()) normal_of[s] = node.normals[i];
      }
    }
  }
  out.point_of_source.assign(n, kNoPoint);
  for (std::uint32_t s = 0; s < n; ++s) {
    if (!used[s]) continue;
    out.point_of_source[s] = std::uint32_t(out.source.size());
    out.source.push_back(s);
    out.positions.push_back(mesh.positions[s]);
    out.normals.push_back(normal_of[s]);
    out.ids.push_back(s);
  }
  return out;
}

std::vector<float> nodeValues(const PatchNode& node, const DagVertices& points, const std::vector<float>& values,
                              int components) {
  std::vector<float> out(node.source_vertices.size() * std::size_t(components));
  for (std::size_t i = 0; i < node.source_vertices.size(); ++i) {
    const std::uint32_t p = points.point_of_source[node.source_vertices[i]];
    for (int c = 0; c < components; ++c) {
      out[i * components + c] = values[std::size_t(p) * components + c];
    }
  }
  return out;
}

TracingSetup prepareTracing(const PatchDag& dag, const Mesh& mesh) {
  TracingSetup setup;
  const auto t0 = std::chrono::steady_clock::now();
  setup.scene = sharedRayScene(mesh);
  setup.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  setup.points = collectDagVertices(dag, mesh);
  return setup;
}

}  // namespace patina::bake::lighting
