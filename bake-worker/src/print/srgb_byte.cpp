// The exact sRGB byte encoder: see srgb_byte.h.
#include "print/srgb_byte.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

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
  // encode() takes kMaxSteps steps from a bucket's start: no bucket may hold more thresholds.
  for (int code = 1; code + kMaxSteps < 256; ++code) {
    if ((threshold_[std::size_t(code)] >> kBucketShift) ==
        (threshold_[std::size_t(code + kMaxSteps)] >> kBucketShift)) {
      throw std::logic_error("SrgbByteTable: more than kMaxSteps thresholds in one bucket");
    }
  }
}

const SrgbByteTable& srgbByteTable() {
  static const SrgbByteTable kTable;
  return kTable;
}

}  // namespace patina::bake
