#include "color/harmonization.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace patina::bake::color {
namespace {

// Darker samples than this (linear luminance) carry mostly noise and quantisation in the log
// domain (a background pixel at a silhouette, a deep shadow): they do not take part.
constexpr double kMinLuminance = 2e-3;
// Brighter samples (any linear channel) may be clipped by the sensor: an over-exposed photo's
// clipped highlights read 1 whatever its gain (measured on spot, whose light texture clips at
// x1.45: gain 1.01 found for 1 / 1.6 true with them, 0.6 without).
constexpr double kMaxChannel = 0.98;
// Samples weighing less than this (a silhouette's border ramp, a stencil) take no part.
constexpr double kMinWeight = 1e-3;
constexpr double kRidge = 1e-6;  // times the mean diagonal, toward a = 0

struct Dense {
  std::size_t n;
  std::vector<double> a;  // row-major n x n
  double& at(std::size_t r, std::size_t c) { return a[r * n + c]; }
  double at(std::size_t r, std::size_t c) const { return a[r * n + c]; }
};

// In-place Cholesky factor (lower) of an SPD matrix; false if it is not positive definite.
bool cholesky(Dense& m) {
  for (std::size_t j = 0; j < m.n; ++j) {
    double d = m.at(j, j);
    for (std::size_t k = 0; k < j; ++k) d -= m.at(j, k) * m.at(j, k);
    if (!(d > 0)) return false;
    d = std::sqrt(d);
    m.at(j, j) = d;
    for (std::size_t i = j + 1; i < m.n; ++i) {
      double s = m.at(i, j);
      for (std::size_t k = 0; k < j; ++k) s -= m.at(i, k) * m.at(j, k);
      m.at(i, j) = s / d;
    }
  }
  return true;
}

void choleskySolve(const Dense& l, std::vector<double>& x) {
  for (std::size_t i = 0; i < l.n; ++i) {
    double s = x[i];
    for (std::size_t k = 0; k < i; ++k) s -= l.at(i, k) * x[k];
    x[i] = s / l.at(i, i);
  }
  for (std::size_t i = l.n; i-- > 0;) {
    double s = x[i];
    for (std::size_t k = i + 1; k < l.n; ++k) s -= l.at(k, i) * x[k];
    x[i] = s / l.at(i, i);
  }
}

double norm(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s);
}

// sqrt-free 2-norm condition number of SPD `m` (factor `l`): lambda_max / lambda_min by power
// and inverse iteration (a few dozen steps: the estimate, not the exact value, is reported).
double conditionNumber(const Dense& m, const Dense& l) {
  const std::size_t n = m.n;
  std::vector<double> v(n), w(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = 1.0 + 0.01 * static_cast<double>(i % 7);
  double lmax = 0;
  for (int it = 0; it < 60; ++it) {
    const double nv = norm(v);
    for (double& x : v) x /= nv;
    for (std::size_t r = 0; r < n; ++r) {
      double s = 0;
      for (std::size_t c = 0; c < n; ++c) s += m.at(r, c) * v[c];
      w[r] = s;
    }
    lmax = norm(w);
    v = w;
  }
  for (std::size_t i = 0; i < n; ++i) v[i] = 1.0 - 0.013 * static_cast<double>(i % 5);
  double inv = 0;
  for (int it = 0; it < 60; ++it) {
    const double nv = norm(v);
    for (double& x : v) x /= nv;
    choleskySolve(l, v);
    inv = norm(v);
  }
  return inv > 0 ? lmax * inv : std::numeric_limits<double>::infinity();
}

double weightedMedian(std::vector<std::pair<double, double>>& values) {  // (value, weight)
  std::sort(values.begin(), values.end());
  double total = 0;
  for (const auto& v : values) total += v.second;
  double running = 0;
  for (const auto& v : values) {
    running += v.second;
    if (running >= 0.5 * total) return v.first;
  }
  return values.empty() ? 0 : values.back().first;
}

}  // namespace

nlohmann::json HarmonizationResult::toJson() const {
  std::size_t unsolved = 0;
  for (std::uint8_t s : solved) unsolved += s == 0;
  return {
      {"model", "gain per photo and channel (log domain), least squares over the overlaps, Tukey IRLS"},
      {"fixed", "solved with the mean log-gain fixed at 0 (ridge 1e-6 toward gain 1), then shifted so that the median "
                "photo's gain is 1 per channel"},
      {"conditionNumber", std::isfinite(condition) ? nlohmann::json(condition) : nlohmann::json(nullptr)},
      {"points", points},
      {"samples", samples},
      {"iterations", iterations},
      {"photosWithoutOverlap", unsolved}};
}

HarmonizationResult solveHarmonization(const std::vector<std::vector<HarmonizationSample>>& points, std::size_t images,
                                       int robust_iterations) {
  HarmonizationResult out;
  out.gain.assign(images, {1.0, 1.0, 1.0});
  out.solved.assign(images, 0);
  if (images == 0) return out;
  struct Entry {
    std::uint32_t image;
    double weight;
    Rgb color;
    double rho = 1;  // robust weight
  };
  std::vector<std::vector<Entry>> data;
  for (const auto& samples : points) {
    std::vector<Entry> entries;
    for (const HarmonizationSample& s : samples) {
      if (!(s.weight > 0) || s.image >= images) continue;
      entries.push_back({s.image, s.weight, s.color, 1});
    }
    if (entries.size() >= 2) data.push_back(std::move(entries));
  }
  for (const auto& d : data) out.samples += d.size();
  out.points = data.size();
  std::vector<std::array<double, 3>> a(images, {0.0, 0.0, 0.0});
  // Per pair of photos (k < l) and channel: the sums of each one's colours over their common
  // points (both below kMaxChannel), weighted by the smaller of the two weights, and that weight.
  const std::size_t pairs = images * images;
  std::vector<std::array<double, 6>> sums(pairs);
  std::vector<double> overlap(pairs);
  for (int iteration = 0; iteration <= robust_iterations; ++iteration) {
    std::fill(sums.begin(), sums.end(), std::array<double, 6>{});
    std::fill(overlap.begin(), overlap.end(), 0.0);
    for (const auto& entries : data) {
      for (std::size_t j = 0; j < entries.size(); ++j) {
        const Entry& e = entries[j];
        if (!(e.rho > 0) || std::max({e.color[0], e.color[1], e.color[2]}) >= kMaxChannel) continue;
        for (std::size_t q = j + 1; q < entries.size(); ++q) {
          const Entry& f = entries[q];
          if (!(f.rho > 0) || std::max({f.color[0], f.color[1], f.color[2]}) >= kMaxChannel) continue;
          const bool ordered = e.image < f.image;
          const Entry& lo = ordered ? e : f;
          const Entry& hi = ordered ? f : e;
          // Every common point counts alike (a mean over the overlap, which blur and noise
          // do not bias); the masks only decide which points take part.
          const double v = std::min(e.rho, f.rho) * (e.weight > kMinWeight && f.weight > kMinWeight ? 1.0 : 0.0);
          const std::size_t p = static_cast<std::size_t>(lo.image) * images + hi.image;
          overlap[p] += v;
          for (std::size_t c = 0; c < 3; ++c) {
            sums[p][c] += v * lo.color[c];
            sums[p][3 + c] += v * hi.color[c];
          }
        }
      }
    }
    // Normal equations of sum_{k<l} N_kl (a_k - a_l - d_kl)^2, d_kl = log(S_l / S_k) on their
    // overlap: a graph Laplacian.
    Dense l{images, std::vector<double>(images * images, 0.0)};
    std::vector<std::array<double, 3>> b(images, {0.0, 0.0, 0.0});
    double total_overlap = 0;
    for (double o : overlap) total_overlap += o;
    for (std::size_t k = 0; k < images; ++k) {
      for (std::size_t m = k + 1; m < images; ++m) {
        const std::size_t p = k * images + m;
        if (!(overlap[p] > 1e-9 * total_overlap)) continue;
        bool usable = true;
        std::array<double, 3> d{};
        for (std::size_t c = 0; c < 3; ++c) {
          usable = usable && sums[p][c] > kMinLuminance * overlap[p] && sums[p][3 + c] > kMinLuminance * overlap[p];
          if (usable) d[c] = std::log(sums[p][3 + c] / sums[p][c]);
        }
        if (!usable) continue;
        const double nkl = overlap[p];
        l.at(k, k) += nkl;
        l.at(m, m) += nkl;
        l.at(k, m) -= nkl;
        l.at(m, k) -= nkl;
        for (std::size_t c = 0; c < 3; ++c) {
          b[k][c] += nkl * d[c];
          b[m][c] -= nkl * d[c];
        }
      }
    }
    double trace = 0;
    for (std::size_t k = 0; k < images; ++k) {
      trace += l.at(k, k);
      out.solved[k] = l.at(k, k) > 0 ? 1 : 0;
    }
    const double s = trace > 0 ? trace / static_cast<double>(images) : 1.0;
    Dense m = l;
    for (std::size_t r = 0; r < images; ++r) {
      for (std::size_t c = 0; c < images; ++c) m.at(r, c) += s / static_cast<double>(images);  // sum a = 0
      m.at(r, r) += kRidge * s;
    }
    Dense factor = m;
    if (!cholesky(factor)) break;  // cannot happen for a Laplacian plus a positive shift; keep the last gains
    for (std::size_t c = 0; c < 3; ++c) {
      std::vector<double> x(images);
      for (std::size_t k = 0; k < images; ++k) x[k] = b[k][c];
      choleskySolve(factor, x);
      for (std::size_t k = 0; k < images; ++k) a[k][c] = x[k];
    }
    out.iterations = iteration + 1;
    if (iteration == robust_iterations) {
      out.condition = conditionNumber(m, factor);
      break;
    }
    // Residuals (log domain, Euclidean over the channels) of the harmonised samples against
    // each point's weighted median (per channel: an occluder's samples do not move it), less
    // their photo's weighted median deviation (so that a gain the plain solve got wrong — an
    // occluder over a third of a photo pulls it — does not make every sample of that photo an
    // outlier), then Tukey weights for the next sums.
    std::vector<std::vector<std::array<double, 3>>> deviation(data.size());
    std::vector<std::array<std::vector<std::pair<double, double>>, 3>> per_photo(images);
    std::vector<std::pair<double, double>> values;
    for (std::size_t i = 0; i < data.size(); ++i) {
      std::array<double, 3> centre{};
      for (std::size_t c = 0; c < 3; ++c) {
        values.clear();
        for (const Entry& e : data[i]) {
          values.emplace_back(std::log(std::max<double>(e.color[c], kMinLuminance)) + a[e.image][c], e.weight);
        }
        centre[c] = weightedMedian(values);
      }
      for (const Entry& e : data[i]) {
        std::array<double, 3> d{};
        for (std::size_t c = 0; c < 3; ++c) {
          d[c] = std::log(std::max<double>(e.color[c], kMinLuminance)) + a[e.image][c] - centre[c];
          per_photo[e.image][c].emplace_back(d[c], e.weight);
        }
        deviation[i].push_back(d);
      }
    }
    std::vector<std::array<double, 3>> offset(images, {0.0, 0.0, 0.0});
    for (std::size_t k = 0; k < images; ++k) {
      for (std::size_t c = 0; c < 3; ++c) {
        if (!per_photo[k][c].empty()) offset[k][c] = weightedMedian(per_photo[k][c]);
      }
    }
    std::vector<std::pair<double, double>> residuals;
    std::vector<std::vector<double>> r(data.size());
    for (std::size_t i = 0; i < data.size(); ++i) {
      for (std::size_t j = 0; j < data[i].size(); ++j) {
        const auto& o = offset[data[i][j].image];
        double d2 = 0;
        for (std::size_t c = 0; c < 3; ++c) d2 += (deviation[i][j][c] - o[c]) * (deviation[i][j][c] - o[c]);
        r[i].push_back(std::sqrt(d2));
        residuals.emplace_back(std::sqrt(d2), data[i][j].weight);
      }
    }
    const double scale = std::max(0.15, 4.685 * 1.4826 * weightedMedian(residuals));
    for (std::size_t i = 0; i < data.size(); ++i) {
      for (std::size_t j = 0; j < data[i].size(); ++j) {
        const double u = r[i][j] / scale;
        data[i][j].rho = u < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      }
    }
  }
  // The level: the median photo keeps its colours (per channel, the median log-gain of the
  // photos that overlap is 0), so one photo exposed far off does not move the result.
  for (int c = 0; c < 3; ++c) {
    std::vector<double> solved_a;
    for (std::size_t k = 0; k < images; ++k) {
      if (out.solved[k]) solved_a.push_back(a[k][c]);
    }
    if (solved_a.empty()) continue;
    std::sort(solved_a.begin(), solved_a.end());
    const std::size_t h = solved_a.size() / 2;
    const double median = solved_a.size() % 2 ? solved_a[h] : 0.5 * (solved_a[h - 1] + solved_a[h]);
    for (std::size_t k = 0; k < images; ++k) a[k][c] -= median;
  }
  for (std::size_t k = 0; k < images; ++k) {
    for (int c = 0; c < 3; ++c) out.gain[k][c] = out.solved[k] ? std::exp(a[k][c]) : 1.0;
  }
  return out;
}

}  // namespace patina::bake::color
