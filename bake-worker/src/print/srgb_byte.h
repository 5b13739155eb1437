// The 8-bit codes a print writes (issue 14), without libm in the per-pixel loop: a print used to
// encode every pixel channel with powf (the sRGB curve) and lroundf, which cost more than the
// tracing. These give the same byte as that code for every float:
//   unitToByte(u)             = lround(clamp(u, 0, 1) * 255), by truncation and an exact remainder;
//   SrgbByteTable::encode(c)  = unitToByte(linearToSrgb(c)) (linearToSrgb clamps c to [0, 1] and
//                               applies the sRGB curve with powf), from 255 thresholds: the
//                               smallest float that reaches each code, found once by bisection
//                               over the float bit patterns of [0, 1] (the curve is monotone
//                               there; a test checks every float around every threshold and a
//                               stride of all the others), and a bucket table on the top bits
//                               that leaves at most kMaxSteps steps of search (checked when
//                               the table is built).
// NaN and every value <= 0 give 0, values >= 1 give 255, as the libm code does on x86-64.
#pragma once

#include <array>
#include <bit>
#include <cstdint>

namespace patina::bake {

// Linear light to the sRGB-encoded value in [0, 1] (IEC 61966-2-1), clamping c to [0, 1].
float linearToSrgb(float c);

inline std::uint8_t unitToByte(float unit) {
  if (!(unit > 0.0f)) return 0;  // NaN, negatives, zero
  if (unit >= 1.0f) return 255;
  const float x = unit * 255.0f;  // in (0, 255)
  const auto i = int(x);
  // x - i is exact (i <= x < i + 1 <= 2i, or i = 0); lround's halfway case rounds up.
  return std::uint8_t(i + (x - float(i) >= 0.5f ? 1 : 0));
}

// The reference: unitToByte(linearToSrgb(c)) with powf, what the table replaces.
std::uint8_t linearToSrgbByteReference(float c);

class SrgbByteTable {
 public:
  SrgbByteTable();
  std::uint8_t encode(float c) const {
    if (!(c > 0.0f)) return 0;  // NaN, negatives, zero
    if (c >= 1.0f) return 255;
    const auto bits = std::bit_cast<std::uint32_t>(c);
    unsigned b = start_[bits >> kBucketShift];
    // A fixed number of steps without a branch (a data-dependent loop mispredicted on every
    // shade near a bucket's threshold); past the code the steps add nothing (the thresholds rise).
    for (int step = 0; step < kMaxSteps; ++step) b += bits >= threshold_[b + 1] ? 1u : 0u;
    return std::uint8_t(b);
  }
  // The smallest float whose code is >= b, for b in [1, 255] (the test probes around them).
  float threshold(int b) const { return std::bit_cast<float>(threshold_[std::size_t(b)]); }

 private:
  static constexpr std::uint32_t kOneBits = 0x3F800000u;  // 1.0f
  static constexpr int kBucketShift = 16;                 // 16256 buckets over [0, 1)
  static constexpr std::uint32_t kBuckets = kOneBits >> kBucketShift;
  static constexpr int kMaxSteps = 1;           // thresholds in one bucket, at most (the constructor checks)
  std::array<std::uint32_t, 257> threshold_{};  // [256]: a sentinel above every float below 1
  std::array<std::uint8_t, kBuckets> start_{};  // the code of each bucket's first float
};

// The one table, built on first use (thread-safe).
const SrgbByteTable& srgbByteTable();

}  // namespace patina::bake
