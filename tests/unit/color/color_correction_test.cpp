#include "color/color_correction.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

namespace patina::bake::color {
namespace {

// A known affine map in linear RGB (a per-channel gain with cross-talk plus an offset), which
// is also affine in XYZ (XYZ is linear in RGB).
Rgb knownMap(const Rgb& c) {
  return {0.80f * c[0] + 0.05f * c[1] + 0.01f, 0.02f * c[0] + 0.90f * c[1] + 0.03f * c[2],
          0.70f * c[2] + 0.04f * c[1] + 0.02f};
}

TEST(ColorCorrection, recoversAKnownAffineMapFromSpreadColours) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(0.05f, 0.95f);
  std::vector<Rgb> source, target;
  std::vector<double> weight;
  for (int i = 0; i < 500; ++i) {
    const Rgb c{u(rng), u(rng), u(rng)};
    source.push_back(c);
    target.push_back(knownMap(c));
    weight.push_back(std::pow(10.0, -6.0 * u(rng)));  // weights over six orders of magnitude
  }
  ColorCorrection k = proposeColorCorrection(source, target, weight);
  EXPECT_EQ(k.kind, ColorCorrection::Kind::kProposed);
  EXPECT_LT(k.condition, kWellConditioned);
  EXPECT_TRUE(k.reason.empty());
  for (const Rgb& c : {Rgb{0.1f, 0.5f, 0.9f}, Rgb{0.7f, 0.2f, 0.3f}}) {
    const Rgb got = applyColorCorrection(k, c), want = knownMap(c);
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(got[ch], want[ch], 1e-5);
  }
  EXPECT_EQ(k.toJson()["status"], "proposed");
  EXPECT_EQ(k.matrix[15], 1.0);
}

TEST(ColorCorrection, nearMonochromeImageIsRegularisedFiniteAndBounded) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> u(-0.002f, 0.002f);
  std::vector<Rgb> source, target;
  std::vector<double> weight;
  for (int i = 0; i < 400; ++i) {
    const Rgb c{0.40f + u(rng), 0.38f + u(rng), 0.35f + u(rng)};  // a stone surface, spread 0.002
    source.push_back(c);
    target.push_back({c[0] * 0.9f + u(rng), c[1] * 0.92f + u(rng), c[2] * 0.95f + u(rng)});  // plus noise
    weight.push_back(1.0);
  }
  ColorCorrection k = proposeColorCorrection(source, target, weight);
  EXPECT_NE(k.kind, ColorCorrection::Kind::kProposed);
  EXPECT_FALSE(k.reason.empty());
  for (double m : k.matrix) {
    EXPECT_TRUE(std::isfinite(m));
    EXPECT_LT(std::abs(m), 2.0);  // near the identity, not the wild fit the noise would give
  }
  // The regularised map still moves the cluster's colour toward the target.
  const Rgb mean = applyColorCorrection(k, {0.40f, 0.38f, 0.35f});
  EXPECT_NEAR(mean[0], 0.36f, 0.01f);
  EXPECT_NEAR(mean[2], 0.3325f, 0.01f);
  // And maps any colour to something finite and bounded.
  const Rgb far = applyColorCorrection(k, {1.0f, 0.0f, 1.0f});
  for (float c : far) {
    EXPECT_TRUE(std::isfinite(c));
    EXPECT_LT(std::abs(c), 3.0f);
  }
}

TEST(ColorCorrection, refusesOneColourAndTooFewSamples) {
  std::vector<Rgb> grey(100, Rgb{0.2f, 0.2f, 0.2f});
  std::vector<double> ones(100, 1.0);
  ColorCorrection k = proposeColorCorrection(grey, grey, ones);
  EXPECT_EQ(k.kind, ColorCorrection::Kind::kRefused);
  EXPECT_EQ(k.reason, "the image's colours span no range (spread 0.000000)");
  EXPECT_EQ(k.matrix, (ColorCorrection{}.matrix));  // identity: nothing is changed
  EXPECT_EQ(k.toJson()["conditionNumber"], nullptr);
  ColorCorrection few =
      proposeColorCorrection(std::span(grey).first(5), std::span(grey).first(5), std::span(ones).first(5));
  EXPECT_EQ(few.kind, ColorCorrection::Kind::kRefused);
  EXPECT_EQ(few.reason, "too few samples (5, need 16)");
}

}  // namespace
}  // namespace patina::bake::color
