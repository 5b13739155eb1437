// Analytic, convergence and stability tests of the lighting kernels (issue 7 "Done when").
// Tolerances come from the Monte-Carlo error: per point the iid bound sigma <= 0.5/sqrt(k)
// (BAKE-NOTES; the low-discrepancy sets do better), a mean over m points sigma/sqrt(m); each
// assertion allows 4 sigma plus the stated geometric bias.
#include "lighting/occlusion_transfer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

#include "analytic_meshes.h"
#include "lighting/spherical_harmonics.h"
#include "raycast/ray_scene.h"

namespace patina::bake::lighting {
namespace {

using testing::flatPlane;
using testing::floorAndWall;
using testing::hemisphericalBowl;
using testing::relief;
using testing::vGroove;

double iidSigma(int k) { return 0.5 / std::sqrt(double(k)); }

double mean(const std::vector<float>& v) { return std::accumulate(v.begin(), v.end(), 0.0) / double(v.size()); }

std::vector<float> ao(const Mesh& mesh, const std::vector<Vec3f>& p, const std::vector<Vec3f>& n,
                      TransferOptions options) {
  const RayScene scene(mesh);
  return computeAmbientOcclusion(scene, mesh, SurfacePoints{p, n, {}}, options);
}

TEST(AmbientOcclusion, flatPlaneIsFullyOpen) {
  const Mesh mesh = flatPlane(10.0, 20);
  TransferOptions options;
  options.rays = 256;
  const RayScene scene(mesh);
  const auto values = computeAmbientOcclusion(scene, mesh, SurfacePoints{mesh.positions, mesh.normals, {}}, options);
  ASSERT_EQ(values.size(), mesh.positions.size());
  for (const float v : values) EXPECT_EQ(v, 1.0f);
}

class VGrooveApex : public ::testing::TestWithParam<double> {};

TEST_P(VGrooveApex, apexOfLongVGrooveHasAoSinAlpha) {
  const double alpha = GetParam() * std::numbers::pi / 180.0;
  const Mesh mesh = vGroove(alpha, 200.0, 200.0, 40);
  constexpr int kPoints = 64, kRays = 1024;
  std::vector<Vec3f> p, n;
  for (int i = 0; i < kPoints; ++i) {
    p.push_back({0.0f, float(-10.0 + 20.0 * i / kPoints), 0.0f});
    n.push_back({0.0f, 0.0f, 1.0f});
  }
  TransferOptions options;
  options.rays = kRays;
  const auto values = ao(mesh, p, n, options);
  const double expected = std::sin(alpha);
  // Bias: the origin offset (~1e-4 x 7 units) over 200-unit walls, < 1e-3.
  EXPECT_NEAR(mean(values), expected, 4 * iidSigma(kRays) / std::sqrt(kPoints) + 1e-3);
  for (const float v : values) EXPECT_NEAR(v, expected, 4 * iidSigma(kRays));
}

INSTANTIATE_TEST_SUITE_P(HalfAngles, VGrooveApex, ::testing::Values(30.0, 45.0, 60.0));

TEST(AmbientOcclusion, vGrooveWallPointHasAoSinSquaredAlpha) {
  const double alpha = 45.0 * std::numbers::pi / 180.0;
  const Mesh mesh = vGroove(alpha, 200.0, 200.0, 40);
  // A point 5 units up the right wall, normal perpendicular to it (pointing into the groove).
  std::vector<Vec3f> p, n;
  for (int i = 0; i < 32; ++i) {
    p.push_back({float(5 * std::sin(alpha)), float(-5.0 + 10.0 * i / 32), float(5 * std::cos(alpha))});
    n.push_back({float(-std::cos(alpha)), 0.0f, float(std::sin(alpha))});
  }
  TransferOptions options;
  options.rays = 1024;
  const auto values = ao(mesh, p, n, options);
  // Finite walls: the far wall spans 200 units seen from 5 units away, bias < 0.01.
  EXPECT_NEAR(mean(values), std::sin(alpha) * std::sin(alpha), 4 * iidSigma(1024) / std::sqrt(32.0) + 0.01);
}

// (1/pi) * integral over the hemisphere of the open directions for a floor point at distance d
// from a wall of height h (and half-length `extent` along y), midpoint rule in (theta, phi).
double floorNextToWallAo(double d, double h, double extent) {
  constexpr int kTheta = 1500, kPhi = 3000;
  double occluded = 0.0;
  for (int i = 0; i < kTheta; ++i) {
    const double theta = 0.5 * std::numbers::pi * (i + 0.5) / kTheta;
    const double dz = std::cos(theta), s = std::sin(theta);
    double ring = 0.0;
    for (int j = 0; j < kPhi; ++j) {
      const double phi = 2 * std::numbers::pi * (j + 0.5) / kPhi;
      const double dx = s * std::cos(phi), dy = s * std::sin(phi);
      if (dx >= 0.0) continue;
      const double t = d / -dx;
      if (t * dz < h && std::fabs(t * dy) < extent) ring += 1.0;
    }
    occluded += ring * dz * s;
  }
  const double dw = (0.5 * std::numbers::pi / kTheta) * (2 * std::numbers::pi / kPhi);
  return 1.0 - occluded * dw / std::numbers::pi;
}

TEST(AmbientOcclusion, floorNextToTallWallHasAoOneHalf) {
  const Mesh mesh = floorAndWall(400.0, 200.0, 40);
  std::vector<Vec3f> p, n;
  for (int i = 0; i < 64; ++i) {
    p.push_back({1.0f, float(-1.0 + 2.0 * i / 64), 0.0f});
    n.push_back({0.0f, 0.0f, 1.0f});
  }
  TransferOptions options;
  options.rays = 1024;
  const auto values = ao(mesh, p, n, options);
  // An infinite wall gives exactly 1/2; this one (400 high, 400 long, seen from 1 unit) differs
  // by < 0.003 (numerical integration of the finite wall says by how much).
  const double finite = floorNextToWallAo(1.0, 400.0, 200.0);
  EXPECT_NEAR(finite, 0.5, 0.003);
  EXPECT_NEAR(mean(values), 0.5, 4 * iidSigma(1024) / 8.0 + 0.003);
  EXPECT_NEAR(mean(values), finite, 4 * iidSigma(1024) / 8.0 + 1e-3);
}

TEST(AmbientOcclusion, floorNextToLowWallMatchesNumericalIntegration) {
  const Mesh mesh = floorAndWall(1.0, 200.0, 40);
  for (const double d : {0.5, 1.0, 2.0}) {
    std::vector<Vec3f> p, n;
    for (int i = 0; i < 64; ++i) {
      p.push_back({float(d), float(-1.0 + 2.0 * i / 64), 0.0f});
      n.push_back({0.0f, 0.0f, 1.0f});
    }
    TransferOptions options;
    options.rays = 1024;
    const auto values = ao(mesh, p, n, options);
    const double integrated = floorNextToWallAo(d, 1.0, 200.0);
    // Cross-check of the integrator: view factor of an infinite strip, 1/2 (1 - d/sqrt(d^2+h^2)).
    EXPECT_NEAR(integrated, 1.0 - 0.5 * (1.0 - d / std::sqrt(d * d + 1.0)), 2e-3) << "d=" << d;
    EXPECT_NEAR(mean(values), integrated, 4 * iidSigma(1024) / 8.0 + 1e-3) << "d=" << d;
  }
}

std::vector<std::size_t> bowlInterior(const Mesh& mesh) {
  std::vector<std::size_t> ids;
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    if (mesh.positions[i][2] < -0.2f) ids.push_back(i);  // away from the rim's last ring
  }
  return ids;
}

TEST(AmbientOcclusion, hemisphericalBowlInteriorHasAoOneHalf) {
  const Mesh mesh = hemisphericalBowl(1.0, 32, 64);
  std::vector<Vec3f> p, n;
  for (const std::size_t i : bowlInterior(mesh)) {
    p.push_back(mesh.positions[i]);
    n.push_back(mesh.normals[i]);
  }
  TransferOptions options;
  options.rays = 256;
  const auto values = ao(mesh, p, n, options);
  // Facets: chords of a 32-ring tessellation sit inside the sphere by < 0.1% of r.
  EXPECT_NEAR(mean(values), 0.5, 4 * iidSigma(256) / std::sqrt(double(p.size())) + 0.005);
  for (const float v : values) EXPECT_NEAR(v, 0.5, 4 * iidSigma(256) + 0.01);
}

TEST(AmbientOcclusion, bowlWithBouncesReachesClosedFormIrradiance) {
  const Mesh mesh = hemisphericalBowl(1.0, 24, 48);
  std::vector<Vec3f> p, n;
  for (const std::size_t i : bowlInterior(mesh)) {
    p.push_back(mesh.positions[i]);
    n.push_back(mesh.normals[i]);
  }
  const RayScene scene(mesh);
  for (const float rho : {0.5f, 0.9f}) {
    double series = 0.0, term = 0.5;
    for (int b = 0; b <= 3; ++b) {
      TransferOptions options;
      options.rays = 128;
      options.bounces = b;
      options.albedo = rho;
      const auto values = computeAmbientOcclusion(scene, mesh, SurfacePoints{p, n, {}}, options);
      // b bounces: E_b = 0.5 * sum_{i<=b} (0.5 rho)^i, which tends to 0.5 / (1 - 0.5 rho).
      series += term;
      term *= 0.5 * rho;
      EXPECT_NEAR(mean(values), series, 4 * iidSigma(128) / std::sqrt(double(p.size())) + 0.01)
          << "rho=" << rho << " bounces=" << b;
      if (b == 3) {
        const double limit = 0.5 / (1.0 - 0.5 * rho);
        EXPECT_NEAR(mean(values), limit, limit - series + 0.01) << "rho=" << rho;
      }
      for (const float v : values) {
        EXPECT_GE(v, 0.0f);
        EXPECT_LE(v, 1.0f);
      }
    }
  }
}

TEST(AmbientOcclusion, obscuranceWeightsNearOccludersMore) {
  // Floor next to a tall wall: AO = 1/2; obscurance with dmax large equals AO, with dmax tiny
  // everything reads open, and in between it lies in (1/2, 1).
  const Mesh mesh = floorAndWall(400.0, 200.0, 40);
  std::vector<Vec3f> p(16, Vec3f{1.0f, 0.0f, 0.0f}), n(16, Vec3f{0.0f, 0.0f, 1.0f});
  for (int i = 0; i < 16; ++i) p[i][1] = float(i) / 16;
  const RayScene scene(mesh);
  TransferOptions options;
  options.rays = 512;
  options.obscurance = true;
  options.obscurance_distance = 1e-4f;
  EXPECT_NEAR(mean(computeAmbientOcclusion(scene, mesh, {p, n, {}}, options)), 1.0, 1e-6);
  options.obscurance_distance = 5.0f;
  const double mid = mean(computeAmbientOcclusion(scene, mesh, {p, n, {}}, options));
  EXPECT_GT(mid, 0.55);
  EXPECT_LT(mid, 0.95);
  options.obscurance_distance = 1e6f;
  EXPECT_NEAR(mean(computeAmbientOcclusion(scene, mesh, {p, n, {}}, options)), 0.5, 0.01);
}

TEST(AmbientOcclusion, maxDistanceIgnoresFarOccluders) {
  const Mesh mesh = floorAndWall(400.0, 200.0, 40);
  std::vector<Vec3f> p{{10.0f, 0.0f, 0.0f}}, n{{0.0f, 0.0f, 1.0f}};
  TransferOptions options;
  options.rays = 512;
  options.max_distance = 5.0f;  // the wall is 10 away
  EXPECT_EQ(ao(mesh, p, n, options)[0], 1.0f);
  options.max_distance.reset();
  EXPECT_NEAR(ao(mesh, p, n, options)[0], 0.5, 4 * iidSigma(512));
}

// RMS of (values - reference).
double rms(const std::vector<float>& a, const std::vector<float>& ref) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (double(a[i]) - ref[i]) * (double(a[i]) - ref[i]);
  return std::sqrt(s / double(a.size()));
}

TEST(AmbientOcclusion, convergesToReferenceAsOneOverSqrtRays) {
  const Mesh mesh = relief(48);
  const RayScene scene(mesh);
  const std::vector<Vec3f> normals = areaWeightedNormals(mesh);
  std::vector<Vec3f> p, n;
  for (std::size_t i = 0; i < mesh.positions.size(); i += 7) {
    p.push_back(mesh.positions[i]);
    n.push_back(normals[i]);
  }
  TransferOptions options;
  options.rays = 4096;
  options.seed = 99;  // the reference uses other directions than the estimates
  const auto reference = computeAmbientOcclusion(scene, mesh, {p, n, {}}, options);
  EXPECT_LT(*std::min_element(reference.begin(), reference.end()), 0.8f);  // not trivially open
  std::vector<double> errors;
  for (const int k : {16, 64, 256}) {
    options.rays = k;
    options.seed = 1;
    errors.push_back(rms(computeAmbientOcclusion(scene, mesh, {p, n, {}}, options), reference));
    // Never worse than iid sampling (plus the reference's own error).
    EXPECT_LT(errors.back(), iidSigma(k) + iidSigma(4096)) << "k=" << k;
  }
  // 16x the rays: at least the 4x of 1/sqrt(k) (low-discrepancy sets reach ~8x), with slack.
  EXPECT_GT(errors[0] / errors[2], 3.0);
  EXPECT_GT(errors[0] / errors[1], 1.6);
}

TEST(ShTransfer, constantEnvironmentProjectsExactly) {
  for (const int order : {1, 2}) {
    const auto l = projectEnvironment([](const Vec3d&) { return 1.0; }, order);
    ASSERT_EQ(int(l.size()), shCoefficientCount(order));
    EXPECT_NEAR(l[0], 2.0 * std::sqrt(std::numbers::pi), 1e-12);
    for (std::size_t j = 1; j < l.size(); ++j) EXPECT_NEAR(l[j], 0.0, 1e-12) << j;
    for (const Vec3d d : {Vec3d{0, 0, 1}, Vec3d{1, 0, 0}, Vec3d{0.6, -0.8, 0}, Vec3d{0, 0.6, -0.8}}) {
      EXPECT_NEAR(evaluateSh(l, order, d), 1.0, 1e-12);
    }
  }
}

TEST(ShTransfer, bandLimitedEnvironmentRoundTrips) {
  // L(w) = 0.7 + 0.3 z + 0.2 xy is in band 0-2: projection and reconstruction reproduce it.
  auto env = [](const Vec3d& d) { return 0.7 + 0.3 * d[2] + 0.2 * d[0] * d[1]; };
  const auto l = projectEnvironment(env, 2);
  for (const Vec3d d : {Vec3d{0, 0, 1}, Vec3d{0.6, 0.8, 0}, Vec3d{0.48, 0.64, 0.6}}) {
    EXPECT_NEAR(evaluateSh(l, 2, d), env(d), 1e-12);
  }
}

TEST(ShTransfer, hemisphericalVisibilityHasKnownCoefficients) {
  // BAKE-NOTES: V00 = sqrt(pi), V10 = sqrt(3 pi)/2, V20 = 0 for visibility of the upper half.
  // The step at z = 0 is not band-limited: an even Gauss rule gets V00 exactly (the positive
  // nodes' weights sum to 1) and the others to O(1/rings^2).
  const auto l = projectEnvironment([](const Vec3d& d) { return d[2] > 0 ? 1.0 : 0.0; }, 2, 64);
  EXPECT_NEAR(l[0], std::sqrt(std::numbers::pi), 1e-12);
  EXPECT_NEAR(l[2], std::sqrt(3 * std::numbers::pi) / 2, 1e-3);
  EXPECT_NEAR(l[6], 0.0, 1e-3);
  for (const int j : {1, 3, 4, 5, 7, 8}) EXPECT_NEAR(l[j], 0.0, 1e-12) << j;
}

TEST(ShTransfer, openPlaneTransferIsTheLambertKernel) {
  const Mesh mesh = flatPlane(10.0, 10);
  const RayScene scene(mesh);
  std::vector<Vec3f> p(32, Vec3f{0, 0, 0}), n(32, Vec3f{0, 0, 1});
  for (int i = 0; i < 32; ++i) p[i][0] = float(i) / 8;
  TransferOptions options;
  options.rays = 256;
  options.sh_order = 2;
  const auto t = computeTransfer(scene, mesh, {p, n, {}}, options);
  ASSERT_EQ(t.size(), 32u * 9u);
  // (1/pi) * integral max(z,0) Y_j: Y00, (2/3) 0.488603, (1/4) 0.315392 * 2 ... for j = 0, 2, 6.
  const double y00 = 0.28209479177387814, y10 = 0.4886025119029199 * 2.0 / 3.0, y20 = 0.31539156525252005 / 2.0;
  for (int i = 0; i < 32; ++i) {
    EXPECT_NEAR(t[i * 9 + 0], y00, 1e-6);  // every ray is open: exact
    EXPECT_NEAR(t[i * 9 + 2], y10, 0.02);
    EXPECT_NEAR(t[i * 9 + 6], y20, 0.02);
    for (const int j : {1, 3, 4, 5, 7, 8}) EXPECT_NEAR(t[i * 9 + j], 0.0, 0.02) << j;
  }
}

TEST(ShTransfer, unitSkyThroughShEqualsAo) {
  // E = sum_j L_j t_j with the unit sky's L = (2 sqrt(pi), 0, ...) is exactly the AO of the
  // same rays: the SH path and the scalar path agree.
  const Mesh mesh = relief(24);
  const RayScene scene(mesh);
  const auto normals = areaWeightedNormals(mesh);
  TransferOptions options;
  options.rays = 64;
  const auto a = computeAmbientOcclusion(scene, mesh, {mesh.positions, normals, {}}, options);
  for (const int order : {1, 2}) {
    options.sh_order = order;
    const int c = shCoefficientCount(order);
    const auto t = computeTransfer(scene, mesh, {mesh.positions, normals, {}}, options);
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_NEAR(2.0 * std::sqrt(std::numbers::pi) * t[i * c], a[i], 1e-5) << i;
    }
  }
}

TEST(ShTransfer, bouncesAddLightInTheBowl) {
  const Mesh mesh = hemisphericalBowl(1.0, 16, 32);
  const RayScene scene(mesh);
  std::vector<Vec3f> p, n;
  for (const std::size_t i : bowlInterior(mesh)) {
    p.push_back(mesh.positions[i]);
    n.push_back(mesh.normals[i]);
  }
  TransferOptions options;
  options.rays = 128;
  options.sh_order = 1;
  options.bounces = 2;
  options.albedo = 0.5f;
  const auto t = computeTransfer(scene, mesh, {p, n, {}}, options);
  double e = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) e += 2.0 * std::sqrt(std::numbers::pi) * t[i * 4];
  e /= double(p.size());
  EXPECT_NEAR(e, 0.5 * (1 + 0.25 + 0.0625), 0.015);
}

std::vector<std::uint64_t> indexIds(std::size_t n) {
  std::vector<std::uint64_t> ids(n);
  std::iota(ids.begin(), ids.end(), 0);
  return ids;
}

Mesh transformed(Mesh mesh, double scale, const Vec3d& origin, const Vec3f& float_shift) {
  mesh.origin = origin;
  for (Vec3f& p : mesh.positions) {
    for (int a = 0; a < 3; ++a) p[a] = float(double(p[a]) * scale + float_shift[a]);
  }
  return mesh;
}

// Largest |a - b|: with the same directions, only rays that graze an edge can flip.
void expectSameAo(const std::vector<float>& a, const std::vector<float>& b, int k, const char* what) {
  ASSERT_EQ(a.size(), b.size());
  double worst = 0.0, sum = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    worst = std::max(worst, std::fabs(double(a[i]) - b[i]));
    sum += std::fabs(double(a[i]) - b[i]);
  }
  EXPECT_LE(sum / double(a.size()), iidSigma(k) / 10) << what;  // mean well inside MC noise
  EXPECT_LE(worst, 4 * iidSigma(k)) << what;
}

TEST(Stability, translationAndScaleDoNotChangeAo) {
  const Mesh base = relief(32);
  const auto normals = areaWeightedNormals(base);
  const auto ids = indexIds(base.positions.size());
  TransferOptions options;
  options.rays = 128;
  auto run = [&](const Mesh& mesh) {
    const RayScene scene(mesh);
    return computeAmbientOcclusion(scene, mesh, {mesh.positions, normals, ids}, options);
  };
  const auto reference = run(base);
  // Moved by 1e6 through the origin (as ingest does): the float data is the same, so is AO.
  EXPECT_EQ(run(transformed(base, 1.0, {1e6, -1e6, 1e6}, {0, 0, 0})), reference);
  // Moved by 1e3 inside the float positions (ulp 6e-5 on a 2-unit model).
  expectSameAo(run(transformed(base, 1.0, {0, 0, 0}, {1000.0f, -1000.0f, 500.0f})), reference, options.rays,
               "float shift 1e3");
  expectSameAo(run(transformed(base, 1e-3, {0, 0, 0}, {0, 0, 0})), reference, options.rays, "scale 1e-3");
  expectSameAo(run(transformed(base, 1e3, {0, 0, 0}, {0, 0, 0})), reference, options.rays, "scale 1e3");
  // A 2e4-unit site whose float positions sit at 1e6 (ulp 0.0625, edges ~600): the ulp term of
  // the ray epsilon keeps walls from shadowing themselves (BAKE-NOTES: "wall reads 0").
  const auto site = run(transformed(base, 1e4, {0, 0, 0}, {0, 0, 0}));
  expectSameAo(run(transformed(base, 1e4, {0, 0, 0}, {1e6f, 1e6f, 0.0f})), site, options.rays,
               "scale 1e4, float shift 1e6");
  // The same through maxDistance, which scales with the model.
  options.max_distance = 0.3f;
  const auto bounded = run(base);
  options.max_distance = 0.3e3f;
  expectSameAo(run(transformed(base, 1e3, {0, 0, 0}, {0, 0, 0})), bounded, options.rays, "scale 1e3 with maxDistance");
}

TEST(Stability, degenerateInputGivesFiniteValuesInUnitRange) {
  Mesh mesh = relief(16);
  const std::uint32_t n0 = std::uint32_t(mesh.positions.size());
  // Zero-area triangles (repeated vertex, collinear), a sliver, a coincident copy of the surface.
  mesh.positions.push_back({0.1f, 0.1f, 0.5f});
  mesh.positions.push_back({0.2f, 0.2f, 0.5f});
  mesh.positions.push_back({0.3f, 0.3f, 0.5f});
  mesh.positions.push_back({0.3f, 0.3f + 1e-7f, 0.5f});
  mesh.triangles.push_back({n0, n0, n0 + 1});
  mesh.triangles.push_back({n0, n0 + 1, n0 + 2});
  mesh.triangles.push_back({n0, n0 + 2, n0 + 3});
  const std::size_t original = mesh.triangles.size();
  for (std::size_t t = 0; t < original - 3; ++t) mesh.triangles.push_back(mesh.triangles[t]);
  const RayScene scene(mesh);
  std::vector<Vec3f> normals = areaWeightedNormals(mesh);
  std::vector<Vec3f> positions = mesh.positions;
  // Zero-length, NaN and huge normals; a NaN position.
  normals[0] = {0, 0, 0};
  normals[1] = {std::numeric_limits<float>::quiet_NaN(), 0, 1};
  normals[2] = {1e30f, 1e30f, 1e30f};
  positions[3] = {std::numeric_limits<float>::quiet_NaN(), 0, 0};
  EXPECT_EQ(normals[n0][0], 0.0f);  // the degenerate-only vertices got no normal
  for (const int order : {-1, 1, 2}) {
    for (const int bounces : {0, 2}) {
      for (const bool obscurance : {false, true}) {
        TransferOptions options;
        options.rays = 32;
        options.sh_order = order;
        options.bounces = bounces;
        options.obscurance = obscurance;
        const auto values = computeTransfer(scene, mesh, {positions, normals, {}}, options);
        const int c = order < 0 ? 1 : shCoefficientCount(order);
        ASSERT_EQ(values.size(), positions.size() * std::size_t(c));
        for (std::size_t i = 0; i < values.size(); ++i) {
          ASSERT_TRUE(std::isfinite(values[i])) << "value " << i << " order " << order;
          if (order < 0) {
            ASSERT_GE(values[i], 0.0f);
            ASSERT_LE(values[i], 1.0f);
          } else if (i % std::size_t(c) == 0) {
            // Band 0 times 2 sqrt(pi) is the (bounced) irradiance under a unit sky.
            ASSERT_GE(values[i] * 2 * std::sqrt(std::numbers::pi), -1e-6);
            ASSERT_LE(values[i] * 2 * std::sqrt(std::numbers::pi), 1.0 + 1e-5);
          }
        }
      }
    }
  }
}

TEST(Stability, coincidentSurfacesDoNotSelfOcclude) {
  Mesh mesh = flatPlane(5.0, 8);
  const std::size_t t = mesh.triangles.size();
  for (std::size_t i = 0; i < t; ++i) mesh.triangles.push_back(mesh.triangles[i]);
  TransferOptions options;
  options.rays = 64;
  const RayScene scene(mesh);
  for (const float v : computeAmbientOcclusion(scene, mesh, {mesh.positions, mesh.normals, {}}, options)) {
    EXPECT_EQ(v, 1.0f);
  }
}

TEST(TransferOptionsCheck, rejectsBadOptions) {
  const Mesh mesh = flatPlane(1.0, 2);
  const RayScene scene(mesh);
  const SurfacePoints points{mesh.positions, mesh.normals, {}};
  TransferOptions options;
  options.rays = 0;
  try {
    (void)computeTransfer(scene, mesh, points, options);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "computeTransfer: rays must be in [1, 1048576], got 0");
  }
  options.rays = 8;
  options.bounces = 4;
  try {
    (void)computeTransfer(scene, mesh, points, options);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "computeTransfer: bounces must be in [0, 3], got 4");
  }
  options.bounces = 0;
  options.sh_order = 3;
  try {
    (void)computeTransfer(scene, mesh, points, options);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "computeTransfer: sh_order must be -1, 1 or 2, got 3");
  }
  options.sh_order = -1;
  const std::vector<Vec3f> one_normal(1, Vec3f{0, 0, 1});
  try {
    (void)computeTransfer(scene, mesh, {mesh.positions, one_normal, {}}, options);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "computeTransfer: 9 positions but 1 normals");
  }
}

TEST(TransferOptionsCheck, cancellingReturnsNothing) {
  const Mesh mesh = relief(32);
  const RayScene scene(mesh);
  const auto normals = areaWeightedNormals(mesh);
  TransferOptions options;
  options.rays = 8;
  const auto values =
      computeAmbientOcclusion(scene, mesh, {mesh.positions, normals, {}}, options, [](double) { return false; });
  EXPECT_TRUE(values.empty());
}

}  // namespace
}  // namespace patina::bake::lighting
