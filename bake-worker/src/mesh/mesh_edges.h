// Edge census of a triangle mesh: how many undirected edges are used by one triangle
// (boundary), two (manifold) or more (non-manifold). Extra memory is bounded (about
// 4 bytes per vertex plus a bucket buffer; together a quarter of the mesh size), so ingest stays
// within its peak-memory target on 10M-triangle scans; larger meshes take more passes.
#pragma once

#include <cstdint>

#include "mesh/mesh.h"

namespace patina::bake {

struct EdgeCensus {
  std::uint64_t edges = 0;               // distinct undirected edges
  std::uint64_t boundary_edges = 0;      // used by exactly one triangle
  std::uint64_t non_manifold_edges = 0;  // used by three or more triangles
};

// Triangles must index valid vertices and have three distinct indices (ingest guarantees both).
EdgeCensus countEdges(const Mesh& mesh);

}  // namespace patina::bake
