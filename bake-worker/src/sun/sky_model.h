// Analytic skies for the `encodeSky` stage (thesis §5.5.2: the sky of each time step as SH
// coefficients, "lapse attributes") and their exact projection onto the real SH basis of
// lighting/spherical_harmonics.h (bands 0-2, 9 coefficients per colour channel).
//
// Models (radiance of the sky dome only; the sun disc is NOT part of it — BAKE-NOTES: add the
// sun analytically as a directional light, masked by `sunmask`):
// - Clear sky: Preetham, Shirley & Smits 1999, "A practical analytic model for daylight",
//   appendix A.2: Perez et al. 1993 luminance distribution for Y, x and y with coefficients
//   linear in turbidity T, zenith luminance (kcd/m^2) and chromaticity. Yxy -> CIE XYZ -> linear
//   sRGB (Rec. 709 primaries, D65), negative channels clamped to 0. Valid for the sun above the
//   horizon and T >= 2 (below ~1.2 the Perez fits turn negative): lower T is evaluated at 2.
// - Overcast sky: CIE standard overcast sky (Moon & Spencer 1942; CIE S 011/E:2003 type 1),
//   L(theta) = Lz (1 + 2 cos theta) / 3, grey, independent of azimuth and of the sun.
// Directions are unit vectors in the model frame, +z up; below the horizon (z <= 0) the sky is
// black (no ground light is modelled).
#pragma once

#include <array>
#include <functional>
#include <vector>

namespace patina::bake::sun {

using Rgb = std::array<double, 3>;
using Direction = std::array<double, 3>;

inline constexpr double kPreethamMinTurbidity = 2.0;

// CIE XYZ -> linear sRGB (IEC 61966-2-1: Rec. 709 primaries, D65), negative channels (colours
// outside the gamut) clamped to 0.
Rgb xyzToLinearSrgb(double x, double y, double z);

// Preetham clear-sky radiance (linear sRGB; Y in kcd/m^2) towards `view` for the sun at unit
// direction `sun` (z > 0 required, else all zero). T is clamped to [kPreethamMinTurbidity, 10].
Rgb preethamSkyRadiance(const Direction& view, const Direction& sun, double turbidity);
// Preetham's zenith luminance Yz (kcd/m^2) for a sun at zenith angle theta_s (radians).
double preethamZenithLuminance(double turbidity, double theta_s);

// CIE overcast sky, zenith luminance `zenith_luminance`.
double cieOvercastRadiance(const Direction& view, double zenith_luminance);

// Nine RGB coefficients L_j = integral over the upper hemisphere of L(w) Y_j(w) dw, in the `sh`
// basis order [Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22]. Quadrature: Gauss-Legendre with
// `rings` nodes in cos(theta) on [0, 1] times `segments` equally spaced azimuths, summed in
// double. Exact (to rounding) for an azimuth-independent sky that is a polynomial of degree
// <= 2*rings - 3 in the direction's z (a constant, the CIE overcast sky: rings >= 2, segments >= 3);
// for the Preetham sky (smooth on the open hemisphere, not band-limited) the default converges
// to 1e-5 of L00 (tests/unit/sun/sky_model_test.cpp).
std::array<Rgb, 9> projectHemisphere(const std::function<Rgb(const Direction&)>& radiance, int rings = 64,
                                     int segments = 128);

// Irradiance at a surface of unit normal `normal` from SH radiance coefficients (Ramamoorthi &
// Hanrahan 2001: E = sum_l A_l sum_m L_lm Y_lm(n), A_0 = pi, A_1 = 2pi/3, A_2 = pi/4).
Rgb shIrradiance(const std::array<Rgb, 9>& coefficients, const Direction& normal);

}  // namespace patina::bake::sun
