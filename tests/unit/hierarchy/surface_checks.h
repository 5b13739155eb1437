// Geometric checks of a patch DAG against its full-resolution mesh, shared by the hierarchy unit
// tests and the igea tests: folded (flipped) triangles, and the full-resolution -> node direction
// of the stated error bound.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "hierarchy/hierarchy.h"
#include "hierarchy/triangle_distance.h"
#include "mesh/mesh.h"

namespace patina::bake::testing {

inline std::array<double, 3> triangleCross(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  double ab[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  double ac[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  return {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
}

struct FlipCount {
  std::size_t flipped = 0;  // folded: more than 120 degrees from the region normal
  std::size_t against = 0;  // more than 90 degrees (includes `flipped`)
  std::size_t checked = 0;  // simplified (level >= 1) triangles with a non-zero area
};

// A triangle of a coarse node (level >= 1) is flipped (folded over) when its normal is more than
// 120 degrees from the source region's normal: the sum of the full-resolution area-weighted
// vertex normals (`full_normals`, computeVertexNormals of the input) at its three corners, which
// are input vertices. A fold turns a triangle by about 180 degrees; between 90 and 120 degrees
// (`against`) occurs legitimately on a scan's creases and slivers, where averaged vertex normals
// stand for neither side. Zero-area triangles have no normal and are not counted.
inline FlipCount countFlips(const PatchDag& dag, const std::vector<Vec3f>& full_normals) {
  FlipCount count;
  for (const PatchNode& n : dag.nodes) {
    if (n.level == 0) continue;
    for (const auto& t : n.triangles) {
      auto cross = triangleCross(n.positions[t[0]], n.positions[t[1]], n.positions[t[2]]);
      double len = std::sqrt(cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]);
      if (!(len > 0)) continue;
      double region[3] = {0, 0, 0};
      for (int k = 0; k < 3; ++k)
        for (int d = 0; d < 3; ++d) region[d] += full_normals[n.source_vertices[t[k]]][d];
      ++count.checked;
      const double d = cross[0] * region[0] + cross[1] * region[1] + cross[2] * region[2];
      const double rlen = std::sqrt(region[0] * region[0] + region[1] * region[1] + region[2] * region[2]);
      if (d < 0) ++count.against;
      if (d < -0.5 * len * rlen) ++count.flipped;
    }
  }
  return count;
}

struct ReverseBound {
  double worst_ratio = 0;    // max over checked nodes of (max sample distance) / error
  double worst_excess = -1;  // max over checked nodes of (max sample distance - error)
  std::size_t samples = 0;   // full-resolution samples checked
  std::size_t nodes = 0;     // nodes with at least one sample
};

// The full-resolution -> node direction of the error bound: for the nodes `ids` (level >= 1),
// every point of the full-resolution surface in the node's region must lie within node.error of
// the node's triangles. Samples: every vertex, centroid and edge midpoint of every input
// triangle.
//
// The region of a node: the nodes of one level tile the surface (each holds the level's
// triangles of its cell), so a full-resolution point belongs to the node holding the level's
// triangle nearest to it. A sample is checked against node P when its distance to P's triangles
// equals its distance to all of P's level (P holds a nearest triangle).
inline ReverseBound reverseErrorBound(const PatchDag& dag, const Mesh& full, const std::vector<std::uint32_t>& ids) {
  ReverseBound out;
  std::vector<Vec3f> samples;
  samples.reserve(full.triangles.size() * 5);
  for (const auto& t : full.triangles) {
    const Vec3f& a = full.positions[t[0]];
    const Vec3f& b = full.positions[t[1]];
    const Vec3f& c = full.positions[t[2]];
    samples.push_back(a);
    samples.push_back({(a[0] + b[0] + c[0]) / 3, (a[1] + b[1] + c[1]) / 3, (a[2] + b[2] + c[2]) / 3});
    samples.push_back({(a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (a[2] + b[2]) / 2});
    samples.push_back({(b[0] + c[0]) / 2, (b[1] + c[1]) / 2, (b[2] + c[2]) / 2});
    samples.push_back({(c[0] + a[0]) / 2, (c[1] + a[1]) / 2, (c[2] + a[2]) / 2});
  }
  int max_level = 0;
  for (const PatchNode& n : dag.nodes) max_level = std::max(max_level, n.level);
  for (int level = 1; level <= max_level; ++level) {
    std::vector<std::uint32_t> here;
    for (std::uint32_t id : ids)
      if (dag.nodes[id].level == level) here.push_back(id);
    if (here.empty()) continue;
    // The whole level over the input's vertex array (node vertices are input vertices).
    std::vector<std::array<std::uint32_t, 3>> level_tris;
    for (const PatchNode& n : dag.nodes)
      if (n.level == level)
        for (const auto& t : n.triangles)
          level_tris.push_back({n.source_vertices[t[0]], n.source_vertices[t[1]], n.source_vertices[t[2]]});
    TriangleGrid level_grid(full.positions, level_tris);
    for (std::uint32_t id : here) {
      const PatchNode& n = dag.nodes[id];
      std::vector<std::array<std::uint32_t, 3>> node_tris(n.triangles.size());
      for (std::size_t i = 0; i < node_tris.size(); ++i)
        node_tris[i] = {n.triangles[i][0], n.triangles[i][1], n.triangles[i][2]};
      TriangleGrid grid(n.positions, node_tris);
      // Only samples near the node can be in its region: its box grown by its error.
      float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                     std::numeric_limits<float>::max()};
      float hi[3] = {-lo[0], -lo[1], -lo[2]};
      for (const Vec3f& p : n.positions)
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min(lo[k], p[k]);
          hi[k] = std::max(hi[k], p[k]);
        }
      const double grow = n.error * 1.1 + 1e-6;
      double worst = 0;
      std::size_t count = 0;
      for (const Vec3f& p : samples) {
        bool near = true;
        for (int k = 0; k < 3 && near; ++k) near = p[k] >= lo[k] - grow && p[k] <= hi[k] + grow;
        if (!near) continue;
        const double d = grid.distance(p);
        if (d > level_grid.distance(p) + 1e-12) continue;  // nearer to another node of the level
        worst = std::max(worst, d);
        ++count;
      }
      if (count == 0) continue;
      ++out.nodes;
      out.samples += count;
      out.worst_excess = std::max(out.worst_excess, worst - n.error);
      out.worst_ratio = std::max(out.worst_ratio, n.error > 0 ? worst / n.error : (worst > 0 ? 1e30 : 0.0));
    }
  }
  return out;
}

}  // namespace patina::bake::testing
