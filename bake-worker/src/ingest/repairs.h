// The arithmetic of ingest's repairs, shared by the in-memory ingest (ingest.cpp) and the streamed
// binary-PLY ingest (streamed_ply.cpp), which must give the same bits.
#pragma once

#include <algorithm>
#include <cmath>

#include "mesh/mesh.h"

namespace patina::bake {

// Whether triangle `t` of `positions` has exactly zero area (its edge cross product, in double).
inline bool zeroArea(const Vec3f* positions, const Triangle& t) {
  const Vec3f& a = positions[t[0]];
  const Vec3f& b = positions[t[1]];
  const Vec3f& c = positions[t[2]];
  const double ux = double(b[0]) - a[0], uy = double(b[1]) - a[1], uz = double(b[2]) - a[2];
  const double vx = double(c[0]) - a[0], vy = double(c[1]) - a[1], vz = double(c[2]) - a[2];
  return uy * vz - uz * vy == 0.0 && uz * vx - ux * vz == 0.0 && ux * vy - uy * vx == 0.0;
}

// The mesh origin for a bounding box [lo, hi] in world units: zero near the world origin, else
// the box centre rounded to whole units.
inline Vec3d chooseOrigin(const Vec3d& lo, const Vec3d& hi) {
  const Vec3d c{(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  if (std::max({std::fabs(c[0]), std::fabs(c[1]), std::fabs(c[2])}) <= 1024.0) return {0, 0, 0};
  return {std::round(c[0]), std::round(c[1]), std::round(c[2])};
}

}  // namespace patina::bake
