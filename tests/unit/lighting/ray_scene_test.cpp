#include "raycast/ray_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "analytic_meshes.h"

namespace patina::bake {
namespace {

Mesh unitTriangle() {
  Mesh mesh;
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.triangles = {{0, 1, 2}};
  return mesh;
}

TEST(RayScene, closestHitReportsDistanceTriangleBarycentricsAndNormal) {
  Mesh mesh = unitTriangle();
  mesh.positions.push_back({0, 0, 2});
  mesh.positions.push_back({1, 0, 2});
  mesh.positions.push_back({0, 1, 2});
  mesh.triangles.push_back({3, 4, 5});
  const RayScene scene(mesh);
  const RayHit hit = scene.intersect({0.25f, 0.5f, -1.0f}, {0, 0, 1}, 0.0f, 100.0f);
  ASSERT_TRUE(hit.hit);
  EXPECT_FLOAT_EQ(hit.distance, 1.0f);
  EXPECT_EQ(hit.triangle, 0u);
  EXPECT_NEAR(hit.u, 0.25f, 1e-6);
  EXPECT_NEAR(hit.v, 0.5f, 1e-6);
  EXPECT_FLOAT_EQ(hit.geometric_normal[2], 1.0f);
  const RayHit second = scene.intersect({0.25f, 0.5f, -1.0f}, {0, 0, 1}, 1.5f, 100.0f);
  ASSERT_TRUE(second.hit);
  EXPECT_EQ(second.triangle, 1u);
  EXPECT_FLOAT_EQ(second.distance, 3.0f);
  EXPECT_FALSE(scene.intersect({0.25f, 0.5f, -1.0f}, {0, 0, 1}, 0.0f, 0.5f).hit);
  EXPECT_FALSE(scene.intersect({2.0f, 2.0f, -1.0f}, {0, 0, 1}, 0.0f, 100.0f).hit);
}

TEST(RayScene, occludedSeesBothSidesAndRespectsInterval) {
  const RayScene scene(unitTriangle());
  EXPECT_TRUE(scene.occluded({0.2f, 0.2f, 1.0f}, {0, 0, -1}, 0.0f, 10.0f));
  EXPECT_TRUE(scene.occluded({0.2f, 0.2f, -1.0f}, {0, 0, 1}, 0.0f, 10.0f));
  EXPECT_FALSE(scene.occluded({0.2f, 0.2f, 1.0f}, {0, 0, -1}, 0.0f, 0.9f));
  EXPECT_FALSE(scene.occluded({0.2f, 0.2f, 1.0f}, {0, 0, 1}, 0.0f, 10.0f));
}

TEST(RayScene, batchesAgreeWithSingleRays) {
  const Mesh mesh = testing::relief(16);
  const RayScene scene(mesh);
  std::vector<Ray> rays;
  for (int i = 0; i < 1000; ++i) {
    const float a = 0.37f * float(i), b = 0.11f * float(i);
    rays.push_back(Ray{
        {std::cos(a) * 0.8f, std::sin(a) * 0.8f, 0.6f}, {std::cos(b) * 0.5f, std::sin(b) * 0.5f, -0.7f}, 0.0f, 5.0f});
  }
  std::vector<std::uint8_t> occluded(rays.size());
  std::vector<RayHit> hits(rays.size());
  scene.occludedBatch(rays, occluded);
  scene.intersectBatch(rays, hits);
  int some = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const RayHit single = scene.intersect(rays[i].origin, rays[i].direction, rays[i].tnear, rays[i].tfar);
    EXPECT_EQ(bool(occluded[i]), single.hit) << i;
    EXPECT_EQ(hits[i].hit, single.hit) << i;
    EXPECT_EQ(hits[i].triangle, single.triangle) << i;
    EXPECT_FLOAT_EQ(hits[i].distance, single.distance) << i;
    some += single.hit;
  }
  EXPECT_GT(some, 100);
  std::vector<std::uint8_t> short_out(3);
  try {
    scene.occludedBatch(rays, short_out);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "RayScene::occludedBatch: 1000 rays but 3 outputs");
  }
}

TEST(RayScene, fansAgreeWithSingleRays) {
  const Mesh mesh = testing::relief(16);
  const RayScene scene(mesh);
  const Vec3f origin{0.1f, -0.2f, 0.05f};
  std::vector<Vec3f> directions;
  for (int i = 0; i < 600; ++i) {  // more than one internal chunk
    const float a = 0.37f * float(i), z = std::cos(0.013f * float(i));
    const float r = std::sqrt(1.0f - z * z);
    directions.push_back({r * std::cos(a), r * std::sin(a), z});
  }
  std::vector<std::uint8_t> occluded(directions.size());
  std::vector<RayHit> hits(directions.size());
  scene.occludedFan(origin, directions, 1e-4f, 10.0f, occluded);
  scene.intersectFan(origin, directions, 1e-4f, 10.0f, hits);
  int some = 0;
  for (std::size_t i = 0; i < directions.size(); ++i) {
    const RayHit single = scene.intersect(origin, directions[i], 1e-4f, 10.0f);
    EXPECT_EQ(bool(occluded[i]), single.hit) << i;
    EXPECT_EQ(hits[i].hit, single.hit) << i;
    EXPECT_EQ(hits[i].triangle, single.triangle) << i;
    some += single.hit;
  }
  EXPECT_GT(some, 50);
  EXPECT_LT(some, 550);
}

TEST(RayScene, rejectsOutOfRangeIndex) {
  Mesh mesh = unitTriangle();
  mesh.triangles.push_back({0, 1, 7});
  try {
    const RayScene scene(mesh);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "RayScene: triangle 1: vertex index 7 out of range (3 vertices)");
  }
}

TEST(RayScene, epsilonScalesWithModelAndCoversFloatUlp) {
  const Mesh mesh = testing::flatPlane(1.0, 10);  // edges 0.2 and 0.28
  const RayScene scene(mesh);
  const float eps = scene.rayEpsilon({0, 0, 0});
  EXPECT_GT(eps, 1e-5f);
  EXPECT_LT(eps, 1e-4f);
  Mesh big = mesh;
  for (Vec3f& p : big.positions) {
    for (float& c : p) c *= 1000.0f;
  }
  const RayScene big_scene(big);
  EXPECT_NEAR(big_scene.rayEpsilon({0, 0, 0}) / eps, 1000.0f, 1.0f);
  // Far from 0 the coordinates' own precision dominates: at 1e6 a float ulp is 0.0625.
  EXPECT_GE(scene.rayEpsilon({1e6f, 0, 0}), 16 * 0.0625f);
  EXPECT_FLOAT_EQ(scene.diagonal(), std::sqrt(8.0f));
}

TEST(RayScene, farFromZeroMeshFrameStillHitsWithoutSelfIntersection) {
  // A plane whose float positions sit at 1e4: re-centring keeps the hit exact.
  Mesh mesh = testing::flatPlane(1.0, 4);
  for (Vec3f& p : mesh.positions) p[0] += 1e4f;
  const RayScene scene(mesh);
  const Vec3f p{1e4f + 0.3f, 0.1f, 0.0f};
  const Vec3f o = scene.offsetOrigin(p, {0, 0, 1});
  EXPECT_FALSE(scene.occluded(o, {0.6f, 0.0f, 0.8f}, 0.0f, 1e30f));
  const RayHit down = scene.intersect({p[0], p[1], 1.0f}, {0, 0, -1}, 0.0f, 10.0f);
  ASSERT_TRUE(down.hit);
  EXPECT_FLOAT_EQ(down.distance, 1.0f);
}

TEST(RayScene, emptyMeshNeverHits) {
  const RayScene scene(Mesh{});
  EXPECT_FALSE(scene.occluded({0, 0, 0}, {0, 0, 1}, 0.0f, 1.0f));
  EXPECT_EQ(scene.triangleCount(), 0u);
}

}  // namespace
}  // namespace patina::bake
