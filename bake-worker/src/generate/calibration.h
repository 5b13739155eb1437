// The calibration solid (`patina-bake generate --kind calibration`, issue 14): a closed mesh of
// known dimensions for checking technical prints (orthographic scale, section profiles). Units
// are millimetres, y is up, the front face looks along +z (a "front" print looks along -z).
//
//   Stepped block, x in [0, 90], z in [0, 20] (depth 20), three steps of width 30 along x:
//     x in [0, 30]: y in [0, 40];  x in [30, 60]: y in [0, 30];  x in [60, 90]: y in [0, 20].
//   Three holes of radius 4 drilled through the block along z, centres (x, y) =
//     (15, 25), (45, 15), (75, 15).
//   A sphere of radius 20 centred at (130, 20, 10), apart from the block (x in [110, 150]).
//
// Tessellation: each hole is a regular 64-gon (vertices on the circle; the polygon's centroid is
// the centre exactly, its inradius is r cos(pi/64)); the sphere is a latitude-longitude mesh of
// 128 bands x 256 sectors with its vertices on the sphere, so every point of the mesh lies
// within R (1 - cos(pi/128)) = 0.006 mm of the true sphere (kSphereTessellationError). Faces
// are oriented outward (counter-clockwise seen from outside); every flat face has its own
// vertices with the exact face normal, the cylinders and the sphere carry their analytic normals.
// The mesh is closed (no boundary edges) and has per-vertex colour: the block light grey, the
// sphere terracotta.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake {

struct CalibrationHole {
  double x, y;
};

inline constexpr double kCalibrationDepth = 20.0;      // block z in [0, depth]
inline constexpr double kCalibrationStepWidth = 30.0;  // each step's width along x
inline constexpr std::array<double, 3> kCalibrationStepHeights = {40.0, 30.0, 20.0};
inline constexpr double kCalibrationHoleRadius = 4.0;
inline constexpr std::array<CalibrationHole, 3> kCalibrationHoles = {{{15.0, 25.0}, {45.0, 15.0}, {75.0, 15.0}}};
inline constexpr std::array<double, 3> kCalibrationSphereCentre = {130.0, 20.0, 10.0};
inline constexpr double kCalibrationSphereRadius = 20.0;
inline constexpr int kCalibrationHoleSegments = 64;
inline constexpr int kCalibrationSphereBands = 128;
inline constexpr int kCalibrationSphereSectors = 256;
// Largest distance from a point of the sphere's mesh to the true sphere (mm).
inline constexpr double kSphereTessellationError = 0.006;

// The solid as a Mesh (origin 0, positions in mm, normals and colours set).
Mesh makeCalibrationSolid();

// The dimensions above as text, one line each: the PLY header comments of the generated file
// and the help of `patina-bake generate`.
std::vector<std::string> calibrationDescription();

}  // namespace patina::bake
