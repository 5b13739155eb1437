// Real spherical harmonics of order (band) 0..2, the basis of the `sh` attribute.
//
// Index j = l(l+1)+m, m = -l..l: [Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22], with the
// common real, orthonormal convention (Sloan, "Stupid SH tricks"):
//   Y00 = 0.282095;  Y1-1 = 0.488603 y;  Y10 = 0.488603 z;  Y11 = 0.488603 x;
//   Y2-2 = 1.092548 xy;  Y2-1 = 1.092548 yz;  Y20 = 0.315392 (3z^2 - 1);
//   Y21 = 1.092548 xz;  Y22 = 0.546274 (x^2 - y^2)          (x, y, z: unit direction).
// "Order 1" (the thesis's choice) keeps bands 0-1 (4 coefficients), "order 2" bands 0-2 (9).
#pragma once

#include <array>
#include <functional>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake::lighting {

constexpr int kMaxShCoefficients = 9;

// Coefficients of an order: 1 for order 0, 4 for order 1, 9 for order 2.
constexpr int shCoefficientCount(int order) { return (order + 1) * (order + 1); }

// Writes Y_j(direction) for j < shCoefficientCount(order) into `out`; `direction` unit length.
void evaluateShBasis(int order, const Vec3d& direction, double* out);
void evaluateShBasis(int order, const Vec3f& direction, float* out);

// Gauss-Legendre nodes and weights on [-1, 1] (n >= 1, else std::invalid_argument), by Newton
// iteration on P_n: exact for polynomials of degree <= 2n - 1. The quadrature of the SH
// projections here and of the sky (sun/sky_model.h).
void gaussLegendre(int n, std::vector<double>& nodes, std::vector<double>& weights);

// L_j = integral over the sphere of radiance(w) Y_j(w) dw, by a product Gauss-Legendre (in
// cos theta) x uniform (in phi) rule that is exact for band-limited functions up to band
// 2*rings-1, summed in double. `radiance` is called with unit directions.
std::vector<double> projectEnvironment(const std::function<double(const Vec3d&)>& radiance, int order, int rings = 16);

// sum_j coefficients[j] * Y_j(direction): the reconstruction of a projected function.
double evaluateSh(const std::vector<double>& coefficients, int order, const Vec3d& direction);

}  // namespace patina::bake::lighting
