// Test helpers shared by the hierarchy unit tests and the hierarchy hard cases: small in-memory
// meshes and the crack-freeness checks (cuts of the patch DAG against the input's boundary).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include "hierarchy/hierarchy.h"
#include "mesh/mesh.h"

namespace patina::bake::testing {

using Tri = std::array<std::uint32_t, 3>;
using Edge = std::pair<std::uint32_t, std::uint32_t>;

// A displaced nx-by-ny height field over [0, nx] x [0, ny] (2 nx ny triangles), coloured by
// height; `offset` is the world origin.
inline Mesh makeHeightField(int nx, int ny, double amplitude = 0.3, Vec3d origin = {0, 0, 0}) {
  Mesh mesh;
  mesh.origin = origin;
  for (int y = 0; y <= ny; ++y)
    for (int x = 0; x <= nx; ++x) {
      double z = amplitude * (std::sin(x * 0.21) * std::cos(y * 0.17) + 0.3 * std::sin(x * 1.3 + y * 0.7));
      mesh.positions.push_back({float(x - nx / 2), float(y - ny / 2), float(z)});
      auto c = static_cast<std::uint8_t>(std::clamp(128 + 100 * z / std::max(amplitude, 1e-9), 0.0, 255.0));
      mesh.colors.push_back({c, std::uint8_t(255 - c), 64, 255});
    }
  auto id = [&](int x, int y) { return static_cast<std::uint32_t>(y * (nx + 1) + x); };
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      mesh.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      mesh.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  return mesh;
}

// Undirected edges used by exactly one triangle (the boundary), sorted.
inline std::vector<Edge> boundaryEdges(const std::vector<Tri>& tris) {
  std::map<Edge, int> count;
  for (const Tri& t : tris)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a == b) continue;
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<Edge> out;
  for (const auto& [e, n] : count)
    if (n == 1) out.push_back(e);
  return out;
}

inline std::vector<Tri> inputTriangles(const Mesh& mesh) {
  return std::vector<Tri>(mesh.triangles.begin(), mesh.triangles.end());
}

// The triangles a cut draws, as input vertex ids.
inline std::vector<Tri> cutTriangles(const PatchDag& dag, const std::vector<bool>& selected) {
  std::vector<Tri> out;
  for (const PatchNode& node : dag.nodes) {
    if (!selected[node.id]) continue;
    for (const Patch& p : node.patches) {
      if (p.child != kSinkNode && selected[p.child]) continue;
      for (std::uint32_t i = p.triangle_begin; i < p.triangle_begin + p.triangle_count; ++i) {
        const auto& t = node.triangles[i];
        out.push_back({node.source_vertices[t[0]], node.source_vertices[t[1]], node.source_vertices[t[2]]});
      }
    }
  }
  return out;
}

inline std::vector<bool> finestCut(const PatchDag& dag) { return std::vector<bool>(dag.nodes.size(), true); }

inline std::vector<bool> coarsestCut(const PatchDag& dag) {
  std::vector<bool> s(dag.nodes.size(), false);
  for (std::uint32_t r : dag.roots) s[r] = true;
  return s;
}

// A random valid cut: each node with probability p, then closed upward (parents of selected
// nodes selected; nodes have larger ids than their parents).
inline std::vector<bool> randomCut(const PatchDag& dag, std::uint32_t seed, double p = 0.5) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution pick(p);
  std::vector<bool> s(dag.nodes.size(), false);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = pick(rng);
  for (std::uint32_t r : dag.roots) s[r] = true;
  for (std::size_t i = s.size(); i-- > 0;)
    if (s[i])
      for (std::uint32_t parent : dag.nodes[i].parents) s[parent] = true;
  return s;
}

// Number of times each undirected edge is used, for the no-T-junction check.
inline std::map<Edge, int> edgeUse(const std::vector<Tri>& tris) {
  std::map<Edge, int> count;
  for (const Tri& t : tris)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = t[k], b = t[(k + 1) % 3];
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  return count;
}

}  // namespace patina::bake::testing
