// Byte encodings of the `ao` and `sh` vertex attributes (protocol/README.md "ao", "sh": the web
// client decodes exactly this).
//   ao: unorm8  byte  = round(clamp(ao,0,1) * 255),    ao = byte / 255
//       unorm16 value = round(clamp(ao,0,1) * 65535),  ao = value / 65535 (little-endian)
//   sh: int16 q_j = round(t_j / scale) clamped to [-32767, 32767], t_j = q_j * scale; one
//       positive scale per model = max |t_j| / 32767 over every vertex and coefficient
//       (1/32767 when all are 0). Little-endian, vertex-major (all coefficients of vertex 0, ...).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

namespace patina::bake::lighting {

// `bits` must be 8 or 16 (else std::invalid_argument). Non-finite inputs encode as 0.
std::vector<std::uint8_t> encodeAoUnorm(std::span<const float> ao, int bits);
float decodeAoUnorm(std::span<const std::uint8_t> data, int bits, std::size_t index);

// The scale that encodeShInt16 uses for these values.
double shEncodingScale(std::span<const float> coefficients);
// Non-finite coefficients encode as 0.
std::vector<std::uint8_t> encodeShInt16(std::span<const float> coefficients, double scale);
float decodeShInt16(std::span<const std::uint8_t> data, double scale, std::size_t index);

}  // namespace patina::bake::lighting
