// Global colour harmonisation of a photo set before blending (issue 17 item 2): one gain per
// photo and channel, solved jointly over all photos so that their overlaps agree.
//
// Model (the gain compensation of Brown & Lowe 2007, IJCV §6, in the log domain): photo k's
// linear colour at a surface point is its colour times exp(-a_k) per channel. For every pair of
// photos (k, l) the mean colours of their common points, S_k and S_l (each common point counts
// alike: a mean over the overlap, which neither blur nor noise biases; the masks only decide
// which points take part), give d_kl = log(S_l / S_k) ~ a_k - a_l, and
//   min_a sum_{k<l} N_kl (a_k - a_l - d_kl)^2      (N_kl: the number of common points)
// is a weighted graph Laplacian system L a = b. Its null space (a constant added to every a_k)
// is fixed by the mean of the log-gains, sum_k a_k = 0 (a rank-one term added to L); a ridge of
// 1e-6 times the mean diagonal toward "no change" fixes the level of photos that overlap
// nothing. The system is solved by Cholesky in double; its condition number (power and inverse
// iteration) is reported. The solution is then shifted so that the median photo keeps its
// colours (median log-gain 0 per channel): with the mean fixed, one photo exposed x1.45 moved
// every colour of an 8-photo set by 5%. The gain applied is exp(a_k).
//
// Points with a channel at 0.98 or more in either photo of a pair (possibly clipped) do not
// count for that pair: an over-exposed photo's clipped highlights read 1 whatever its gain.
// Outliers (an occluder, a glint, a misregistered photo) are down-weighted by iteratively
// reweighted least squares: after a plain solve, each sample's residual (Euclidean over the
// three log channels) against its point's weighted median is weighted with Tukey's biweight,
// scale max(0.15, 4.685 * 1.4826 * MAD), and the sums are formed again.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "color/color_space.h"

namespace patina::bake::color {

struct HarmonizationSample {
  double weight = 0;
  Rgb color{0, 0, 0};  // linear
  std::uint32_t image = 0;
};

struct HarmonizationResult {
  std::vector<std::array<double, 3>> gain;  // per photo and channel; 1 = unchanged
  std::vector<std::uint8_t> solved;         // 1 = the photo overlaps others (its gain is determined)
  double condition = 1;                     // of the regularised normal matrix
  std::size_t points = 0;                   // points with two or more samples that took part
  std::size_t samples = 0;
  int iterations = 0;
  nlohmann::json toJson() const;
};

// `points`: per sampled surface point, its samples (any order). Photos are 0 .. images-1.
HarmonizationResult solveHarmonization(const std::vector<std::vector<HarmonizationSample>>& points, std::size_t images,
                                       int robust_iterations = 3);

}  // namespace patina::bake::color
