#include "color/color_correction.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace patina::bake::color {
namespace {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<std::array<double, 3>, 3>;

Vec3 toXyz(const Rgb& c) {
  return {0.4124564 * c[0] + 0.3575761 * c[1] + 0.1804375 * c[2],
          0.2126729 * c[0] + 0.7151522 * c[1] + 0.0721750 * c[2],
          0.0193339 * c[0] + 0.1191920 * c[1] + 0.9503041 * c[2]};
}

Rgb toRgb(const Vec3& x) {
  return {static_cast<float>(3.2404542 * x[0] - 1.5371385 * x[1] - 0.4985314 * x[2]),
          static_cast<float>(-0.9692660 * x[0] + 1.8760108 * x[1] + 0.0415560 * x[2]),
          static_cast<float>(0.0556434 * x[0] - 0.2040259 * x[1] + 1.0572252 * x[2])};
}

// Eigen-decomposition of a symmetric NxN matrix by cyclic Jacobi rotations: a = V diag(e) V^T.
template <int N>
void jacobiEigen(std::array<std::array<double, N>, N> a, std::array<double, N>& e,
                 std::array<std::array<double, N>, N>& v) {
  for (int r = 0; r < N; ++r)
    for (int c = 0; c < N; ++c) v[r][c] = r == c ? 1.0 : 0.0;
  for (int sweep = 0; sweep < 60; ++sweep) {
    double off = 0;
    for (int p = 0; p < N; ++p)
      for (int q = p + 1; q < N; ++q) off += a[p][q] * a[p][q];
    if (off < 1e-300) break;
    for (int p = 0; p < N - 1; ++p) {
      for (int q = p + 1; q < N; ++q) {
        if (std::abs(a[p][q]) < 1e-300) continue;
        const double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1));
        const double c = 1 / std::sqrt(t * t + 1), s = t * c;
        for (int k = 0; k < N; ++k) {  // a = J^T a J
          const double akp = a[k][p], akq = a[k][q];
          a[k][p] = c * akp - s * akq;
          a[k][q] = s * akp + c * akq;
        }
        for (int k = 0; k < N; ++k) {
          const double apk = a[p][k], aqk = a[q][k];
          a[p][k] = c * apk - s * aqk;
          a[q][k] = s * apk + c * aqk;
        }
        for (int k = 0; k < N; ++k) {
          const double vkp = v[k][p], vkq = v[k][q];
          v[k][p] = c * vkp - s * vkq;
          v[k][q] = s * vkp + c * vkq;
        }
      }
    }
  }
  for (int k = 0; k < N; ++k) e[k] = a[k][k];
}

// The fit from the weighted means and the normalised centred scatter (A) and cross (B) terms.
ColorCorrection solveCorrection(const Vec3& ms, const Vec3& mt, const Mat3& a, const Mat3& b);

}  // namespace

nlohmann::json ColorCorrection::toJson() const {
  const char* names[] = {"proposed", "regularised", "refused"};
  nlohmann::json m = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) m.push_back({matrix[r * 4], matrix[r * 4 + 1], matrix[r * 4 + 2], matrix[r * 4 + 3]});
  nlohmann::json out = {
      {"status", names[static_cast<int>(kind)]},
      {"space", "XYZ"},
      {"matrix", m},
      {"conditionNumber", std::isfinite(condition) ? nlohmann::json(condition) : nlohmann::json(nullptr)}};
  if (ridge > 0) out["ridge"] = ridge;
  if (!reason.empty()) out["reason"] = reason;
  return out;
}

ColorCorrection proposeColorCorrection(std::span<const Rgb> source, std::span<const Rgb> target,
                                       std::span<const double> weights) {
  ColorCorrection out;
  const std::size_t n = std::min({source.size(), target.size(), weights.size()});
  double total = 0;
  std::size_t used = 0;
  Vec3 ms{0, 0, 0}, mt{0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights[i];
    if (!(w > 0) || !std::isfinite(w)) continue;
    ++used;
    total += w;
    const Vec3 s = toXyz(source[i]), t = toXyz(target[i]);
    for (int c = 0; c < 3; ++c) {
      ms[c] += w * s[c];
      mt[c] += w * t[c];
    }
  }
  if (used < kMinCorrectionSamples) {
    out.reason = "too few samples (" + std::to_string(used) + ", need " + std::to_string(kMinCorrectionSamples) + ")";
    out.condition = std::numeric_limits<double>::infinity();
    return out;
  }
  for (int c = 0; c < 3; ++c) {
    ms[c] /= total;
    mt[c] /= total;
  }
  // Centred weighted scatter A = sum w ds ds^T and cross term B = sum w dt ds^T (normalised by the weight).
  Mat3 a{}, b{};
  for (std::size_t i = 0; i < n; ++i) {
    const double w = weights[i];
    if (!(w > 0) || !std::isfinite(w)) continue;
    const Vec3 s = toXyz(source[i]), t = toXyz(target[i]);
    const Vec3 ds{s[0] - ms[0], s[1] - ms[1], s[2] - ms[2]}, dt{t[0] - mt[0], t[1] - mt[1], t[2] - mt[2]};
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) {
        a[r][c] += w / total * ds[r] * ds[c];
        b[r][c] += w / total * dt[r] * ds[c];
      }
    }
  }
  return solveCorrection(ms, mt, a, b);
}

namespace {
ColorCorrection solveCorrection(const Vec3& ms, const Vec3& mt, const Mat3& a, const Mat3& b) {
  ColorCorrection out;
  Vec3 e;
  Mat3 v;
  jacobiEigen<3>(a, e, v);
  const double lmax = std::max({e[0], e[1], e[2]});
  // Colour spread (standard deviation along the widest direction) below 1e-4 in XYZ: the
  // samples are one colour; no matrix is determined by them.
  if (!(lmax > 1e-8)) {
    out.reason = "the image's colours span no range (spread " + std::to_string(std::sqrt(std::max(lmax, 0.0))) + ")";
    out.condition = std::numeric_limits<double>::infinity();
    return out;
  }
  // Condition number of the affine design [X 1] (rows = weighted samples), from the eigenvalues
  // of its 4x4 second-moment matrix: it grows as the colours cluster (spread 0.3 -> ~16,
  // spread 0.002 -> ~2000), which is when the fitted matrix follows noise.
  std::array<std::array<double, 4>, 4> full{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) full[r][c] = a[r][c] + ms[r] * ms[c];
    full[r][3] = full[3][r] = ms[r];
  }
  full[3][3] = 1;
  std::array<double, 4> fe;
  std::array<std::array<double, 4>, 4> fv;
  jacobiEigen<4>(full, fe, fv);
  const double fmax = std::max({fe[0], fe[1], fe[2], fe[3]});
  const double fmin = std::min({fe[0], fe[1], fe[2], fe[3]});
  out.condition = fmin > 0 ? std::sqrt(fmax / fmin) : std::numeric_limits<double>::infinity();
  if (!(out.condition <= kMaxRegularised)) {
    out.reason = "colours lie on a plane or line in XYZ (condition number above 1e8)";
    return out;
  }
  double ridge = 0;
  if (out.condition > kWellConditioned) {
    // Ridge toward the identity on the centred system: M (A + lambda I) = B + lambda I, with
    // lambda = lambda_max / kWellConditioned^2 of the affine design, so directions the samples
    // barely span keep the identity and the offset carries the mean shift.
    ridge = fmax / (kWellConditioned * kWellConditioned);
    out.kind = ColorCorrection::Kind::kRegularised;
    out.ridge = ridge;
    out.reason = "colours clustered in a small region of colour space (condition number " +
                 std::to_string(static_cast<long long>(std::lround(out.condition))) + "); ridge toward identity";
  } else {
    out.kind = ColorCorrection::Kind::kProposed;
  }
  // (A + ridge I)^-1 = V diag(1 / (e + ridge)) V^T
  Mat3 inv{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += v[r][k] * v[c][k] / (std::max(0.0, e[k]) + ridge);
      inv[r][c] = s;
    }
  }
  Mat3 m{};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      double s = 0;
      for (int k = 0; k < 3; ++k) s += (b[r][k] + (r == k ? ridge : 0.0)) * inv[k][c];
      m[r][c] = s;
    }
  }
  for (int r = 0; r < 3; ++r) {
    double offset = mt[r];
    for (int c = 0; c < 3; ++c) {
      out.matrix[r * 4 + c] = m[r][c];
      offset -= m[r][c] * ms[c];
    }
    out.matrix[r * 4 + 3] = offset;
  }
  out.matrix[12] = out.matrix[13] = out.matrix[14] = 0;
  out.matrix[15] = 1;
  for (double x : out.matrix) {
    if (!std::isfinite(x)) {  // cannot happen with the bounds above; never hand out a non-finite matrix
      out = ColorCorrection{};
      out.reason = "the fit is not finite";
      return out;
    }
  }
  return out;
}
}  // namespace

void CorrectionMoments::add(const Rgb& source, const Rgb& target, double w) {
  if (!(w > 0) || !std::isfinite(w)) return;
  ++used_;
  total_ += w;
  const double f = w / total_;
  const Vec3 s = toXyz(source), t = toXyz(target);
  Vec3 ds0, dt0, ds1;
  for (int c = 0; c < 3; ++c) {
    ds0[c] = s[c] - ms_[c];
    dt0[c] = t[c] - mt_[c];
    ms_[c] += f * ds0[c];
    mt_[c] += f * dt0[c];
    ds1[c] = s[c] - ms_[c];
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      a_[r][c] += w * ds0[r] * ds1[c];
      b_[r][c] += w * dt0[r] * ds1[c];
    }
  }
}

void CorrectionMoments::merge(const CorrectionMoments& o) {
  if (o.used_ == 0) return;
  if (used_ == 0) {
    *this = o;
    return;
  }
  const double total = total_ + o.total_;
  const double f = o.total_ / total, cross = total_ * o.total_ / total;
  Vec3 ds, dt;
  for (int c = 0; c < 3; ++c) {
    ds[c] = o.ms_[c] - ms_[c];
    dt[c] = o.mt_[c] - mt_[c];
  }
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      a_[r][c] += o.a_[r][c] + cross * ds[r] * ds[c];
      b_[r][c] += o.b_[r][c] + cross * dt[r] * ds[c];
    }
  }
  for (int c = 0; c < 3; ++c) {
    ms_[c] += f * ds[c];
    mt_[c] += f * dt[c];
  }
  total_ = total;
  used_ += o.used_;
}

ColorCorrection CorrectionMoments::propose() const {
  if (used_ < kMinCorrectionSamples) {
    ColorCorrection out;
    out.reason = "too few samples (" + std::to_string(used_) + ", need " + std::to_string(kMinCorrectionSamples) + ")";
    out.condition = std::numeric_limits<double>::infinity();
    return out;
  }
  Mat3 a, b;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      a[r][c] = a_[r][c] / total_;
      b[r][c] = b_[r][c] / total_;
    }
  }
  return solveCorrection(ms_, mt_, a, b);
}

Rgb applyColorCorrection(const ColorCorrection& k, const Rgb& rgb) {
  const Vec3 x = toXyz(rgb);
  Vec3 y;
  for (int r = 0; r < 3; ++r) {
    y[r] = k.matrix[r * 4] * x[0] + k.matrix[r * 4 + 1] * x[1] + k.matrix[r * 4 + 2] * x[2] + k.matrix[r * 4 + 3];
  }
  return toRgb(y);
}

}  // namespace patina::bake::color
