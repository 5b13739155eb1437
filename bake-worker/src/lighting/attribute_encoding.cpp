#include "lighting/attribute_encoding.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace patina::bake::lighting {

std::vector<std::uint8_t> encodeAoUnorm(std::span<const float> ao, int bits) {
  if (bits != 8 && bits != 16) {
    throw std::invalid_argument("encodeAoUnorm: bits must be 8 or 16, got " + std::to_string(bits));
  }
  const double max = bits == 8 ? 255.0 : 65535.0;
  std::vector<std::uint8_t> out(ao.size() * std::size_t(bits / 8));
  for (std::size_t i = 0; i < ao.size(); ++i) {
    const double v = std::isfinite(ao[i]) ? std::clamp(double(ao[i]), 0.0, 1.0) : 0.0;
    const auto q = std::uint32_t(std::lround(v * max));
    if (bits == 8) {
      out[i] = std::uint8_t(q);
    } else {
      out[2 * i] = std::uint8_t(q & 0xFFu);
      out[2 * i + 1] = std::uint8_t(q >> 8);
    }
  }
  return out;
}

float decodeAoUnorm(std::span<const std::uint8_t> data, int bits, std::size_t index) {
  if (bits == 8) return float(data[index] / 255.0);
  return float((std::uint32_t(data[2 * index]) | (std::uint32_t(data[2 * index + 1]) << 8)) / 65535.0);
}

double shEncodingScale(std::span<const float> coefficients) {
  double max_abs = 0.0;
  for (const float c : coefficients) {
    if (std::isfinite(c)) max_abs = std::max(max_abs, std::fabs(double(c)));
  }
  return max_abs > 0.0 ? max_abs / 32767.0 : 1.0 / 32767.0;
}

std::vector<std::uint8_t> encodeShInt16(std::span<const float> coefficients, double scale) {
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    throw std::invalid_argument("encodeShInt16: scale must be positive and finite");
  }
  std::vector<std::uint8_t> out(coefficients.size() * 2);
  for (std::size_t i = 0; i < coefficients.size(); ++i) {
    const double v = std::isfinite(coefficients[i]) ? double(coefficients[i]) / scale : 0.0;
    const auto q = std::int16_t(std::clamp<long>(std::lround(v), -32767, 32767));
    const auto u = std::uint16_t(q);
    out[2 * i] = std::uint8_t(u & 0xFFu);
    out[2 * i + 1] = std::uint8_t(u >> 8);
  }
  return out;
}

float decodeShInt16(std::span<const std::uint8_t> data, double scale, std::size_t index) {
  const auto u = std::uint16_t(data[2 * index] | (data[2 * index + 1] << 8));
  return float(double(std::int16_t(u)) * scale);
}

}  // namespace patina::bake::lighting
