// SH projection of analytic skies: a constant sky is projected exactly, the CIE overcast sky
// matches its closed form and has no azimuthal terms, the Preetham sky is azimuth-symmetric
// with the sun at the zenith, converges with the quadrature, and carries plausible energy
// (horizontal irradiance from the 9 coefficients vs direct integration).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "lighting/spherical_harmonics.h"
#include "sun/sky_model.h"

namespace patina::bake::sun {
namespace {

constexpr double kPi = std::numbers::pi;

// m != 0 coefficients: Y1-1, Y11, Y2-2, Y2-1, Y21, Y22.
constexpr int kAzimuthal[] = {1, 3, 4, 5, 7, 8};

double directHorizontalIrradiance(const std::function<Rgb(const Direction&)>& sky, int channel) {
  // Integral of L cos(theta) over the hemisphere, by the same rule with a finer grid.
  std::vector<double> x, w;
  lighting::gaussLegendre(256, x, w);
  double sum = 0;
  const int segments = 512;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double z = 0.5 * (x[i] + 1), s = std::sqrt(1 - z * z);
    for (int j = 0; j < segments; ++j) {
      const double phi = (j + 0.5) * 2 * kPi / segments;
      sum +=
          0.5 * w[i] * (2 * kPi / segments) * z * sky({s * std::cos(phi), s * std::sin(phi), z})[std::size_t(channel)];
    }
  }
  return sum;
}

TEST(SkyModel, gaussLegendreIsExactToDegree2nMinus1) {
  std::vector<double> x, w;
  lighting::gaussLegendre(5, x, w);
  double s0 = 0, s8 = 0, s9 = 0;
  for (int i = 0; i < 5; ++i) {
    s0 += w[std::size_t(i)];
    s8 += w[std::size_t(i)] * std::pow(x[std::size_t(i)], 8);
    s9 += w[std::size_t(i)] * std::pow(x[std::size_t(i)], 9);
  }
  EXPECT_NEAR(s0, 2.0, 1e-14);
  EXPECT_NEAR(s8, 2.0 / 9.0, 1e-14);
  EXPECT_NEAR(s9, 0.0, 1e-14);
  EXPECT_THROW(lighting::gaussLegendre(0, x, w), std::invalid_argument);
}

TEST(SkyModel, constantSkyProjectsExactly) {
  // A unit sky over the upper hemisphere: L00 = sqrt(pi), L10 = sqrt(3 pi) / 2 (BAKE-NOTES), rest 0,
  // already with the smallest exact rule.
  for (const auto& [rings, segments] : {std::pair{2, 3}, std::pair{64, 128}}) {
    const auto sh = projectHemisphere([](const Direction&) { return Rgb{1.0, 2.0, 0.5}; }, rings, segments);
    const double scale[3] = {1.0, 2.0, 0.5};
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(sh[0][std::size_t(c)], scale[c] * std::sqrt(kPi), 1e-13);
      EXPECT_NEAR(sh[2][std::size_t(c)], scale[c] * std::sqrt(3 * kPi) / 2, 1e-13);
      EXPECT_NEAR(sh[6][std::size_t(c)], 0.0, 1e-13);
      for (const int k : kAzimuthal) EXPECT_NEAR(sh[std::size_t(k)][std::size_t(c)], 0.0, 1e-13) << k;
    }
  }
}

TEST(SkyModel, overcastSkyMatchesClosedFormAndIsSymmetricInAzimuth) {
  auto sky = [](const Direction& w) {
    const double l = cieOvercastRadiance(w, 1.0);
    return Rgb{l, l, l};
  };
  const auto sh = projectHemisphere(sky, 3, 5);
  // L = (1 + 2z)/3 on z in [0, 1]: L00 = (1/(2 sqrt pi)) 2 pi (1 + 1)/3 = 2 sqrt(pi)/3;
  // L10 = sqrt(3/(4 pi)) 2 pi (1/2 + 2/3)/3 = 7 sqrt(3 pi)/18;
  // L20 = sqrt(5/(16 pi)) 2 pi int (3z^2-1)(1+2z)/3 dz = sqrt(5/(16 pi)) 2 pi (1/2)/3 = sqrt(5 pi)/12.
  EXPECT_NEAR(sh[0][0], 2 * std::sqrt(kPi) / 3, 1e-13);
  EXPECT_NEAR(sh[2][0], 7 * std::sqrt(3 * kPi) / 18, 1e-13);
  EXPECT_NEAR(sh[6][0], std::sqrt(5 * kPi) / 12, 1e-13);
  for (const int k : kAzimuthal) EXPECT_NEAR(sh[std::size_t(k)][0], 0.0, 1e-14) << k;
  EXPECT_EQ(sh[0][0], sh[0][1]);
  // Energy: horizontal irradiance 2 pi int (1+2z)/3 z dz = 7 pi / 9; from 9 coefficients within 2%.
  EXPECT_NEAR(directHorizontalIrradiance(sky, 0), 7 * kPi / 9, 1e-9);
  EXPECT_NEAR(shIrradiance(sh, {0, 0, 1})[0], 7 * kPi / 9, 0.02 * 7 * kPi / 9);
  EXPECT_EQ(cieOvercastRadiance({0, 0, -1}, 1.0), 0.0);
}

TEST(SkyModel, preethamWithSunAtZenithIsSymmetricInAzimuth) {
  const Direction sun{0, 0, 1};
  const auto sh = projectHemisphere([&](const Direction& w) { return preethamSkyRadiance(w, sun, 3.0); });
  ASSERT_GT(sh[0][1], 0.0);
  for (const int k : kAzimuthal)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(sh[std::size_t(k)][std::size_t(c)], 0.0, 1e-9 * sh[0][1]) << k;
}

TEST(SkyModel, preethamRotatesWithTheSunAndConverges) {
  const double e = 35 * kPi / 180;
  const Direction sun_east{std::cos(e), 0, std::sin(e)}, sun_north{0, std::cos(e), std::sin(e)};
  auto project = [](const Direction& sun, int rings, int segments) {
    return projectHemisphere([&](const Direction& w) { return preethamSkyRadiance(w, sun, 4.0); }, rings, segments);
  };
  const auto a = project(sun_east, 64, 128), fine = project(sun_east, 128, 256);
  const auto b = project(sun_north, 64, 128);
  for (int k = 0; k < 9; ++k)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(a[std::size_t(k)][std::size_t(c)], fine[std::size_t(k)][std::size_t(c)], 1e-5 * a[0][1]) << k;
  // A quarter turn of the sun about z turns the band-1 x lobe (Y11) into the y lobe (Y1-1).
  EXPECT_NEAR(a[3][1], b[1][1], 1e-6 * a[0][1]);
  EXPECT_NEAR(a[0][1], b[0][1], 1e-6 * a[0][1]);
  EXPECT_GT(a[3][1], 0.0);  // brighter towards the sun
}

TEST(SkyModel, preethamEnergyIsPlausibleAndMatchesTheShIrradiance) {
  const double e = 45 * kPi / 180;
  const Direction sun{std::cos(e), 0, std::sin(e)};
  auto sky = [&](const Direction& w) { return preethamSkyRadiance(w, sun, 3.0); };
  const auto sh = projectHemisphere(sky);
  for (int c = 0; c < 3; ++c) {
    const double direct = directHorizontalIrradiance(sky, c);
    EXPECT_NEAR(shIrradiance(sh, {0, 0, 1})[std::size_t(c)], direct, 0.03 * direct) << c;
  }
  // Clear-sky diffuse horizontal illuminance at 45 deg sun: of order 10-30 klx (Y in kcd/m^2).
  const double y = 0.2126 * directHorizontalIrradiance(sky, 0) + 0.7152 * directHorizontalIrradiance(sky, 1) +
                   0.0722 * directHorizontalIrradiance(sky, 2);
  EXPECT_GT(y, 5.0);
  EXPECT_LT(y, 60.0);
  // Blue sky: more blue than red away from the sun.
  const Rgb zenith = sky({0, 0, 1});
  EXPECT_GT(zenith[2], zenith[0]);
  // The sun below the horizon or a view below it: no sky light.
  EXPECT_EQ(preethamSkyRadiance({0, 0, 1}, {1, 0, -0.1}, 3.0)[1], 0.0);
  EXPECT_EQ(preethamSkyRadiance({1, 0, -0.01}, sun, 3.0)[1], 0.0);
  // Turbidity below the fits' range is evaluated at 2, never negative.
  EXPECT_EQ(preethamSkyRadiance({0, 0, 1}, {0, 0, 1}, 1.0), preethamSkyRadiance({0, 0, 1}, {0, 0, 1}, 2.0));
  EXPECT_GT(preethamZenithLuminance(1.0, 0.0), 0.0);
}

}  // namespace
}  // namespace patina::bake::sun
