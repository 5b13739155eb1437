#include "lighting/attribute_encoding.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace patina::bake::lighting {
namespace {

TEST(AoEncoding, unorm8AndUnorm16RoundTripWithinHalfStep) {
  const std::vector<float> ao{0.0f, 1.0f, 0.5f, 0.123f, 0.999f, -0.5f, 2.0f, std::numeric_limits<float>::quiet_NaN()};
  const auto b8 = encodeAoUnorm(ao, 8);
  const auto b16 = encodeAoUnorm(ao, 16);
  ASSERT_EQ(b8.size(), ao.size());
  ASSERT_EQ(b16.size(), 2 * ao.size());
  EXPECT_EQ(b8[0], 0);
  EXPECT_EQ(b8[1], 255);
  EXPECT_EQ(b8[2], 128);
  EXPECT_EQ(b16[2], 0xFF);  // 1.0 -> 65535, little-endian
  EXPECT_EQ(b16[3], 0xFF);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_NEAR(decodeAoUnorm(b8, 8, i), ao[i], 0.5 / 255 + 1e-7);
    EXPECT_NEAR(decodeAoUnorm(b16, 16, i), ao[i], 0.5 / 65535 + 1e-7);
  }
  EXPECT_EQ(decodeAoUnorm(b8, 8, 5), 0.0f);  // clamped
  EXPECT_EQ(decodeAoUnorm(b8, 8, 6), 1.0f);
  EXPECT_EQ(decodeAoUnorm(b8, 8, 7), 0.0f);  // NaN -> 0
  try {
    (void)encodeAoUnorm(ao, 12);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "encodeAoUnorm: bits must be 8 or 16, got 12");
  }
}

TEST(ShEncoding, int16WithScaleRoundTripsWithinHalfStep) {
  const std::vector<float> t{0.2820948f, -0.3257f, 0.1577f, 0.0f, -0.01f, 0.5f};
  const double scale = shEncodingScale(t);
  EXPECT_DOUBLE_EQ(scale, 0.5 / 32767.0);
  const auto bytes = encodeShInt16(t, scale);
  ASSERT_EQ(bytes.size(), 2 * t.size());
  EXPECT_EQ(bytes[10], 0xFF);  // 0.5 -> 32767 = 0x7FFF
  EXPECT_EQ(bytes[11], 0x7F);
  for (std::size_t i = 0; i < t.size(); ++i) {
    EXPECT_NEAR(decodeShInt16(bytes, scale, i), t[i], 0.5 * scale + 1e-9);
  }
  EXPECT_DOUBLE_EQ(shEncodingScale(std::vector<float>{0.0f, 0.0f}), 1.0 / 32767.0);
}

}  // namespace
}  // namespace patina::bake::lighting
