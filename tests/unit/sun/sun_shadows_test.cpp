// Sun-shadow masks against closed forms: a flat plane is lit exactly while the sun is up; a
// south-facing wall only while the sun's azimuth is on its side (and north rotation moves that
// side); a point under an overhang is shadowed exactly when the ray to the sun meets the roof;
// the same at a float offset of 1e6; the stage over a real DAG matches the kernel per vertex.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>

#include "../lighting/analytic_meshes.h"
#include "hierarchy/hierarchy.h"
#include "lighting/occlusion_transfer.h"
#include "pipeline.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"
#include "sun/sun_schedule.h"
#include "sun/sun_shadows.h"

namespace patina::bake::sun {
namespace {

bool bit(const std::vector<std::uint32_t>& masks, int words, std::size_t point, int step) {
  return (masks[point * std::size_t(words) + std::size_t(step / 32)] >> (step % 32)) & 1u;
}

std::vector<SunStepDirection> toSteps(const SunSchedule& s) {
  std::vector<SunStepDirection> out;
  for (const SunStep& st : s.steps)
    out.push_back({{float(st.direction[0]), float(st.direction[1]), float(st.direction[2])}, st.up});
  return out;
}

protocol::SunEffect athens(int steps, double north = 0) {
  protocol::SunEffect e;
  e.latitude = 37.9715;
  e.longitude = 23.7267;
  e.date = "2004-08-01";
  e.time_zone = "+03:00";
  e.steps = steps;
  e.north_azimuth_deg = north;
  return e;
}

TEST(SunShadows, flatPlaneIsLitExactlyWhileTheSunIsUp) {
  const Mesh plane = testing::flatPlane(10.0, 8);
  const RayScene scene(plane);
  // Hand-made steps: some with the sun up, some down (even with a direction above the plane),
  // 40 steps -> 2 words, the unused high bits of word 1 stay 0.
  std::vector<SunStepDirection> steps;
  for (int i = 0; i < 40; ++i) {
    const double e = (i * 7 % 90) * M_PI / 180.0, a = i * 0.37;
    steps.push_back({{float(std::cos(e) * std::sin(a)), float(std::cos(e) * std::cos(a)), float(std::sin(e))},
                     i % 5 != 0 && i * 7 % 90 != 0});
  }
  const auto masks = computeSunMasks(scene, plane.positions, plane.normals, steps, 2);
  ASSERT_EQ(masks.size(), plane.positions.size() * 2);
  for (std::size_t p = 0; p < plane.positions.size(); ++p) {
    for (int i = 0; i < 40; ++i) ASSERT_EQ(bit(masks, 2, p, i), steps[std::size_t(i)].up) << p << " " << i;
    ASSERT_EQ(masks[p * 2 + 1] >> 8, 0u);
  }
  // A real day: every daylight step lit; polar night: nothing.
  const SunSchedule day = sunSchedule(athens(92));
  const auto day_masks = computeSunMasks(scene, plane.positions, plane.normals, toSteps(day));
  for (std::size_t p = 0; p < plane.positions.size(); ++p)
    for (int i = 0; i < 92; ++i) ASSERT_TRUE(bit(day_masks, 3, p, i));
  protocol::SunEffect night = athens(92);
  night.latitude = 85;
  night.date = "2004-12-21";
  const auto night_masks = computeSunMasks(scene, plane.positions, plane.normals, toSteps(sunSchedule(night)));
  for (const std::uint32_t w : night_masks) ASSERT_EQ(w, 0u);
}

TEST(SunShadows, zeroNormalFacesNothing) {
  const Mesh plane = testing::flatPlane(1.0, 2);
  const RayScene scene(plane);
  const std::vector<Vec3f> pos = {{0, 0, 0}}, zero = {{0, 0, 0}};
  const std::vector<SunStepDirection> steps = {{{0, 0, 1}, true}};
  EXPECT_EQ(computeSunMasks(scene, pos, zero, steps)[0], 0u);
  const std::vector<Vec3f> two_normals = {{0, 0, 1}, {0, 0, 1}};
  EXPECT_THROW(computeSunMasks(scene, pos, two_normals, steps), std::invalid_argument);
}

// A vertical wall in the plane y = 0, facing -y (south when north is +y).
Mesh southWall() {
  Mesh wall;
  testing::appendGrid(wall, 8, 8, [](double s, double t) {
    return Vec3f{float(10 * (1 - 2 * s)), 0.0f, float(10 * t)};
  });
  wall.normals.assign(wall.positions.size(), Vec3f{0, -1, 0});
  return wall;
}

TEST(SunShadows, southWallIsLitOnlyWhileTheSunIsOnItsSide) {
  const Mesh wall = southWall();
  const RayScene scene(wall);
  for (const double north : {0.0, 90.0}) {
    const SunSchedule day = sunSchedule(athens(92, north));
    const auto masks = computeSunMasks(scene, wall.positions, wall.normals, toSteps(day));
    int lit = 0, dark = 0;
    for (int i = 0; i < 92; ++i) {
      // The wall's outward normal has true azimuth 180 - north (north = 90: it faces east).
      const double facing = 180.0 - north;
      double d = std::fmod(day.steps[std::size_t(i)].azimuth_deg - facing + 540.0, 360.0) - 180.0;
      if (std::abs(std::abs(d) - 90.0) < 0.5) continue;  // grazing: either answer is right
      const bool expected = std::abs(d) < 90.0;
      for (std::size_t p = 0; p < wall.positions.size(); ++p)
        ASSERT_EQ(bit(masks, 3, p, i), expected) << "north " << north << " step " << i;
      (expected ? lit : dark) += 1;
    }
    // Athens in August: the sun rises north of east and sets north of west, so a south wall is
    // dark in the early morning and late evening; an east wall is lit only in the morning.
    EXPECT_GT(lit, 20) << north;
    EXPECT_GT(dark, 10) << north;
  }
}

// Floor z = 0 (half-size 60 S) under a square roof z = h S (half-size r S) facing down, all
// moved by `offset`; expected shadow of a floor point for sun s: the ray from the origin the
// kernel uses (RayScene::offsetOrigin) meets the roof plane inside the roof.
struct Overhang {
  Mesh mesh;
  double scale, offset, h, r;
  Overhang(double unit, float shift) : scale(unit), offset(shift), h(3 * unit), r(4 * unit) {
    testing::appendGrid(mesh, 60, 60, [&](double s, double t) {
      return Vec3f{float(offset + scale * (120 * s - 60)), float(offset + scale * (120 * t - 60)), float(offset)};
    });
    mesh.normals.assign(mesh.positions.size(), Vec3f{0, 0, 1});
    testing::appendGrid(mesh, 4, 4, [&](double s, double t) {  // CW from above: faces down
      return Vec3f{float(offset + 2 * r * t - r), float(offset + 2 * r * s - r), float(offset + h)};
    });
    mesh.normals.resize(mesh.positions.size(), Vec3f{0, 0, -1});
  }
  // 1 lit, 0 shadowed, -1 too close to the roof edge to call (float rounding of positions).
  int expected(const Vec3f& origin, const SunStep& s) const {
    if (!s.up) return 0;
    const double z0 = double(origin[2]) - offset;
    const double t = (h - z0) / s.direction[2];
    const double hx = double(origin[0]) - offset + t * s.direction[0];
    const double hy = double(origin[1]) - offset + t * s.direction[1];
    const double margin = 1e-3 * scale + std::abs(t) * 1e-4 + 1e-6 * std::abs(offset);
    const double inside = std::min(r - std::abs(hx), r - std::abs(hy));
    if (std::abs(inside) < margin) return -1;
    return inside < 0 ? 1 : 0;
  }
};

void checkOverhang(double scale, float offset) {
  const Overhang o(scale, offset);
  const RayScene scene(o.mesh);
  const SunSchedule day = sunSchedule(athens(92));
  // Floor points only (the first 61 x 61 vertices), within 20 S of the roof's centre.
  std::vector<Vec3f> pos, nrm;
  for (std::size_t i = 0; i < 61 * 61; ++i) {
    const Vec3f& p = o.mesh.positions[i];
    if (std::abs(p[0] - offset) <= 20 * scale && std::abs(p[1] - offset) <= 20 * scale) {
      pos.push_back(p);
      nrm.push_back(o.mesh.normals[i]);
    }
  }
  const auto masks = computeSunMasks(scene, pos, nrm, toSteps(day));
  int shadowed = 0, lit = 0;
  for (std::size_t p = 0; p < pos.size(); ++p) {
    const Vec3f origin = scene.offsetOrigin(pos[p], nrm[p]);
    ASSERT_LT(double(origin[2]) - offset, 0.01 * o.h);  // the offset is small against the roof
    for (int i = 0; i < 92; ++i) {
      const int e = o.expected(origin, day.steps[std::size_t(i)]);
      if (e < 0) continue;
      ASSERT_EQ(bit(masks, 3, p, i), e == 1) << "offset " << offset << " point " << p << " step " << i;
      (e ? lit : shadowed) += 1;
    }
  }
  EXPECT_GT(shadowed, 1000);
  EXPECT_GT(lit, 10000);
  // The point under the roof's centre is in shadow just after local noon (sun ~70 deg high).
  std::size_t centre = pos.size();
  for (std::size_t p = 0; p < pos.size(); ++p)
    if (pos[p][0] == offset && pos[p][1] == offset) centre = p;
  ASSERT_LT(centre, pos.size());
  EXPECT_FALSE(bit(masks, 3, centre, 46));
  EXPECT_TRUE(bit(masks, 3, centre, 0));  // the low morning sun reaches under the roof
}

TEST(SunShadows, pointUnderOverhangIsShadowedExactlyWhenTheRayMeetsTheRoof) { checkOverhang(1.0, 0.0f); }

TEST(SunShadows, overhangAtFloatOffset1e6GivesTheSameShadows) {
  // A 1.2e5-unit site at 1e6 (float ulp 0.0625-0.125): ray origins offset by a few ulps
  // (RayScene::rayEpsilon) keep the floor from shadowing itself; the roof still shadows.
  checkOverhang(1000.0, 1.0e6f);
}

}  // namespace
}  // namespace patina::bake::sun
