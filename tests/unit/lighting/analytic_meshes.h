// Generated meshes with known ambient occlusion (BAKE-NOTES "Closed forms"), shared by the
// lighting tests and benchmarks.
#pragma once

#include <cmath>
#include <functional>
#include <numbers>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake::testing {

// A grid of nx x ny quads (two triangles each) mapping (s, t) in [0,1]^2 through `point`,
// appended to `mesh`; CCW when seen from the side `point`'s (ds x dt) faces.
inline void appendGrid(Mesh& mesh, int nx, int ny, const std::function<Vec3f(double, double)>& point) {
  const auto base = std::uint32_t(mesh.positions.size());
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) mesh.positions.push_back(point(double(i) / nx, double(j) / ny));
  }
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const std::uint32_t a = base + std::uint32_t(j * (nx + 1) + i);
      const std::uint32_t b = a + 1, c = a + std::uint32_t(nx + 1), d = c + 1;
      mesh.triangles.push_back({a, b, d});
      mesh.triangles.push_back({a, d, c});
    }
  }
}

// Flat square [-half, half]^2 at z = 0, normals +z.
inline Mesh flatPlane(double half, int n) {
  Mesh mesh;
  appendGrid(mesh, n, n, [&](double s, double t) {
    return Vec3f{float((2 * s - 1) * half), float((2 * t - 1) * half), 0.0f};
  });
  mesh.normals.assign(mesh.positions.size(), Vec3f{0, 0, 1});
  return mesh;
}

// A V-groove along y whose apex is the line x = z = 0; each wall rises at half-angle `alpha`
// from the vertical (+z), `slope_length` long, y in [-half_length, half_length].
inline Mesh vGroove(double alpha, double slope_length, double half_length, int n) {
  Mesh mesh;
  const double sx = std::sin(alpha), cz = std::cos(alpha);
  for (const double side : {-1.0, 1.0}) {
    appendGrid(mesh, n, n, [&](double s, double t) {
      const double r = s * slope_length;
      const double y = (2 * t - 1) * half_length;
      return Vec3f{float(side * r * sx), float(y), float(r * cz)};
    });
  }
  return mesh;
}

// Floor z = 0 for x in [0, extent], a wall x = 0 for z in [0, height], both y in [-extent, extent].
inline Mesh floorAndWall(double height, double extent, int n) {
  Mesh mesh;
  appendGrid(mesh, n, 2 * n, [&](double s, double t) {
    return Vec3f{float(s * extent), float((2 * t - 1) * extent), 0.0f};
  });
  appendGrid(mesh, std::max(1, int(n * height / extent)), 2 * n, [&](double s, double t) {
    return Vec3f{0.0f, float((2 * t - 1) * extent), float(s * height)};
  });
  return mesh;
}

// Hemispherical bowl of radius r centred at the origin, open upwards (z <= 0), normals pointing
// inwards (to the centre). rings along the polar angle, segments around.
inline Mesh hemisphericalBowl(double r, int rings, int segments) {
  Mesh mesh;
  // Pole at the bottom; ring i at polar angle (from -z) theta_i = (pi/2) i / rings.
  mesh.positions.push_back({0.0f, 0.0f, float(-r)});
  for (int i = 1; i <= rings; ++i) {
    const double theta = 0.5 * std::numbers::pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double phi = 2 * std::numbers::pi * j / segments;
      mesh.positions.push_back({float(r * std::sin(theta) * std::cos(phi)), float(r * std::sin(theta) * std::sin(phi)),
                                float(-r * std::cos(theta))});
    }
  }
  auto ring = [&](int i, int j) { return std::uint32_t(1 + (i - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) mesh.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i < rings; ++i) {
    for (int j = 0; j < segments; ++j) {
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      mesh.triangles.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  for (const Vec3f& p : mesh.positions) {
    const double l = std::sqrt(double(p[0]) * p[0] + double(p[1]) * p[1] + double(p[2]) * p[2]);
    mesh.normals.push_back({float(-p[0] / l), float(-p[1] / l), float(-p[2] / l)});
  }
  return mesh;
}

// A bumpy height field over [-1,1]^2 (amplitude ~0.3): deep enough for AO in (0.3, 1).
inline Mesh relief(int n) {
  Mesh mesh;
  appendGrid(mesh, n, n, [&](double s, double t) {
    const double x = 2 * s - 1, y = 2 * t - 1;
    const double z =
        0.15 * std::sin(9 * x) * std::cos(7 * y) + 0.1 * std::sin(23 * x + 11 * y) + 0.08 * std::cos(31 * y - 5 * x);
    return Vec3f{float(x), float(y), float(z)};
  });
  return mesh;
}

}  // namespace patina::bake::testing
