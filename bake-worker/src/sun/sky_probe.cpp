// Based on: thesis §5.5.2 (HDR sky probes per time step as SH lapse attributes); Debevec 1998
// (latitude-longitude light probes); BAKE-NOTES "Spherical harmonics" (remove the sun from the
// probe and add it analytically, or its projection is ringing noise; sums in double).
#include "sun/sky_probe.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>

#include "lighting/spherical_harmonics.h"

namespace patina::bake::sun {
namespace {

constexpr double kPi = std::numbers::pi;

double luminance(const float* p) { return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]; }

std::string pixelText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// The pixels 8-adjacent to `region` (marked 1 in `mask`) and not in it, azimuth wrapping; marks
// them 1 too.
std::vector<std::size_t> ringAround(const std::vector<std::size_t>& region, std::vector<std::uint8_t>& mask, int w,
                                    int h) {
  std::vector<std::size_t> ring;
  for (const std::size_t i : region) {
    const int r = int(i / std::size_t(w)), c = int(i % std::size_t(w));
    for (int dr = -1; dr <= 1; ++dr)
      for (int dc = -1; dc <= 1; ++dc) {
        const int rr = r + dr;
        if (rr < 0 || rr >= h) continue;
        const std::size_t j = std::size_t(rr) * std::size_t(w) + std::size_t((c + dc + w) % w);
        if (mask[j]) continue;
        mask[j] = 1;
        ring.push_back(j);
      }
  }
  return ring;
}

}  // namespace

std::array<double, 3> probeDirection(double u, double v, double north_azimuth_deg) {
  const double theta = v * kPi;
  const double azimuth = (u * 360.0 - 180.0 + north_azimuth_deg) * kPi / 180.0;
  const double s = std::sin(theta);
  return {std::sin(azimuth) * s, std::cos(azimuth) * s, std::cos(theta)};
}

ProbeProjection projectProbe(const ProbeImage& probe, const ProbeOptions& options) {
  const int w = probe.width, h = probe.height;
  const std::size_t n = std::size_t(w) * std::size_t(h);
  // Exact solid angle of a pixel of row r: (cos theta_r - cos theta_r+1) * 2 pi / W.
  std::vector<double> row_solid_angle(static_cast<std::size_t>(h));
  for (int r = 0; r < h; ++r) {
    row_solid_angle[std::size_t(r)] = (std::cos(kPi * r / h) - std::cos(kPi * (r + 1) / h)) * 2.0 * kPi / double(w);
  }
  std::vector<std::array<double, 3>> directions(n);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      directions[std::size_t(r) * std::size_t(w) + std::size_t(c)] =
          probeDirection((c + 0.5) / w, (r + 0.5) / h, options.north_azimuth_deg);

  std::vector<float> rgb = probe.rgb;  // the sun, when found, is replaced in this copy
  ProbeProjection out;

  std::vector<double> lum(n);
  for (std::size_t i = 0; i < n; ++i) lum[i] = luminance(&rgb[i * 3]);
  std::vector<double> sorted = lum;
  std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(n / 2), sorted.end());
  const double median = sorted[n / 2];
  const std::size_t peak = std::size_t(std::max_element(lum.begin(), lum.end()) - lum.begin());
  out.peak_over_median = median > 0.0 ? lum[peak] / median : (lum[peak] > 0.0 ? INFINITY : 0.0);
  const double threshold = options.sun_threshold * median;

  if (!(lum[peak] > threshold) || lum[peak] <= 0.0) {
    out.sun_note = "no pixel brighter than " + pixelText(options.sun_threshold) + " x the median luminance";
  } else {
    // 4-connected region of the peak above the threshold; azimuth wraps.
    std::vector<std::uint8_t> in_region(n, 0);
    std::vector<std::size_t> region{peak}, stack{peak};
    in_region[peak] = 1;
    double region_solid_angle = 0.0;
    while (!stack.empty()) {
      const std::size_t i = stack.back();
      stack.pop_back();
      const int r = int(i / std::size_t(w)), c = int(i % std::size_t(w));
      region_solid_angle += row_solid_angle[std::size_t(r)];
      const int nr[4] = {r - 1, r + 1, r, r}, nc[4] = {c, c, (c + w - 1) % w, (c + 1) % w};
      for (int k = 0; k < 4; ++k) {
        if (nr[k] < 0 || nr[k] >= h) continue;
        const std::size_t j = std::size_t(nr[k]) * std::size_t(w) + std::size_t(nc[k]);
        if (in_region[j] || !(lum[j] > threshold)) continue;
        in_region[j] = 1;
        region.push_back(j);
        stack.push_back(j);
      }
    }
    const double limit = std::max(options.max_sun_solid_angle, 9.0 * row_solid_angle[peak / std::size_t(w)]);
    if (region_solid_angle > limit) {
      out.sun_note = "the region brighter than " + pixelText(options.sun_threshold) + " x the median spans " +
                     pixelText(region_solid_angle) + " sr, more than a sun disc (" + pixelText(limit) +
                     " sr): kept as sky";
    } else {
      // The disc's antialiased rim and glare fall below the threshold: one ring of 8-neighbours
      // joins the region, and the sky behind the sun is the mean of the ring beyond it.
      const std::vector<std::size_t> rim = ringAround(region, in_region, w, h);
      region.insert(region.end(), rim.begin(), rim.end());
      const std::vector<std::size_t> outside = ringAround(region, in_region, w, h);
      double sky[3] = {0, 0, 0};
      for (const std::size_t j : outside)
        for (int ch = 0; ch < 3; ++ch) sky[ch] += rgb[j * 3 + std::size_t(ch)];
      for (double& v : sky) v /= double(std::max<std::size_t>(outside.size(), 1));
      region_solid_angle = 0.0;
      for (const std::size_t i : region) region_solid_angle += row_solid_angle[i / std::size_t(w)];
      double centroid[3] = {0, 0, 0};
      const double sky_luminance = 0.2126 * sky[0] + 0.7152 * sky[1] + 0.0722 * sky[2];
      for (const std::size_t i : region) {
        const double dw = row_solid_angle[i / std::size_t(w)];
        const double weight = std::max(0.0, lum[i] - sky_luminance) * dw;
        for (int k = 0; k < 3; ++k) centroid[k] += weight * directions[i][std::size_t(k)];
        for (int ch = 0; ch < 3; ++ch) {
          out.sun_irradiance[std::size_t(ch)] += std::max(0.0, double(rgb[i * 3 + std::size_t(ch)]) - sky[ch]) * dw;
          rgb[i * 3 + std::size_t(ch)] = float(sky[ch]);
        }
      }
      const double norm = std::sqrt(centroid[0] * centroid[0] + centroid[1] * centroid[1] + centroid[2] * centroid[2]);
      if (norm > 0.0) {
        out.has_sun = true;
        out.sun_direction = {centroid[0] / norm, centroid[1] / norm, centroid[2] / norm};
        out.sun_solid_angle = region_solid_angle;
        out.sun_pixels = int(region.size());
      } else {
        out.sun_note = "the bright region is no brighter than its surroundings";
      }
    }
  }

  // Projection, row by row in double.
  for (int r = 0; r < h; ++r) {
    std::array<std::array<double, 3>, 9> row{};
    for (int c = 0; c < w; ++c) {
      const std::size_t i = std::size_t(r) * std::size_t(w) + std::size_t(c);
      double y[9];
      lighting::evaluateShBasis(2, directions[i], y);
      for (int k = 0; k < 9; ++k)
        for (int ch = 0; ch < 3; ++ch) row[std::size_t(k)][std::size_t(ch)] += rgb[i * 3 + std::size_t(ch)] * y[k];
    }
    const double dw = row_solid_angle[std::size_t(r)];
    for (int k = 0; k < 9; ++k)
      for (int ch = 0; ch < 3; ++ch)
        out.sh[std::size_t(k)][std::size_t(ch)] += row[std::size_t(k)][std::size_t(ch)] * dw;
  }
  return out;
}

protocol::StatusOr<ProbeProjection> loadSkyProbe(const std::filesystem::path& file, const ProbeOptions& options) {
  auto probe = readProbeImage(file);
  if (!probe.isOk()) return probe.status();
  return projectProbe(*probe, options);
}

}  // namespace patina::bake::sun
