// Per-image colour correction (thesis §3.6, Eq. 3.1): a 4x4 affine matrix M in CIE XYZ that
// maps an image's samples onto the blended colours, fitted by weighted least squares. It is
// only *proposed* in the quality report, never applied silently: staff decide.
//
// Numerics (BAKE-NOTES "Colour-correction least squares"): the data are centred, the 3x3
// weighted scatter matrix is decomposed by Jacobi eigenvalues in double, and its condition
// number (of the centred design, sqrt(lambda_max / lambda_min)) is reported. Colours clustered
// in a small region of colour space make the system ill-conditioned: above kWellConditioned the
// fit is regularised by ridge toward the identity (the solution stays near "no change"); when
// the samples span no volume at all, or are too few, the correction is refused with a reason.
#pragma once

#include <array>
#include <span>
#include <string>

#include <nlohmann/json.hpp>

#include "color/color_space.h"

namespace patina::bake::color {

inline constexpr double kWellConditioned = 100.0;  // proposed as fitted below this
inline constexpr double kMaxRegularised = 1e8;     // refused above this
inline constexpr std::size_t kMinCorrectionSamples = 16;

struct ColorCorrection {
  enum class Kind { kProposed, kRegularised, kRefused };
  Kind kind = Kind::kRefused;
  std::array<double, 16> matrix{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};  // row-major, XYZ
  double condition = 0;  // of the centred weighted design matrix
  double ridge = 0;      // lambda used (0 when not regularised)
  std::string reason;    // why regularised or refused
  nlohmann::json toJson() const;
};

// Fits M with M [source; 1] ~ [target; 1], weights >= 0. Inputs are linear RGB; the fit is in
// XYZ. Always returns a finite matrix (identity when refused).
ColorCorrection proposeColorCorrection(std::span<const Rgb> source, std::span<const Rgb> target,
                                       std::span<const double> weights);

// The same fit from moments gathered one sample at a time and merged across blocks of points
// (the colour bake by blocks, issue 20: no image's samples are kept). Weighted means and
// centred co-moments are updated as in West 1979 (mean += w/W (x - mean), C += w dx dx'^T) and
// merged as Chan, Golub & LeVeque 1979; propose() equals proposeColorCorrection of the same
// samples up to rounding (the two-pass sums there, the running ones here).
class CorrectionMoments {
 public:
  void add(const Rgb& source, const Rgb& target, double weight);
  void merge(const CorrectionMoments& other);
  ColorCorrection propose() const;

 private:
  double total_ = 0;
  std::size_t used_ = 0;
  std::array<double, 3> ms_{0, 0, 0}, mt_{0, 0, 0};
  std::array<std::array<double, 3>, 3> a_{}, b_{};  // sum w ds ds^T, sum w dt ds^T (centred)
};

// Applies M (XYZ) to a linear RGB colour.
Rgb applyColorCorrection(const ColorCorrection& correction, const Rgb& rgb);

}  // namespace patina::bake::color
