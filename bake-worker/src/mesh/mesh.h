// The in-memory triangle mesh every bake stage works on.
//
// Positions are stored in float relative to `origin` (double, world units): a site scan at
// UTM-size offsets (1e6 m) keeps its millimetres because the offset lives in `origin` and the
// float part spans only the object (float ulp at 1 km is 0.06 mm). World position of vertex i =
// origin + positions[i] (computed in double).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace patina::bake {

using Vec3f = std::array<float, 3>;
using Vec3d = std::array<double, 3>;
using Rgba8 = std::array<std::uint8_t, 4>;
using Triangle = std::array<std::uint32_t, 3>;

struct Mesh {
  Vec3d origin{0.0, 0.0, 0.0};
  std::vector<Vec3f> positions;  // relative to origin
  std::vector<Vec3f> normals;    // empty, or one unit normal per vertex
  std::vector<Rgba8> colors;     // empty, or one sRGB colour per vertex
  std::vector<Triangle> triangles;

  std::size_t vertexCount() const { return positions.size(); }
  std::size_t triangleCount() const { return triangles.size(); }
  bool hasNormals() const { return !normals.empty(); }
  bool hasColors() const { return !colors.empty(); }
};

}  // namespace patina::bake
