// The points a lighting stage shades: every full-resolution vertex that some node of the patch
// DAG uses (hierarchy.h: node vertices are input vertices, named by source_vertices), each
// once, with the normal the nodes carry. Values computed per point are scattered back to every
// node, coarse ones included, so a vertex shades the same at every level.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "hierarchy/hierarchy.h"
#include "mesh/mesh.h"
#include "raycast/ray_scene.h"

namespace patina::bake::lighting {

struct DagVertices {
  std::vector<std::uint32_t> source;  // input vertex index per point, ascending (spatial order of the input)
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;
  std::vector<std::uint64_t> ids;              // == source, as direction-set ids
  std::vector<std::uint32_t> point_of_source;  // input vertex -> point, kNoPoint if unused
};

inline constexpr std::uint32_t kNoPoint = 0xffffffffu;

// Throws std::invalid_argument when a node names a source vertex outside `mesh`.
DagVertices collectDagVertices(const PatchDag& dag, const Mesh& mesh);

// For each node, the per-vertex slice of `values` (components per point), in node vertex order.
std::vector<float> nodeValues(const PatchNode& node, const DagVertices& points, const std::vector<float>& values,
                              int components);

// What every tracing stage starts from: the bake's shared full-resolution RayScene (built on
// first use, raycast/shared_ray_scene.h), the seconds that took, and the points to shade.
struct TracingSetup {
  std::shared_ptr<const RayScene> scene;
  double build_seconds = 0;
  DagVertices points;
};
TracingSetup prepareTracing(const PatchDag& dag, const Mesh& mesh);

}  // namespace patina::bake::lighting
