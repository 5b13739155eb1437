// Point-to-surface distance over one cell's triangles (a uniform grid of triangle references),
// used for the sampled two-sided Hausdorff error of a simplification. Not thread-safe (one grid
// per task): a query stamps the triangles it has visited.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake {

// Closest distance from p to the triangle (a, b, c); degenerate triangles are handled.
double pointTriangleDistance(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c);
double pointTriangleDistance2(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c);  // squared

class TriangleGrid {
 public:
  // `positions` and `triangles` must outlive the grid; triangles index positions.
  TriangleGrid(const std::vector<Vec3f>& positions, const std::vector<std::array<std::uint32_t, 3>>& triangles);

  // Distance from p to the nearest triangle (infinity when there are none). With `enough` >= 0
  // the search stops at the first triangle found at most `enough` away and returns its distance
  // (<= enough) instead: for a maximum over queries (sampledHausdorff), a query that cannot
  // raise the maximum so far need not find its nearest triangle, and the maximum is the same.
  double distance(const Vec3f& p, double enough = -1);

  // Triangle references over all cells (each triangle is referenced in every cell it meets).
  std::size_t references() const { return cell_triangles_.size(); }

 private:
  const std::vector<Vec3f>& positions_;
  const std::vector<std::array<std::uint32_t, 3>>& triangles_;
  std::array<double, 3> min_{0, 0, 0};
  double cell_ = 1;
  // Cells' widening in the culling tests (far above the rounding of a cell index or bound).
  double slack_ = 0;
  std::array<int, 3> dims_{1, 1, 1};
  std::vector<std::uint32_t> cell_start_;  // dims product + 1
  std::vector<std::uint32_t> cell_triangles_;
  std::vector<std::array<float, 6>> cell_boxes_;  // the box (min xyz, max xyz) of each of cell_triangles_
  // Per triangle, the terms pointTriangleDistance2 starts from (corner a, normal n = ab x ac, and
  // |n|^2, 0 when degenerate), in the same double arithmetic: the distance to its plane is a
  // lower bound on the distance to the triangle, and is that distance when p is over the face.
  struct Plane {
    std::array<double, 3> a;
    std::array<double, 3> n;
    double n2;
  };
  std::vector<Plane> planes_;
  std::vector<std::uint32_t> stamp_;
  std::uint32_t query_ = 0;
  std::uint32_t last_ =
      std::numeric_limits<std::uint32_t>::max();  // the previous query's nearest triangle (warm start)
};

// Sampled two-sided Hausdorff distance between two triangle sets over the same vertex array:
// samples of `a` (triangle centroids and the midpoints of `edge_samples` (0..3) edges per
// triangle) against `b`, and samples of `b` (its
// vertices that `a` does not use, triangle centroids) against `a`. Vertices both sets use are
// at distance 0 and are skipped.
double sampledHausdorff(const std::vector<Vec3f>& positions, const std::vector<std::array<std::uint32_t, 3>>& a,
                        const std::vector<std::array<std::uint32_t, 3>>& b, int edge_samples = 3);

}  // namespace patina::bake
