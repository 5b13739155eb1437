// Based on: Preetham, Shirley & Smits 1999, appendix A.2 (Perez distribution coefficients, zenith
// luminance and chromaticity); CIE S 011/E:2003 sky type 1 (overcast); Ramamoorthi & Hanrahan
// 2001 (irradiance from 9 SH coefficients). Sums in double (BAKE-NOTES "Spherical harmonics").
#include "sun/sky_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "lighting/spherical_harmonics.h"

namespace patina::bake::sun {
namespace {

constexpr double kPi = std::numbers::pi;

struct Perez {
  double a, b, c, d, e;
  // F(theta, gamma) = (1 + A e^(B / cos theta)) (1 + C e^(D gamma) + E cos^2 gamma)
  double operator()(double cos_theta, double gamma) const {
    const double cos_gamma = std::cos(gamma);
    return (1.0 + a * std::exp(b / cos_theta)) * (1.0 + c * std::exp(d * gamma) + e * cos_gamma * cos_gamma);
  }
};

Perez perezY(double t) {
  return {0.1787 * t - 1.4630, -0.3554 * t + 0.4275, -0.0227 * t + 5.3251, 0.1206 * t - 2.5771, -0.0670 * t + 0.3703};
}
Perez perezX(double t) {
  return {-0.0193 * t - 0.2592, -0.0665 * t + 0.0008, -0.0004 * t + 0.2125, -0.0641 * t - 0.8989, -0.0033 * t + 0.0452};
}
Perez perezYChroma(double t) {
  return {-0.0167 * t - 0.2608, -0.0950 * t + 0.0092, -0.0079 * t + 0.2102, -0.0441 * t - 1.6537, -0.0109 * t + 0.0529};
}

// [T^2 T 1] M [theta^3 theta^2 theta 1]^T (Preetham A.2, zenith chromaticity).
double zenithChromaticity(const double (&m)[3][4], double t, double theta_s) {
  const double tv[3] = {t * t, t, 1.0};
  const double sv[4] = {theta_s * theta_s * theta_s, theta_s * theta_s, theta_s, 1.0};
  double sum = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) sum += tv[i] * m[i][j] * sv[j];
  return sum;
}

constexpr double kZenithX[3][4] = {
    {0.00166, -0.00375, 0.00209, 0.0}, {-0.02903, 0.06377, -0.03202, 0.00394}, {0.11693, -0.21196, 0.06052, 0.25886}};
constexpr double kZenithY[3][4] = {
    {0.00275, -0.00610, 0.00317, 0.0}, {-0.04214, 0.08970, -0.04153, 0.00516}, {0.15346, -0.26756, 0.06670, 0.26688}};

double angleBetween(const Direction& a, const Direction& b) {
  const double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::acos(std::clamp(d, -1.0, 1.0));
}

}  // namespace

double preethamZenithLuminance(double turbidity, double theta_s) {
  const double t = std::clamp(turbidity, kPreethamMinTurbidity, 10.0);
  const double chi = (4.0 / 9.0 - t / 120.0) * (kPi - 2.0 * theta_s);
  return (4.0453 * t - 4.9710) * std::tan(chi) - 0.2155 * t + 2.4192;
}

Rgb xyzToLinearSrgb(double x, double y, double z) {
  const double r = 3.2404542 * x - 1.5371385 * y - 0.4985314 * z;
  const double g = -0.9692660 * x + 1.8760108 * y + 0.0415560 * z;
  const double b = 0.0556434 * x - 0.2040259 * y + 1.0572252 * z;
  return {std::max(0.0, r), std::max(0.0, g), std::max(0.0, b)};
}

Rgb preethamSkyRadiance(const Direction& view, const Direction& sun, double turbidity) {
  if (view[2] <= 0.0 || sun[2] <= 0.0) return {0.0, 0.0, 0.0};
  const double t = std::clamp(turbidity, kPreethamMinTurbidity, 10.0);
  const double theta_s = std::acos(std::min(1.0, sun[2]));
  const double gamma = angleBetween(view, sun);
  const double cos_theta = view[2];
  // Each quantity is its zenith value times F(theta, gamma) / F(0, theta_s).
  auto distribute = [&](const Perez& f, double zenith_value) {
    return zenith_value * f(cos_theta, gamma) / f(1.0, theta_s);
  };
  const double big_y = distribute(perezY(t), preethamZenithLuminance(t, theta_s));
  const double x = distribute(perezX(t), zenithChromaticity(kZenithX, t, theta_s));
  const double y = distribute(perezYChroma(t), zenithChromaticity(kZenithY, t, theta_s));
  if (!(y > 0.0) || !(big_y > 0.0)) return {0.0, 0.0, 0.0};
  const double big_x = x / y * big_y, big_z = (1.0 - x - y) / y * big_y;
  return xyzToLinearSrgb(big_x, big_y, big_z);
}

double cieOvercastRadiance(const Direction& view, double zenith_luminance) {
  if (view[2] <= 0.0) return 0.0;
  return zenith_luminance * (1.0 + 2.0 * view[2]) / 3.0;
}

std::array<Rgb, 9> projectHemisphere(const std::function<Rgb(const Direction&)>& radiance, int rings, int segments) {
  if (rings < 1 || segments < 1) throw std::invalid_argument("projectHemisphere: rings and segments must be >= 1");
  std::vector<double> nodes, weights;
  lighting::gaussLegendre(rings, nodes, weights);
  std::array<Rgb, 9> out{};
  const double dphi = 2.0 * kPi / segments;
  for (int i = 0; i < rings; ++i) {
    // Map [-1, 1] to cos(theta) in [0, 1].
    const double z = 0.5 * (nodes[std::size_t(i)] + 1.0);
    const double wz = 0.5 * weights[std::size_t(i)];
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    std::array<Rgb, 9> ring{};
    for (int j = 0; j < segments; ++j) {
      const double phi = (j + 0.5) * dphi;
      const Direction w{s * std::cos(phi), s * std::sin(phi), z};
      const Rgb l = radiance(w);
      double y[9];
      lighting::evaluateShBasis(2, w, y);
      for (int k = 0; k < 9; ++k)
        for (int c = 0; c < 3; ++c) ring[std::size_t(k)][std::size_t(c)] += l[std::size_t(c)] * y[k];
    }
    for (int k = 0; k < 9; ++k)
      for (int c = 0; c < 3; ++c)
        out[std::size_t(k)][std::size_t(c)] += ring[std::size_t(k)][std::size_t(c)] * wz * dphi;
  }
  return out;
}

Rgb shIrradiance(const std::array<Rgb, 9>& coefficients, const Direction& normal) {
  double y[9];
  lighting::evaluateShBasis(2, normal, y);
  const double band[9] = {kPi, 2 * kPi / 3, 2 * kPi / 3, 2 * kPi / 3, kPi / 4, kPi / 4, kPi / 4, kPi / 4, kPi / 4};
  Rgb e{0, 0, 0};
  for (int k = 0; k < 9; ++k)
    for (int c = 0; c < 3; ++c) e[std::size_t(c)] += band[k] * coefficients[std::size_t(k)][std::size_t(c)] * y[k];
  return e;
}

}  // namespace patina::bake::sun
