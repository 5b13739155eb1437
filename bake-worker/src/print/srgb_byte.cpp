// The exact sRGB byte encoder: see srgb_byte.h.
#include "print/srgb_byte.h"

#include <algorithm>
#include <cmath>

namespace patina::bake {

float linearToSrgb(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.0031308f ? c * 12.92f : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

std::uint8_t linearToSrgbByteReference(float c) { return unitToByte(linearToSrgb(c)); }

SrgbByteTable::SrgbByteTable() {
  threshold_[0] = 0;
  for (int b = 1; b < 256; ++b) {
    std::uint32_t lo = threshold_[std::size_t(b - 1)], hi = kOneBits;  // the reference of 1 is 255
    while (lo < hi) {
      const std::uint32_t mid = lo + (hi - lo) / 2;
      if (linearToSrgbByteReference(std::bit_cast<float>(mid)) >= b) hi = mid;
      else lo = mid + 1;
    }
    threshold_[std::size_t(b)] = lo;
  }
  threshold_[256] = 0xFFFFFFFFu;
  std::size_t b = 0;
  for (std::uint32_t i = 0; i < kBuckets; ++i) {
    while (threshold_[b + 1] <= i << kBucketShift) ++b;
    start_[i] = std::uint8_t(b);
  }
}

const SrgbByteTable& srgbByteTable() {
  static const SrgbByteTable kTable;
  return kTable;
}

}  // namespace patina::bake
