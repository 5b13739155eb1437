// Boxes, a triangular prism and capped cylinders, each closed and wound outwards (see temple.h).
#include "generate/temple.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>

namespace patina::bake {
namespace {

constexpr int kColumns = 8;
constexpr std::uint64_t kFixedTriangles = 3 * 12 + 12 + 12 + 8;  // steps, cella, entablature, pediment

struct Builder {
  Mesh mesh;
  std::uint64_t seed;

  std::uint32_t vertex(double x, double y, double z, Rgba8 base) {
    // A faint deterministic mottling, so the surfaces are not flat colour.
    const std::uint64_t h = (std::uint64_t(mesh.positions.size()) + 1) * 0x9E3779B97F4A7C15ull ^ seed;
    const int delta = int((h >> 40) % 13) - 6;
    auto channel = [&](std::uint8_t c) { return std::uint8_t(std::clamp(int(c) + delta, 0, 255)); };
    mesh.positions.push_back({float(x), float(y), float(z)});
    mesh.colors.push_back({channel(base[0]), channel(base[1]), channel(base[2]), 255});
    return std::uint32_t(mesh.positions.size() - 1);
  }
  void quad(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
    mesh.triangles.push_back({a, b, c});
    mesh.triangles.push_back({a, c, d});
  }
  void box(double x0, double y0, double z0, double x1, double y1, double z1, Rgba8 colour) {
    std::uint32_t v[8];
    for (int i = 0; i < 8; ++i) v[i] = vertex(i & 1 ? x1 : x0, i & 2 ? y1 : y0, i & 4 ? z1 : z0, colour);
    quad(v[0], v[4], v[6], v[2]);  // -x
    quad(v[1], v[3], v[7], v[5]);  // +x
    quad(v[0], v[1], v[5], v[4]);  // -y
    quad(v[2], v[6], v[7], v[3]);  // +y
    quad(v[0], v[2], v[3], v[1]);  // -z
    quad(v[4], v[5], v[7], v[6]);  // +z
  }
  // Gable prism: triangle (x0, z0) (x1, z0) (mid, z0 + height) swept from y0 to y1.
  void prism(double x0, double x1, double y0, double y1, double z0, double height, Rgba8 colour) {
    const double xm = 0.5 * (x0 + x1), z1 = z0 + height;
    const std::uint32_t a = vertex(x0, y0, z0, colour), b = vertex(x1, y0, z0, colour), c = vertex(xm, y0, z1, colour);
    const std::uint32_t a2 = vertex(x0, y1, z0, colour), b2 = vertex(x1, y1, z0, colour),
                        c2 = vertex(xm, y1, z1, colour);
    mesh.triangles.push_back({a, b, c});     // front, -y
    mesh.triangles.push_back({a2, c2, b2});  // back, +y
    quad(a, a2, b2, b);                      // bottom
    quad(a, c, c2, a2);                      // left slope
    quad(b, b2, c2, c);                      // right slope
  }
  // Cylinder about the vertical through (cx, cy), `facets` around, `rings` bands, capped.
  void column(double cx, double cy, double radius, double z0, double z1, int facets, int rings, Rgba8 colour) {
    const std::uint32_t first = std::uint32_t(mesh.positions.size());
    for (int r = 0; r <= rings; ++r) {
      const double z = z0 + (z1 - z0) * r / rings;
      // A gentle entasis: the shaft narrows by 12 % towards the top.
      const double rr = radius * (1.0 - 0.12 * double(r) / rings);
      for (int s = 0; s < facets; ++s) {
        const double phi = 2.0 * std::numbers::pi * s / facets;
        vertex(cx + rr * std::cos(phi), cy + rr * std::sin(phi), z, colour);
      }
    }
    auto at = [&](int r, int s) { return first + std::uint32_t(r * facets + (s % facets)); };
    for (int r = 0; r < rings; ++r)
      for (int s = 0; s < facets; ++s) quad(at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s));
    const std::uint32_t bottom = vertex(cx, cy, z0, colour), top = vertex(cx, cy, z1, colour);
    for (int s = 0; s < facets; ++s) {
      mesh.triangles.push_back({bottom, at(0, s + 1), at(0, s)});
      mesh.triangles.push_back({top, at(rings, s), at(rings, s + 1)});
    }
  }
};

}  // namespace

Mesh makeTemple(const GenerateOptions& options) {
  // Per column 2 s (k + 1) triangles, s facets and k rings with k ~ s / 2 (s^2 + 2 s ~ the
  // column's share); of the facet counts near that, the one whose total is nearest the request.
  const double share = std::max(0.0, double(options.triangles) - double(kFixedTriangles)) / kColumns;
  const int estimate = std::max(8, int(std::lround(std::sqrt(share + 1.0) - 1.0)));
  int facets = 8, rings = 1;
  double best = INFINITY;
  for (int s = std::max(8, estimate / 2); s <= 2 * estimate; ++s) {
    const int k = std::max(1, int(std::lround(share / (2.0 * s) - 1.0)));
    const double miss = std::abs(2.0 * s * (k + 1) - share);
    if (miss < best) best = miss, facets = s, rings = k;
  }
  Builder b{{}, options.seed};
  const Rgba8 stone{196, 190, 176, 255}, marble{232, 226, 210, 255}, wall{214, 200, 178, 255}, roof{222, 214, 196, 255};
  for (int i = 0; i < 3; ++i)  // stylobate: three steps of 0.4 m, each 0.5 m in
    b.box(-14.0 + 0.5 * i, -8.0 + 0.5 * i, 0.4 * i, 14.0 - 0.5 * i, 8.0 - 0.5 * i, 0.4 * (i + 1), stone);
  b.box(-10.0, -2.0, 1.15, 10.0, 6.0, 9.2, wall);  // cella
  for (int c = 0; c < kColumns; ++c) b.column(-12.25 + 3.5 * c, -5.5, 0.75, 1.15, 9.25, facets, rings, marble);
  b.box(-13.2, -6.6, 9.2, 13.2, 7.2, 10.6, roof);    // entablature
  b.prism(-13.2, 13.2, -6.6, 7.2, 10.6, 3.0, roof);  // pediment and roof
  return std::move(b.mesh);
}

}  // namespace patina::bake
