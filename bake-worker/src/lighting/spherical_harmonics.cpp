#include "lighting/spherical_harmonics.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace patina::bake::lighting {
namespace {

template <typename T>
void basis(int order, T x, T y, T z, T* out) {
  out[0] = T(0.28209479177387814);
  if (order < 1) return;
  out[1] = T(0.4886025119029199) * y;
  out[2] = T(0.4886025119029199) * z;
  out[3] = T(0.4886025119029199) * x;
  if (order < 2) return;
  out[4] = T(1.0925484305920792) * x * y;
  out[5] = T(1.0925484305920792) * y * z;
  out[6] = T(0.31539156525252005) * (T(3) * z * z - T(1));
  out[7] = T(1.0925484305920792) * x * z;
  out[8] = T(0.5462742152960396) * (x * x - y * y);
}

void checkOrder(int order) {
  if (order < 0 || order > 2) {
    throw std::invalid_argument("spherical harmonics: order must be 0, 1 or 2, got " + std::to_string(order));
  }
}

}  // namespace

void gaussLegendre(int n, std::vector<double>& nodes, std::vector<double>& weights) {
  if (n < 1) throw std::invalid_argument("gaussLegendre: n must be >= 1");
  nodes.assign(std::size_t(n), 0.0);
  weights.assign(std::size_t(n), 0.0);
  for (int i = 0; i < (n + 1) / 2; ++i) {
    double x = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));  // Tricomi's initial guess
    double dp = 0.0;
    for (int iter = 0; iter < 100; ++iter) {
      double p0 = 1.0, p1 = x;  // P_0, P_1
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1.0);  // P_n'(x)
      const double dx = p1 / dp;
      x -= dx;
      if (std::abs(dx) < 1e-16) break;
    }
    // Recompute P_n' at the converged root for the weight.
    double p0 = 1.0, p1 = x;
    for (int k = 2; k <= n; ++k) {
      const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    dp = n * (x * p1 - p0) / (x * x - 1.0);
    const double w = 2.0 / ((1.0 - x * x) * dp * dp);
    nodes[std::size_t(i)] = -x;
    nodes[std::size_t(n - 1 - i)] = x;
    weights[std::size_t(i)] = weights[std::size_t(n - 1 - i)] = w;
  }
}

void evaluateShBasis(int order, const Vec3d& d, double* out) {
  checkOrder(order);
  basis<double>(order, d[0], d[1], d[2], out);
}

void evaluateShBasis(int order, const Vec3f& d, float* out) {
  checkOrder(order);
  basis<float>(order, d[0], d[1], d[2], out);
}

std::vector<double> projectEnvironment(const std::function<double(const Vec3d&)>& radiance, int order, int rings) {
  checkOrder(order);
  if (rings < 2) throw std::invalid_argument("projectEnvironment: rings must be >= 2");
  const int count = shCoefficientCount(order);
  std::vector<double> nodes, weights;
  gaussLegendre(rings, nodes, weights);
  const int segments = 2 * rings;
  std::vector<double> sum(count, 0.0);
  double y[kMaxShCoefficients];
  for (int r = 0; r < rings; ++r) {
    const double z = nodes[r];
    const double s = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double w = weights[r] * (2.0 * std::numbers::pi / segments);
    for (int p = 0; p < segments; ++p) {
      const double phi = 2.0 * std::numbers::pi * (p + 0.5) / segments;
      const Vec3d d{s * std::cos(phi), s * std::sin(phi), z};
      const double value = radiance(d) * w;
      evaluateShBasis(order, d, y);
      for (int j = 0; j < count; ++j) sum[j] += value * y[j];
    }
  }
  return sum;
}

double evaluateSh(const std::vector<double>& coefficients, int order, const Vec3d& direction) {
  checkOrder(order);
  const int count = shCoefficientCount(order);
  if (int(coefficients.size()) < count) {
    throw std::invalid_argument("evaluateSh: " + std::to_string(coefficients.size()) + " coefficients for order " +
                                std::to_string(order));
  }
  double y[kMaxShCoefficients];
  evaluateShBasis(order, direction, y);
  double sum = 0.0;
  for (int j = 0; j < count; ++j) sum += coefficients[j] * y[j];
  return sum;
}

}  // namespace patina::bake::lighting
