// The calibration solid: see calibration.h.
#include "generate/calibration.h"

#include <cmath>
#include <cstdint>
#include <numbers>

namespace patina::bake {
namespace {

constexpr double kCell = 10.0;     // the block's front face is a union of 10 x 10 mm cells
constexpr int kEdgeSegments = 16;  // each cell edge in 16 pieces (4 x 16 = 64 around a cell)
constexpr int kColumns = 9;        // 90 mm
constexpr Rgba8 kBlockColour = {200, 200, 200, 255};
constexpr Rgba8 kSphereColour = {196, 110, 72, 255};
static_assert(kEdgeSegments * 4 == kCalibrationHoleSegments, "a hole's polygon pairs with its cell's border");

struct Builder {
  Mesh mesh;
  std::uint32_t vertex(double x, double y, double z, const Vec3f& normal, const Rgba8& colour) {
    mesh.positions.push_back({float(x), float(y), float(z)});
    mesh.normals.push_back(normal);
    mesh.colors.push_back(colour);
    return std::uint32_t(mesh.positions.size() - 1);
  }
  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) { mesh.triangles.push_back({a, b, c}); }
};

int columnHeightCells(int column) { return int(std::lround(kCalibrationStepHeights[std::size_t(column) / 3] / kCell)); }
bool filled(int column, int row) {
  return column >= 0 && column < kColumns && row >= 0 && row < columnHeightCells(column);
}

// The cell (column, row)'s hole, if it has one.
const CalibrationHole* holeOf(int column, int row) {
  for (const CalibrationHole& hole : kCalibrationHoles) {
    if (int(std::floor(hole.x / kCell)) == column && int(std::floor(hole.y / kCell)) == row) return &hole;
  }
  return nullptr;
}

// Point j of the cell's border, counter-clockwise from its lower-left corner (j in [0, 64]).
std::array<double, 2> borderPoint(int column, int row, int j) {
  const double x0 = column * kCell, y0 = row * kCell, s = kCell / kEdgeSegments;
  const int side = (j / kEdgeSegments) % 4, k = j % kEdgeSegments;
  switch (side) {
    case 0: return {x0 + k * s, y0};
    case 1: return {x0 + kCell, y0 + k * s};
    case 2: return {x0 + kCell - k * s, y0 + kCell};
    default: return {x0, y0 + kCell - k * s};
  }
}

// Point j of a hole's polygon, starting at the angle of the cell's lower-left corner.
std::array<double, 2> holePoint(const CalibrationHole& hole, int j) {
  const double angle = -0.75 * std::numbers::pi + 2.0 * std::numbers::pi * j / kCalibrationHoleSegments;
  return {hole.x + kCalibrationHoleRadius * std::cos(angle), hole.y + kCalibrationHoleRadius * std::sin(angle)};
}

// One cap of the block (front: z = depth, normal +z; back: z = 0, normal -z).
void addCap(Builder& b, bool front) {
  const double z = front ? kCalibrationDepth : 0.0;
  const Vec3f normal = {0.0f, 0.0f, front ? 1.0f : -1.0f};
  auto tri = [&](std::uint32_t p, std::uint32_t q, std::uint32_t r) {
    if (front) b.triangle(p, q, r);
    else b.triangle(p, r, q);
  };
  // Border points are shared between neighbouring cells: one vertex per lattice point.
  const int lattice_w = kColumns * kEdgeSegments + 1;
  const int lattice_h = int(std::lround(kCalibrationStepHeights[0] / kCell)) * kEdgeSegments + 1;
  std::vector<std::uint32_t> lattice(std::size_t(lattice_w) * std::size_t(lattice_h), UINT32_MAX);
  auto latticeVertex = [&](int column, int row, int j) {
    const auto p = borderPoint(column, row, j);
    const auto i = int(std::lround(p[0] / kCell * kEdgeSegments)), k = int(std::lround(p[1] / kCell * kEdgeSegments));
    std::uint32_t& v = lattice[std::size_t(k) * std::size_t(lattice_w) + std::size_t(i)];
    if (v == UINT32_MAX) v = b.vertex(p[0], p[1], z, normal, kBlockColour);
    return v;
  };
  const int ring = 4 * kEdgeSegments;
  for (int column = 0; column < kColumns; ++column) {
    for (int row = 0; row < columnHeightCells(column); ++row) {
      std::vector<std::uint32_t> border;
      border.reserve(std::size_t(ring));
      for (int j = 0; j < ring; ++j) border.push_back(latticeVertex(column, row, j));
      if (const CalibrationHole* hole = holeOf(column, row)) {
        std::vector<std::uint32_t> inner;
        inner.reserve(std::size_t(ring));
        for (int j = 0; j < ring; ++j) {
          const auto p = holePoint(*hole, j);
          inner.push_back(b.vertex(p[0], p[1], z, normal, kBlockColour));
        }
        for (int j = 0; j < ring; ++j) {
          const int n = (j + 1) % ring;
          tri(border[std::size_t(j)], border[std::size_t(n)], inner[std::size_t(n)]);
          tri(border[std::size_t(j)], inner[std::size_t(n)], inner[std::size_t(j)]);
        }
      } else {
        const std::uint32_t centre = b.vertex((column + 0.5) * kCell, (row + 0.5) * kCell, z, normal, kBlockColour);
        for (int j = 0; j < ring; ++j) tri(centre, border[std::size_t(j)], border[std::size_t((j + 1) % ring)]);
      }
    }
  }
}

// A wall quad from the edge a -> b of the profile (interior on the left), z from 0 to depth;
// its own four vertices with the outward normal (dy, -dx).
void addWall(Builder& b, const std::array<double, 2>& a, const std::array<double, 2>& p, const Vec3f& normal) {
  const std::uint32_t a0 = b.vertex(a[0], a[1], 0.0, normal, kBlockColour);
  const std::uint32_t b0 = b.vertex(p[0], p[1], 0.0, normal, kBlockColour);
  const std::uint32_t b1 = b.vertex(p[0], p[1], kCalibrationDepth, normal, kBlockColour);
  const std::uint32_t a1 = b.vertex(a[0], a[1], kCalibrationDepth, normal, kBlockColour);
  b.triangle(a0, b0, b1);
  b.triangle(a0, b1, a1);
}

void addOuterWalls(Builder& b) {
  // A cell's side is on the outline when the neighbour across it is empty; its border points
  // run counter-clockwise, so the solid is on the left.
  constexpr std::array<std::array<int, 2>, 4> kAcross = {{{0, -1}, {1, 0}, {0, 1}, {-1, 0}}};
  for (int column = 0; column < kColumns; ++column) {
    for (int row = 0; row < columnHeightCells(column); ++row) {
      for (int side = 0; side < 4; ++side) {
        if (filled(column + kAcross[std::size_t(side)][0], row + kAcross[std::size_t(side)][1])) continue;
        const Vec3f normal = {float(kAcross[std::size_t(side)][0]), float(kAcross[std::size_t(side)][1]), 0.0f};
        for (int k = 0; k < kEdgeSegments; ++k) {
          const int j = side * kEdgeSegments + k;
          addWall(b, borderPoint(column, row, j), borderPoint(column, row, j + 1), normal);
        }
      }
    }
  }
}

// A hole's cylinder: shared vertices per angle, normals toward the axis (out of the solid).
void addHoleWalls(Builder& b, const CalibrationHole& hole) {
  const int n = kCalibrationHoleSegments;
  std::vector<std::uint32_t> back, front;
  back.reserve(std::size_t(n));
  front.reserve(std::size_t(n));
  for (int j = 0; j < n; ++j) {
    const auto p = holePoint(hole, j);
    const Vec3f inward = {float((hole.x - p[0]) / kCalibrationHoleRadius),
                          float((hole.y - p[1]) / kCalibrationHoleRadius), 0.0f};
    back.push_back(b.vertex(p[0], p[1], 0.0, inward, kBlockColour));
    front.push_back(b.vertex(p[0], p[1], kCalibrationDepth, inward, kBlockColour));
  }
  for (int j = 0; j < n; ++j) {
    // The hole's outline runs clockwise with the solid on its left: from point j+1 to point j.
    const auto a = std::size_t((j + 1) % n), c = std::size_t(j);
    b.triangle(back[a], back[c], front[c]);
    b.triangle(back[a], front[c], front[a]);
  }
}

void addSphere(Builder& b) {
  const auto& c = kCalibrationSphereCentre;
  const double r = kCalibrationSphereRadius;
  const int bands = kCalibrationSphereBands, sectors = kCalibrationSphereSectors;
  auto at = [&](double theta, double phi) {
    const Vec3f n = {float(std::sin(theta) * std::cos(phi)), float(std::cos(theta)),
                     float(-std::sin(theta) * std::sin(phi))};
    return b.vertex(c[0] + r * std::sin(theta) * std::cos(phi), c[1] + r * std::cos(theta),
                    c[2] - r * std::sin(theta) * std::sin(phi), n, kSphereColour);
  };
  const std::uint32_t top = at(0.0, 0.0);
  std::vector<std::uint32_t> rings;  // (bands - 1) rings of `sectors` vertices, top to bottom
  rings.reserve(std::size_t(bands - 1) * std::size_t(sectors));
  for (int i = 1; i < bands; ++i) {
    for (int j = 0; j < sectors; ++j) {
      rings.push_back(at(std::numbers::pi * i / bands, 2.0 * std::numbers::pi * j / sectors));
    }
  }
  const std::uint32_t bottom = at(std::numbers::pi, 0.0);
  auto ringVertex = [&](int i, int j) {
    return rings[std::size_t(i) * std::size_t(sectors) + std::size_t(j % sectors)];
  };
  // phi grows counter-clockwise seen from +y (x toward -z), theta from the top down.
  for (int j = 0; j < sectors; ++j) b.triangle(top, ringVertex(0, j), ringVertex(0, j + 1));
  for (int i = 0; i + 1 < bands - 1; ++i) {
    for (int j = 0; j < sectors; ++j) {
      b.triangle(ringVertex(i, j), ringVertex(i + 1, j), ringVertex(i + 1, j + 1));
      b.triangle(ringVertex(i, j), ringVertex(i + 1, j + 1), ringVertex(i, j + 1));
    }
  }
  for (int j = 0; j < sectors; ++j) b.triangle(bottom, ringVertex(bands - 2, j + 1), ringVertex(bands - 2, j));
}

}  // namespace

Mesh makeCalibrationSolid() {
  Builder b;
  addCap(b, true);
  addCap(b, false);
  addOuterWalls(b);
  for (const CalibrationHole& hole : kCalibrationHoles) addHoleWalls(b, hole);
  addSphere(b);
  return std::move(b.mesh);
}

std::vector<std::string> calibrationDescription() {
  return {
      "calibration solid, units mm, y up, front face toward +z",
      "stepped block x 0..90, z 0..20; steps 30 wide: x 0..30 y 0..40, x 30..60 y 0..30, x 60..90 y 0..20",
      "holes radius 4 through the block along z at (x,y) = (15,25) (45,15) (75,15); regular 64-gons",
      "sphere radius 20 centred at (130,20,10); 128 x 256 lat-long, within 0.006 mm of the sphere",
  };
}

}  // namespace patina::bake
