#include "color/color_space.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "color/color_mapping.h"

namespace patina::bake::color {
namespace {

TEST(ColorSpace, srgbRoundTripsEvery8BitValue) {
  for (int i = 0; i < 256; ++i) {
    const auto v = static_cast<std::uint8_t>(i);
    EXPECT_EQ(linearToSrgb8(srgb8ToLinear(v)), v);
  }
  EXPECT_FLOAT_EQ(srgbToLinear(1.0f), 1.0f);
  EXPECT_NEAR(srgbToLinear(0.5f), 0.21404f, 1e-5);  // IEC 61966-2-1
}

TEST(ColorSpace, labOfReferenceColours) {
  const Lab white = linearRgbToLab({1, 1, 1});
  EXPECT_NEAR(white[0], 100, 1e-3);
  EXPECT_NEAR(white[1], 0, 1e-2);
  EXPECT_NEAR(white[2], 0, 1e-2);
  const Lab black = linearRgbToLab({0, 0, 0});
  EXPECT_NEAR(black[0], 0, 1e-9);
  // sRGB red (255, 0, 0): L* 53.24, a* 80.09, b* 67.20 (Lindbloom's calculator, D65).
  const Lab red = linearRgbToLab({1, 0, 0});
  EXPECT_NEAR(red[0], 53.24, 0.01);
  EXPECT_NEAR(red[1], 80.09, 0.01);
  EXPECT_NEAR(red[2], 67.20, 0.01);
  EXPECT_NEAR(deltaE76(Rgb{1, 1, 1}, Rgb{0, 0, 0}), 100, 1e-3);
}

// --- the weighted mean (thesis §3.4.2: weights spanning many orders of magnitude) ---------

TEST(WeightedMean, weightsSpanning1e30To1MatchAnExactReference) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> exponent(-30, 0), colour(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    WeightedMean mean;
    long double total = 0, sum[3] = {0, 0, 0};
    for (int k = 0; k < 5000; ++k) {
      const double w = std::pow(10.0, exponent(rng));
      const Rgb c{static_cast<float>(colour(rng)), static_cast<float>(colour(rng)), static_cast<float>(colour(rng))};
      mean.add(w, c);
      total += w;
      for (int ch = 0; ch < 3; ++ch) sum[ch] += static_cast<long double>(w) * c[ch];
    }
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_NEAR(mean.mean[ch], static_cast<double>(sum[ch] / total), 1e-12);
    }
  }
}

TEST(WeightedMean, tinyWeightsKeepTheirColour) {
  // Five masks of 1e-8 each give 1e-40: below float's normal range, zero under FTZ in float.
  WeightedMean mean;
  mean.add(1e-40, Rgb{0.25f, 0.5f, 0.75f});
  mean.add(3e-40, Rgb{0.75f, 0.5f, 0.25f});
  EXPECT_NEAR(mean.mean[0], 0.625, 1e-15);
  EXPECT_NEAR(mean.mean[2], 0.375, 1e-15);
  // The same in float, the naive way, loses everything.
  const float w1 = 1e-20f * 1e-20f, w2 = 3e-20f * 1e-20f;
  const volatile float naive_total = w1 + w2;
  EXPECT_LT(naive_total, 1e-38f);  // denormal or zero: the naive float mean is unusable
}

TEST(WeightedMean, equalTinyAndHugeWeightsAreAConvexCombination) {
  WeightedMean mean;
  mean.add(1.0, Rgb{1, 1, 1});
  mean.add(1e-30, Rgb{0, 0, 0});
  EXPECT_DOUBLE_EQ(mean.mean[0], 1.0);  // 1 - 1e-30 rounds to 1: correct to double precision
  WeightedMean none;
  none.add(0.0, Rgb{1, 1, 1});
  none.add(std::nan(""), Rgb{1, 1, 1});
  EXPECT_EQ(none.total, 0.0);  // zero and NaN weights are ignored, never divide
}

}  // namespace
}  // namespace patina::bake::color
