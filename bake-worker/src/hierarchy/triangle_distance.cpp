#include "hierarchy/triangle_distance.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace patina::bake {
namespace {

using D3 = std::array<double, 3>;

D3 toD(const Vec3f& v) { return {v[0], v[1], v[2]}; }
D3 sub(const D3& a, const D3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
double dot(const D3& a, const D3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm2(const D3& a) { return dot(a, a); }

double pointSegmentDistance2(const D3& p, const D3& a, const D3& b) {
  D3 ab = sub(b, a);
  double len2 = norm2(ab);
  double t = len2 > 0 ? std::clamp(dot(sub(p, a), ab) / len2, 0.0, 1.0) : 0.0;
  D3 q{a[0] + t * ab[0], a[1] + t * ab[1], a[2] + t * ab[2]};
  return norm2(sub(p, q));
}

// Whether the triangle (v0, v1, v2) meets the axis-aligned box of centre c and half-size h: the
// separating-axis test of Akenine-Möller 2001 ("Fast 3D Triangle-Box Overlap Testing": the box's
// 3 face normals, the triangle's normal and the 9 edge cross products). Conservative only as far
// as the caller grows h; exact otherwise up to rounding.
bool triangleMeetsBox(const D3& v0w, const D3& v1w, const D3& v2w, const D3& c, const D3& h) {
  const D3 v0 = sub(v0w, c), v1 = sub(v1w, c), v2 = sub(v2w, c);
  const D3 e[3] = {sub(v1, v0), sub(v2, v1), sub(v0, v2)};
  const D3* v[3] = {&v0, &v1, &v2};
  // The 9 axes box-axis x edge: a_k x e = for k = x: (0, -e_z, e_y), and so on.
  for (const D3& ed : e) {
    for (int k = 0; k < 3; ++k) {
      D3 axis{0, 0, 0};
      const int k1 = (k + 1) % 3, k2 = (k + 2) % 3;
      axis[k1] = -ed[k2];
      axis[k2] = ed[k1];
      double lo = std::numeric_limits<double>::max(), hi = -lo;
      for (const D3* q : v) {
        const double d = dot(*q, axis);
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
      const double r = h[k1] * std::abs(axis[k1]) + h[k2] * std::abs(axis[k2]);
      if (lo > r || hi < -r) return false;
    }
  }
  for (int k = 0; k < 3; ++k) {
    if (std::min({v0[k], v1[k], v2[k]}) > h[k] || std::max({v0[k], v1[k], v2[k]}) < -h[k]) return false;
  }
  const D3 n{e[0][1] * e[1][2] - e[0][2] * e[1][1], e[0][2] * e[1][0] - e[0][0] * e[1][2],
             e[0][0] * e[1][1] - e[0][1] * e[1][0]};
  const double r = h[0] * std::abs(n[0]) + h[1] * std::abs(n[1]) + h[2] * std::abs(n[2]);
  return std::abs(dot(n, v0)) <= r;
}

}  // namespace

double pointTriangleDistance(const Vec3f& p, const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  return std::sqrt(pointTriangleDistance2(p, a, b, c));
}

// Based on: Ericson 2005, "Real-Time Collision Detection", §5.1.5 (closest point on triangle).
double pointTriangleDistance2(const Vec3f& pf, const Vec3f& af, const Vec3f& bf, const Vec3f& cf) {
  D3 p = toD(pf), a = toD(af), b = toD(bf), c = toD(cf);
  D3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  D3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
  double n2 = norm2(n);
  if (n2 <= 1e-30 * std::max(norm2(ab), norm2(ac)) || n2 == 0) {
    // Degenerate (a segment or a point): the nearest of its three edges.
    double d =
        std::min({pointSegmentDistance2(p, a, b), pointSegmentDistance2(p, b, c), pointSegmentDistance2(p, c, a)});
    return d;
  }
  double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return norm2(ap);
  D3 bp = sub(p, b);
  double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return norm2(bp);
  double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return pointSegmentDistance2(p, a, b);
  D3 cp = sub(p, c);
  double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return norm2(cp);
  double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return pointSegmentDistance2(p, a, c);
  double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return pointSegmentDistance2(p, b, c);
  // Inside the face: distance to the plane.
  double dist = dot(ap, n);
  return dist * dist / n2;
}

TriangleGrid::TriangleGrid(const std::vector<Vec3f>& positions,
                           const std::vector<std::array<std::uint32_t, 3>>& triangles)
    : positions_(positions), triangles_(triangles), stamp_(triangles.size(), 0) {
  if (triangles.empty()) {
    cell_start_.assign(2, 0);
    return;
  }
  D3 lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
  D3 hi{-lo[0], -lo[1], -lo[2]};
  double area = 0;
  for (const auto& t : triangles) {
    for (std::uint32_t v : t) {
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min<double>(lo[k], positions[v][k]);
        hi[k] = std::max<double>(hi[k], positions[v][k]);
      }
    }
    D3 a = toD(positions[t[0]]);
    D3 ab = sub(toD(positions[t[1]]), a), ac = sub(toD(positions[t[2]]), a);
    D3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
    area += 0.5 * std::sqrt(norm2(n));
  }
  double extent = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2], 1e-12});
  // A few triangle references per occupied cell on a surface.
  double cell = std::sqrt(std::max(area, 1e-30) / static_cast<double>(triangles.size())) * 1.5;
  cell = std::max(cell, extent / 512.0);
  const double budget = 8.0 * static_cast<double>(triangles.size()) + 64;
  for (;;) {
    double cells = 1;
    for (int k = 0; k < 3; ++k) cells *= std::max(1.0, std::ceil((hi[k] - lo[k]) / cell));
    if (cells <= budget) break;
    cell *= 1.25;
  }
  cell_ = cell;
  min_ = lo;
  slack_ = cell_ * 1e-6 + 1e-9 * std::max({std::abs(min_[0]), std::abs(min_[1]), std::abs(min_[2])});
  for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, static_cast<int>(std::ceil((hi[k] - lo[k]) / cell)));
  const std::size_t cell_count = static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
  auto cellRange = [&](const std::array<std::uint32_t, 3>& t, std::array<int, 3>& c0, std::array<int, 3>& c1) {
    for (int k = 0; k < 3; ++k) {
      double a = std::min({positions[t[0]][k], positions[t[1]][k], positions[t[2]][k]});
      double b = std::max({positions[t[0]][k], positions[t[1]][k], positions[t[2]][k]});
      c0[k] = std::clamp(static_cast<int>((a - min_[k]) / cell_), 0, dims_[k] - 1);
      c1[k] = std::clamp(static_cast<int>((b - min_[k]) / cell_), 0, dims_[k] - 1);
    }
  };
  std::vector<std::array<float, 6>> boxes(triangles.size());  // per triangle: min xyz, max xyz
  planes_.resize(triangles.size());
  for (std::size_t i = 0; i < triangles.size(); ++i) {
    const auto& t = triangles[i];
    // As pointTriangleDistance2 computes them.
    const D3 a = toD(positions[t[0]]);
    const D3 ab = sub(toD(positions[t[1]]), a), ac = sub(toD(positions[t[2]]), a);
    const D3 n{ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
    const double n2 = norm2(n);
    const bool degenerate = n2 <= 1e-30 * std::max(norm2(ab), norm2(ac)) || n2 == 0;
    planes_[i] = {a, n, degenerate ? 0.0 : n2};
    for (int k = 0; k < 3; ++k) {
      boxes[i][k] = std::min({positions[t[0]][k], positions[t[1]][k], positions[t[2]][k]});
      boxes[i][k + 3] = std::max({positions[t[0]][k], positions[t[1]][k], positions[t[2]][k]});
    }
  }
  // A triangle is referenced in every cell it meets, not in every cell of its box: a long or
  // slanted triangle's box spans up to all 8n cells while the triangle meets O(its area + its
  // perimeter) of them, and coarse nodes of flat regions are made of such triangles (the box
  // rule held 6M references, 143 MB, for one 32K-triangle node of a 20M relief). The cells are
  // grown by a slack far above rounding, so a triangle is referenced in every cell that holds
  // one of its points, which is all distance() relies on; the minimum, and with it every error
  // the build computes, is the same. Triangles whose box spans few cells skip the test.
  constexpr int kTestAbove = 8;  // box cells
  const double grow = 0.5 * cell_ + slack_;
  const D3 half{grow, grow, grow};
  auto forEachCell = [&](std::uint32_t i, auto&& visit) {
    std::array<int, 3> c0, c1;
    const auto& t = triangles[i];
    cellRange(t, c0, c1);
    const std::size_t span = static_cast<std::size_t>(c1[0] - c0[0] + 1) * (c1[1] - c0[1] + 1) * (c1[2] - c0[2] + 1);
    const bool test = span > kTestAbove;
    const D3 a = toD(positions[t[0]]), b = toD(positions[t[1]]), c = toD(positions[t[2]]);
    for (int z = c0[2]; z <= c1[2]; ++z)
      for (int y = c0[1]; y <= c1[1]; ++y)
        for (int x = c0[0]; x <= c1[0]; ++x) {
          if (test) {
            const D3 centre{min_[0] + (x + 0.5) * cell_, min_[1] + (y + 0.5) * cell_, min_[2] + (z + 0.5) * cell_};
            if (!triangleMeetsBox(a, b, c, centre, half)) continue;
          }
          visit((static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0] + x);
        }
  };
  std::vector<std::uint32_t> counts(cell_count + 1, 0);
  for (std::uint32_t i = 0; i < triangles.size(); ++i)
    forEachCell(i, [&](std::size_t cell_index) { ++counts[cell_index]; });
  cell_start_.assign(cell_count + 1, 0);
  for (std::size_t i = 0; i < cell_count; ++i) cell_start_[i + 1] = cell_start_[i] + counts[i];
  cell_triangles_.resize(cell_start_[cell_count]);
  cell_boxes_.resize(cell_start_[cell_count]);
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::uint32_t i = 0; i < triangles.size(); ++i) {
    forEachCell(i, [&](std::size_t cell_index) {
      const std::uint32_t slot = fill[cell_index]++;
      cell_triangles_[slot] = i;
      cell_boxes_[slot] = boxes[i];
    });
  }
}

double TriangleGrid::distance(const Vec3f& p, double enough) {
  if (triangles_.empty()) return std::numeric_limits<double>::infinity();
  // Squared, a hair below enough^2, so that sqrt(best2) <= enough whatever the rounding; -1
  // (never reached) without a limit.
  const double enough2 = enough >= 0 ? enough * enough * (1 - 1e-12) : -1.0;
  if (++query_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0);
    query_ = 1;
  }
  std::array<int, 3> c;
  for (int k = 0; k < 3; ++k)
    c[k] = std::clamp(static_cast<int>(std::floor((p[k] - min_[k]) / cell_)), 0, dims_[k] - 1);
  double best2 = std::numeric_limits<double>::infinity();
  const D3 pd = toD(p);
  // Warm start: consecutive queries are near each other (samples walk a mesh's triangles in
  // order), so the previous nearest triangle bounds this one's distance and lets the box test
  // below reject almost every other candidate. The minimum is over the same set either way.
  if (last_ < triangles_.size()) {
    stamp_[last_] = query_;
    const auto& tri = triangles_[last_];
    best2 = pointTriangleDistance2(p, positions_[tri[0]], positions_[tri[1]], positions_[tri[2]]);
    if (best2 <= enough2) return std::sqrt(best2);  // the same nearest-so-far for the next query
  }
  std::uint32_t nearest = last_;
  const int max_ring = std::max({dims_[0], dims_[1], dims_[2]});
  // Squared distance from p to cell i's slab along axis k, widened by `slack_` on each side. A
  // triangle nearer to p than d has its nearest point in a cell nearer than d, and is referenced
  // there (it meets that cell), so cells at least best2 away are skipped whole: the
  // minimum is over the same triangles. The slack (far above the rounding of the cell index)
  // keeps the skip conservative.
  auto axis2 = [&](int k, int i) {
    const double lo = min_[k] + i * cell_ - slack_;
    const double hi = min_[k] + (i + 1) * cell_ + slack_;
    const double d = std::max({0.0, lo - p[k], double(p[k]) - hi});
    return d * d;
  };
  for (int r = 0; r <= max_ring; ++r) {
    std::array<int, 3> lo, hi;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::max(0, c[k] - r);
      hi[k] = std::min(dims_[k] - 1, c[k] + r);
    }
    for (int z = lo[2]; z <= hi[2]; ++z) {
      const double dz2 = axis2(2, z);
      if (dz2 >= best2) continue;
      for (int y = lo[1]; y <= hi[1]; ++y) {
        const double dzy2 = dz2 + axis2(1, y);
        if (dzy2 >= best2) continue;
        const bool inner_zy = std::abs(z - c[2]) < r && std::abs(y - c[1]) < r;
        for (int x = lo[0]; x <= hi[0]; ++x) {
          if (inner_zy && std::abs(x - c[0]) < r) {
            // Skip to the ring's far face along x.
            x = c[0] + r - 1;
            continue;
          }
          if (dzy2 + axis2(0, x) >= best2) continue;
          const std::size_t cell = (static_cast<std::size_t>(z) * dims_[1] + y) * dims_[0] + x;
          for (std::uint32_t i = cell_start_[cell]; i < cell_start_[cell + 1]; ++i) {
            // Box distance first (the cell's own copy of the box: no jump to the triangle's
            // record): most candidates are farther than the best so far.
            const auto& box = cell_boxes_[i];
            double box2 = 0;
            for (int k = 0; k < 3; ++k) {
              double d = std::max({0.0, double(box[k]) - p[k], double(p[k]) - box[k + 3]});
              box2 += d * d;
            }
            if (box2 >= best2) continue;
            std::uint32_t t = cell_triangles_[i];
            if (stamp_[t] == query_) continue;
            stamp_[t] = query_;
            // The plane's distance: exactly the triangle's when p is over the face, else below
            // it; the margin keeps a rounding difference from ever skipping the nearest.
            const Plane& plane = planes_[t];
            if (plane.n2 > 0) {
              const double dist = dot(sub(pd, plane.a), plane.n);
              if (dist * dist / plane.n2 > best2 * (1 + 1e-9)) continue;
            }
            const auto& tri = triangles_[t];
            const double d2 = pointTriangleDistance2(p, positions_[tri[0]], positions_[tri[1]], positions_[tri[2]]);
            if (d2 < best2) {
              best2 = d2;
              nearest = t;
              if (best2 <= enough2) {
                last_ = nearest;
                return std::sqrt(best2);
              }
            }
          }
        }
      }
    }
    // Anything not yet visited lies outside the box of cells [c - r, c + r].
    double bound = std::numeric_limits<double>::infinity();
    bool whole = true;
    for (int k = 0; k < 3; ++k) {
      if (c[k] - r > 0) {
        whole = false;
        bound = std::min(bound, p[k] - (min_[k] + (c[k] - r) * cell_));
      }
      if (c[k] + r < dims_[k] - 1) {
        whole = false;
        bound = std::min(bound, (min_[k] + (c[k] + r + 1) * cell_) - p[k]);
      }
    }
    if (whole || best2 <= bound * bound) break;
  }
  last_ = nearest;
  return std::sqrt(best2);
}

double sampledHausdorff(const std::vector<Vec3f>& positions, const std::vector<std::array<std::uint32_t, 3>>& a,
                        const std::vector<std::array<std::uint32_t, 3>>& b, int edge_samples) {
  double worst = 0;
  auto centroid = [&](const std::array<std::uint32_t, 3>& t) {
    Vec3f c;
    for (int k = 0; k < 3; ++k)
      c[k] =
          static_cast<float>((static_cast<double>(positions[t[0]][k]) + positions[t[1]][k] + positions[t[2]][k]) / 3.0);
    return c;
  };
  auto midpoint = [&](std::uint32_t i, std::uint32_t j) {
    Vec3f m;
    for (int k = 0; k < 3; ++k)
      m[k] = static_cast<float>(0.5 * (static_cast<double>(positions[i][k]) + positions[j][k]));
    return m;
  };
  {
    TriangleGrid grid_b(positions, b);
    for (const auto& t : a) {
      worst = std::max(worst, grid_b.distance(centroid(t), worst));
      for (int k = 0; k < edge_samples && k < 3; ++k)
        worst = std::max(worst, grid_b.distance(midpoint(t[k], t[(k + 1) % 3]), worst));
    }
  }
  {
    std::vector<bool> used_by_a(positions.size(), false);
    for (const auto& t : a)
      for (std::uint32_t v : t) used_by_a[v] = true;
    std::vector<bool> done(positions.size(), false);
    TriangleGrid grid_a(positions, a);
    for (const auto& t : b) {
      for (std::uint32_t v : t) {
        if (used_by_a[v] || done[v]) continue;
        done[v] = true;
        worst = std::max(worst, grid_a.distance(positions[v], worst));
      }
      worst = std::max(worst, grid_a.distance(centroid(t), worst));
    }
  }
  return worst;
}

}  // namespace patina::bake
