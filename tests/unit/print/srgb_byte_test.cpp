// The print's sRGB byte table (print/srgb_byte.h) gives the byte the pow + lround code gave for
// every float: around every threshold (where a wrong table would differ), on a stride through
// every other float of [0, 1], and for the values outside it.
#include "print/srgb_byte.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace patina::bake {
namespace {

// What prints computed before the table, literally.
std::uint8_t libmByte(float unit) { return std::uint8_t(std::lround(std::clamp(unit, 0.0f, 1.0f) * 255.0f)); }
std::uint8_t libmSrgbByte(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return libmByte(c <= 0.0031308f ? c * 12.92f : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f);
}

TEST(SrgbByte, theTableGivesTheLibmByteAroundEveryThreshold) {
  const SrgbByteTable& table = srgbByteTable();
  for (int b = 1; b < 256; ++b) {
    const auto at = std::bit_cast<std::uint32_t>(table.threshold(b));
    EXPECT_EQ(libmSrgbByte(table.threshold(b)), b);
    EXPECT_LT(libmSrgbByte(std::bit_cast<float>(at - 1)), b);
    for (std::uint32_t bits = at - std::min<std::uint32_t>(at, 20000); bits < at + 20000 && bits <= 0x3F800000u;
         ++bits) {
      const float c = std::bit_cast<float>(bits);
      ASSERT_EQ(table.encode(c), libmSrgbByte(c)) << "c = " << c << " (bits " << bits << ")";
    }
  }
}

TEST(SrgbByte, theTableGivesTheLibmByteOnAStrideThroughEveryFloatOfTheUnitInterval) {
  const SrgbByteTable& table = srgbByteTable();
  for (std::uint32_t bits = 0; bits <= 0x3F800000u; bits += 997) {
    const float c = std::bit_cast<float>(bits);
    ASSERT_EQ(table.encode(c), libmSrgbByte(c)) << "c = " << c << " (bits " << bits << ")";
  }
}

TEST(SrgbByte, valuesOutsideTheUnitIntervalClampAsTheLibmCodeDid) {
  const SrgbByteTable& table = srgbByteTable();
  const float inf = std::numeric_limits<float>::infinity();
  for (float c : {-inf, -1.0f, -1e-30f, -0.0f, 0.0f, std::numeric_limits<float>::denorm_min(), 1.0f,
                  std::nextafter(1.0f, 2.0f), 1.5f, 3e38f, inf}) {
    EXPECT_EQ(table.encode(c), libmSrgbByte(c)) << c;
    EXPECT_EQ(unitToByte(c), libmByte(c)) << c;
  }
  EXPECT_EQ(table.encode(std::numeric_limits<float>::quiet_NaN()), 0);
  EXPECT_EQ(unitToByte(std::numeric_limits<float>::quiet_NaN()), 0);
}

TEST(SrgbByte, unitToByteIsLroundAtEveryHalfwayPointAndAStrideBetween) {
  for (int k = 0; k < 255; ++k) {
    // The floats u whose u * 255 lies nearest k + 0.5, where rounding decides.
    const float mid = (float(k) + 0.5f) / 255.0f;
    auto bits = std::bit_cast<std::uint32_t>(mid);
    for (std::uint32_t b = bits - 64; b < bits + 64; ++b) {
      const float u = std::bit_cast<float>(b);
      ASSERT_EQ(unitToByte(u), libmByte(u)) << u;
    }
  }
  for (std::uint32_t bits = 0; bits <= 0x3F800000u; bits += 331) {
    const float u = std::bit_cast<float>(bits);
    ASSERT_EQ(unitToByte(u), libmByte(u)) << u;
  }
}

}  // namespace
}  // namespace patina::bake
