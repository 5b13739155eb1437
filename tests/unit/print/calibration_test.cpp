// The calibration solid (generate/calibration.h): closed and outward-oriented (every edge, keyed
// by its end positions, used once in each direction), its volume the closed form of its stated
// dimensions, its bounds the stated ones, and the PLY carrying the dimensions as comments.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include "generate/calibration.h"
#include "generate/generate.h"

namespace patina::bake {
namespace {

using Key = std::array<float, 3>;

TEST(CalibrationSolid, isClosedWithEveryEdgeUsedOnceEachWay) {
  const Mesh mesh = makeCalibrationSolid();
  std::map<std::pair<Key, Key>, int> directed;
  for (const Triangle& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) ++directed[{mesh.positions[t[e]], mesh.positions[t[(e + 1) % 3]]}];
  }
  std::size_t unmatched = 0, repeated = 0;
  for (const auto& [edge, count] : directed) {
    if (count != 1) ++repeated;
    auto reverse = directed.find({edge.second, edge.first});
    if (reverse == directed.end() || reverse->second != count) ++unmatched;
  }
  EXPECT_EQ(unmatched, 0u);
  EXPECT_EQ(repeated, 0u);
  EXPECT_EQ(mesh.normals.size(), mesh.positions.size());
  EXPECT_EQ(mesh.colors.size(), mesh.positions.size());
}

TEST(CalibrationSolid, volumeAndBoundsAreThoseOfItsStatedDimensions) {
  const Mesh mesh = makeCalibrationSolid();
  double volume = 0;  // divergence theorem: positive when the faces point outward
  for (const Triangle& t : mesh.triangles) {
    const Vec3f& a = mesh.positions[t[0]];
    const Vec3f& b = mesh.positions[t[1]];
    const Vec3f& c = mesh.positions[t[2]];
    volume += (double(a[0]) * (double(b[1]) * c[2] - double(b[2]) * c[1]) -
               double(a[1]) * (double(b[0]) * c[2] - double(b[2]) * c[0]) +
               double(a[2]) * (double(b[0]) * c[1] - double(b[1]) * c[0])) /
              6.0;
  }
  double profile = 0;
  for (double h : kCalibrationStepHeights) profile += kCalibrationStepWidth * h;
  const int n = kCalibrationHoleSegments;
  const double polygon = 0.5 * n * kCalibrationHoleRadius * kCalibrationHoleRadius * std::sin(2 * std::numbers::pi / n);
  const double block = (profile - 3 * polygon) * kCalibrationDepth;
  const double r = kCalibrationSphereRadius;
  const double sphere = 4.0 / 3.0 * std::numbers::pi * r * r * r;
  // The inscribed sphere mesh lies within kSphereTessellationError inside the sphere.
  const double slack = 4 * std::numbers::pi * r * r * kSphereTessellationError;
  EXPECT_LT(volume, block + sphere + 1e-3);
  EXPECT_GT(volume, block + sphere - slack);
  std::array<double, 3> lo{1e9, 1e9, 1e9}, hi{-1e9, -1e9, -1e9};
  for (const Vec3f& p : mesh.positions) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], double(p[k]));
      hi[k] = std::max(hi[k], double(p[k]));
    }
  }
  EXPECT_DOUBLE_EQ(lo[0], 0.0);
  EXPECT_DOUBLE_EQ(lo[1], 0.0);
  EXPECT_NEAR(lo[2], -10.0, 1e-5);  // the sphere's back
  EXPECT_NEAR(hi[0], 150.0, 1e-5);  // the sphere's right
  EXPECT_DOUBLE_EQ(hi[1], 40.0);
  EXPECT_NEAR(hi[2], 30.0, 1e-5);
}

TEST(CalibrationSolid, generateWritesItsDimensionsIntoThePlyHeader) {
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("patina-calibration-" + std::to_string(::getpid()) + ".ply");
  GenerateOptions options;
  options.kind = "calibration";
  auto mesh = generateMesh(options);
  ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
  ASSERT_TRUE(writePly(*mesh, file, calibrationDescription()).isOk());
  std::ifstream in(file, std::ios::binary);
  std::string header, line;
  while (std::getline(in, line) && line != "end_header") header.append(line).append("\n");
  std::filesystem::remove(file);
  for (const std::string& comment : calibrationDescription()) {
    EXPECT_NE(header.find("comment " + comment + "\n"), std::string::npos) << header;
  }
  EXPECT_NE(header.find("sphere radius 20 centred at (130,20,10)"), std::string::npos);
}

}  // namespace
}  // namespace patina::bake
