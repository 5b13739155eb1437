// Colour spaces of the colour bake: photos are blended in linear RGB (Rec. 709 primaries, D65),
// stored per vertex as sRGB8, and compared in CIELAB (ΔE*ab, CIE 1976) by the accuracy tests.
#pragma once

#include <array>
#include <cstdint>

namespace patina::bake::color {

using Rgb = std::array<float, 3>;   // linear RGB, nominally [0, 1]
using Lab = std::array<double, 3>;  // CIELAB, L* in [0, 100]

float srgbToLinear(float encoded);  // IEC 61966-2-1 transfer function, input in [0, 1]
float linearToSrgb(float linear);   // inverse, output clamped to [0, 1]
std::uint8_t linearToSrgb8(float linear);
float srgb8ToLinear(std::uint8_t encoded);  // table lookup

Lab linearRgbToLab(const Rgb& rgb);  // via CIE XYZ, D65 white
double deltaE76(const Lab& a, const Lab& b);
inline double deltaE76(const Rgb& a, const Rgb& b) { return deltaE76(linearRgbToLab(a), linearRgbToLab(b)); }

}  // namespace patina::bake::color
