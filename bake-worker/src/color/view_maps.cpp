#include "color/view_maps.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "parallel_for.h"

namespace patina::bake::color {

void parallelFor(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& fn) {
  // At least 64 items per thread; about 256 chunks, so that expensive regions (rows that hit
  // the model) spread over the threads. The chunks depend on n alone (bake::parallelFor).
  ParallelOptions options;
  options.threads = static_cast<int>(
      std::min<std::size_t>(static_cast<std::size_t>(resolveThreads(threads)), std::max<std::size_t>(1, n / 64)));
  options.grain = std::max<std::size_t>(16, (n + 255) / 256);
  bake::parallelFor(n, options, [&](const ParallelChunk& chunk) { fn(chunk.begin, chunk.end); });
}

MeshCamera::MeshCamera(const protocol::Camera& c, const Vec3d& origin)
    : width_(c.width), height_(c.height), fx_(c.fx), fy_(c.fy), cx_(c.cx), cy_(c.cy), k1_(c.k1), k2_(c.k2), k3_(c.k3),
      r_(c.rotation) {
  for (int i = 0; i < 3; ++i) {
    t_[i] = r_[3 * i] * origin[0] + r_[3 * i + 1] * origin[1] + r_[3 * i + 2] * origin[2] + c.translation[i];
  }
  for (int i = 0; i < 3; ++i) {
    center_[i] = static_cast<float>(-(r_[i] * t_[0] + r_[3 + i] * t_[1] + r_[6 + i] * t_[2]));
  }
}

std::array<double, 3> MeshCamera::toCamera(const Vec3f& p) const {
  std::array<double, 3> out;
  for (int i = 0; i < 3; ++i) {
    out[i] = r_[3 * i] * p[0] + r_[3 * i + 1] * p[1] + r_[3 * i + 2] * p[2] + t_[i];
  }
  return out;
}

std::array<double, 2> MeshCamera::photoPixel(double x, double y) const {
  const double r2 = x * x + y * y;
  const double d = 1 + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
  return {fx_ * d * x + cx_, fy_ * d * y + cy_};
}

Vec3f MeshCamera::rayDirection(double x, double y) const {
  // R^T (x, y, 1)
  return {static_cast<float>(r_[0] * x + r_[3] * y + r_[6]), static_cast<float>(r_[1] * x + r_[4] * y + r_[7]),
          static_cast<float>(r_[2] * x + r_[5] * y + r_[8])};
}

bool MeshCamera::undistortPixel(double u, double v, double& x, double& y) const {
  const double xd = (u - cx_) / fx_, yd = (v - cy_) / fy_;
  x = xd;
  y = yd;
  for (int iteration = 0; iteration < 50; ++iteration) {
    const double r2 = x * x + y * y;
    const double d = 1 + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
    if (!(d > 0.05)) return false;
    const double nx = xd / d, ny = yd / d;
    const double change = std::abs(nx - x) + std::abs(ny - y);
    x = nx;
    y = ny;
    if (change < 1e-12) break;
  }
  const double r2 = x * x + y * y;
  const double d = 1 + r2 * (k1_ + r2 * (k2_ + r2 * k3_));
  return std::abs(x * d - xd) + std::abs(y * d - yd) < 1e-9;
}

ViewMaps renderViewMaps(const RayScene& scene, const MeshCamera& camera, int threads) {
  ViewMaps maps;
  maps.width = camera.width();
  maps.height = camera.height();
  const std::size_t w = static_cast<std::size_t>(maps.width);
  maps.depth.assign(w * static_cast<std::size_t>(maps.height), std::numeric_limits<float>::infinity());
  maps.cosine.assign(maps.depth.size(), 0.0f);
  const Vec3f origin = camera.center();
  // Rays in square blocks of 16x16 pixels (one Embree stream chunk each): neighbouring rays
  // traverse the same BVH nodes, which a long row segment does not.
  constexpr int kBlock = 16;
  const int blocks_x = (maps.width + kBlock - 1) / kBlock, blocks_y = (maps.height + kBlock - 1) / kBlock;
  parallelFor(static_cast<std::size_t>(blocks_x) * static_cast<std::size_t>(blocks_y), threads,
              [&](std::size_t b0, std::size_t b1) {
                std::vector<Ray> rays(kBlock * kBlock);
                std::vector<RayHit> hits(kBlock * kBlock);
                std::vector<std::size_t> pixel(kBlock * kBlock);
                for (std::size_t b = b0; b < b1; ++b) {
                  const int bx = static_cast<int>(b % static_cast<std::size_t>(blocks_x)) * kBlock;
                  const int by = static_cast<int>(b / static_cast<std::size_t>(blocks_x)) * kBlock;
                  std::size_t m = 0;
                  for (int row = by; row < std::min(by + kBlock, maps.height); ++row) {
                    const double y = (static_cast<double>(row) + 0.5 - camera.cy()) / camera.fy();
                    for (int col = bx; col < std::min(bx + kBlock, maps.width); ++col, ++m) {
                      const double x = (static_cast<double>(col) + 0.5 - camera.cx()) / camera.fx();
                      rays[m].origin = origin;
                      rays[m].direction = camera.rayDirection(x, y);
                      rays[m].tnear = 0.0f;
                      rays[m].tfar = std::numeric_limits<float>::infinity();
                      pixel[m] = static_cast<std::size_t>(row) * w + static_cast<std::size_t>(col);
                    }
                  }
                  scene.intersectBatch(std::span<const Ray>(rays.data(), m), std::span<RayHit>(hits.data(), m));
                  for (std::size_t r = 0; r < m; ++r) {
                    if (!hits[r].hit) continue;
                    const Vec3f& d = rays[r].direction;
                    const Vec3f& n = hits[r].geometric_normal;
                    const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                    maps.depth[pixel[r]] = hits[r].distance;  // t along a direction whose camera z is 1
                    maps.cosine[pixel[r]] = std::min(1.0f, std::abs(n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / len);
                  }
                }
              });
  maps.min_depth = std::numeric_limits<float>::infinity();
  for (float z : maps.depth) maps.min_depth = std::min(maps.min_depth, z);
  return maps;
}

namespace {

// Bilinear lookup at continuous pixel position (u, v) (pixel centres at +0.5), clamped at edges.
template <int kChannels>
inline void bilinear(const float* data, int width, int height, double u, double v, float* out) {
  const double fu = std::clamp(u - 0.5, 0.0, width - 1.0), fv = std::clamp(v - 0.5, 0.0, height - 1.0);
  const int x0 = static_cast<int>(fu), y0 = static_cast<int>(fv);
  const int x1 = std::min(x0 + 1, width - 1), y1 = std::min(y0 + 1, height - 1);
  const float ax = static_cast<float>(fu - x0), ay = static_cast<float>(fv - y0);
  const std::size_t w = static_cast<std::size_t>(width);
  const float* p00 = data + (static_cast<std::size_t>(y0) * w + static_cast<std::size_t>(x0)) * kChannels;
  const float* p10 = data + (static_cast<std::size_t>(y0) * w + static_cast<std::size_t>(x1)) * kChannels;
  const float* p01 = data + (static_cast<std::size_t>(y1) * w + static_cast<std::size_t>(x0)) * kChannels;
  const float* p11 = data + (static_cast<std::size_t>(y1) * w + static_cast<std::size_t>(x1)) * kChannels;
  for (int c = 0; c < kChannels; ++c) {
    const float top = p00[c] + ax * (p10[c] - p00[c]);
    const float bottom = p01[c] + ax * (p11[c] - p01[c]);
    out[c] = top + ay * (bottom - top);
  }
}

}  // namespace

int focusRadius(const MaskOptions& options, int width, int height) {
  return std::max(2, static_cast<int>(std::lround(options.focus_window * std::min(width, height))));
}

UndistortedPhoto undistortPhoto(const PhotoImage& photo, const MeshCamera& camera, int threads,
                                const ViewMaps* near_surface, int margin) {
  UndistortedPhoto out;
  out.width = camera.width();
  out.height = camera.height();
  const std::size_t w = static_cast<std::size_t>(out.width);
  const std::size_t n = w * static_cast<std::size_t>(out.height);
  out.rgb.assign(n * 3, 0.0f);
  out.valid.assign(n, 0);
  if (photo.hasAlpha()) out.alpha.assign(n, 0.0f);
  // With maps: only the blocks of 16x16 pixels within `margin` of a block that holds surface.
  constexpr int kBlock = 16;
  const int blocks_x = (out.width + kBlock - 1) / kBlock, blocks_y = (out.height + kBlock - 1) / kBlock;
  std::vector<std::uint8_t> needed;
  if (near_surface && near_surface->width == out.width && near_surface->height == out.height) {
    std::vector<std::uint8_t> surface(static_cast<std::size_t>(blocks_x) * static_cast<std::size_t>(blocks_y), 0);
    for (std::size_t i = 0; i < n; ++i) {
      if (std::isfinite(near_surface->depth[i])) {
        surface[(i / w / kBlock) * static_cast<std::size_t>(blocks_x) + (i % w) / kBlock] = 1;
      }
    }
    const int reach = (std::max(0, margin) + kBlock - 1) / kBlock;
    needed.assign(surface.size(), 0);
    for (int by = 0; by < blocks_y; ++by) {
      for (int bx = 0; bx < blocks_x; ++bx) {
        if (!surface[static_cast<std::size_t>(by) * static_cast<std::size_t>(blocks_x) + static_cast<std::size_t>(bx)])
          continue;
        for (int y = std::max(0, by - reach); y <= std::min(blocks_y - 1, by + reach); ++y) {
          for (int x = std::max(0, bx - reach); x <= std::min(blocks_x - 1, bx + reach); ++x) {
            needed[static_cast<std::size_t>(y) * static_cast<std::size_t>(blocks_x) + static_cast<std::size_t>(x)] = 1;
          }
        }
      }
    }
  }
  parallelFor(static_cast<std::size_t>(out.height), threads, [&](std::size_t row0, std::size_t row1) {
    for (std::size_t row = row0; row < row1; ++row) {
      const double y = (static_cast<double>(row) + 0.5 - camera.cy()) / camera.fy();
      const std::uint8_t* row_needed =
          needed.empty() ? nullptr : &needed[(row / kBlock) * static_cast<std::size_t>(blocks_x)];
      for (std::size_t col = 0; col < w; ++col) {
        if (row_needed && !row_needed[col / kBlock]) continue;
        const double x = (static_cast<double>(col) + 0.5 - camera.cx()) / camera.fx();
        const auto uv = camera.photoPixel(x, y);
        const std::size_t i = row * w + col;
        if (!(uv[0] >= 0 && uv[1] >= 0 && uv[0] <= photo.width && uv[1] <= photo.height)) continue;
        out.valid[i] = 1;
        bilinear<3>(photo.rgb.data(), photo.width, photo.height, uv[0], uv[1], &out.rgb[i * 3]);
        if (photo.hasAlpha()) bilinear<1>(photo.alpha.data(), photo.width, photo.height, uv[0], uv[1], &out.alpha[i]);
      }
    }
  });
  return out;
}

std::vector<float> borderMask(const ViewMaps& maps, const UndistortedPhoto& photo, const MaskOptions& options,
                              int threads) {
  const int w = maps.width, h = maps.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  auto idx = [w](int x, int y) {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
  };
  const float step = static_cast<float>(options.discontinuity);
  auto surface = [&](std::size_t i) { return std::isfinite(maps.depth[i]) && photo.valid[i]; };
  auto jump = [&](std::size_t a, std::size_t b) {
    if (!surface(b)) return true;
    const float za = maps.depth[a], zb = maps.depth[b];
    return std::abs(za - zb) > step * std::min(za, zb);
  };
  // Exact Euclidean distance to the nearest seed (Felzenszwalb & Huttenlocher 2012): a 1D
  // distance down each column (swept row by row over blocks of columns, cache-friendly), then
  // the lower envelope of parabolas along each row; both passes run on every thread.
  // Seeds: no surface, no photo data, or a depth step to a 4-neighbour (a silhouette).
  const float kFar = static_cast<float>(w + h + 2);  // farther than any pixel can be
  std::vector<float> column_distance(n);
  parallelFor(static_cast<std::size_t>(h), threads, [&](std::size_t y0, std::size_t y1) {
    for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
      float* g = &column_distance[idx(0, y)];
      for (int x = 0; x < w; ++x) {
        const std::size_t i = idx(x, y);
        bool seed = !surface(i);
        if (!seed && x > 0) seed = jump(i, idx(x - 1, y));
        if (!seed && x + 1 < w) seed = jump(i, idx(x + 1, y));
        if (!seed && y > 0) seed = jump(i, idx(x, y - 1));
        if (!seed && y + 1 < h) seed = jump(i, idx(x, y + 1));
        g[x] = seed ? 0.0f : kFar;
      }
    }
  });
  parallelFor(static_cast<std::size_t>(w), threads, [&](std::size_t x0, std::size_t x1) {
    for (int y = 1; y < h; ++y) {
      float* g = &column_distance[idx(0, y)];
      const float* above = &column_distance[idx(0, y - 1)];
      for (std::size_t x = x0; x < x1; ++x) g[x] = std::min(g[x], above[x] + 1);
    }
    for (int y = h - 2; y >= 0; --y) {
      float* g = &column_distance[idx(0, y)];
      const float* below = &column_distance[idx(0, y + 1)];
      for (std::size_t x = x0; x < x1; ++x) g[x] = std::min(g[x], below[x] + 1);
    }
  });
  const float ramp = static_cast<float>(std::max(1.0, options.border_ramp * std::min(w, h)));
  std::vector<float> mask(n);
  parallelFor(static_cast<std::size_t>(h), threads, [&](std::size_t y0, std::size_t y1) {
    std::vector<double> f(static_cast<std::size_t>(w)), z(static_cast<std::size_t>(w) + 1);
    std::vector<int> v(static_cast<std::size_t>(w));
    for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
      const float* g = &column_distance[idx(0, y)];
      for (int x = 0; x < w; ++x) f[static_cast<std::size_t>(x)] = static_cast<double>(g[x]) * g[x];
      // Lower envelope of the parabolas x' -> f(x') + (x - x')^2.
      int k = 0;
      v[0] = 0;
      z[0] = -std::numeric_limits<double>::infinity();
      z[1] = std::numeric_limits<double>::infinity();
      for (int q = 1; q < w; ++q) {
        const double fq = f[static_cast<std::size_t>(q)] + double(q) * q;
        double sq = 0;
        for (;;) {
          const int p = v[static_cast<std::size_t>(k)];
          sq = (fq - (f[static_cast<std::size_t>(p)] + double(p) * p)) / (2.0 * (q - p));
          if (k > 0 && sq <= z[static_cast<std::size_t>(k)]) {
            --k;
            continue;
          }
          break;
        }
        ++k;
        v[static_cast<std::size_t>(k)] = q;
        z[static_cast<std::size_t>(k)] = sq;
        z[static_cast<std::size_t>(k) + 1] = std::numeric_limits<double>::infinity();
      }
      k = 0;
      for (int x = 0; x < w; ++x) {
        while (z[static_cast<std::size_t>(k) + 1] < x) ++k;
        const int p = v[static_cast<std::size_t>(k)];
        const double d2 = double(x - p) * (x - p) + f[static_cast<std::size_t>(p)];
        // Distance to the image edge, exact: pixel centres lie 0.5 inside it.
        const float edge = std::min({x + 0.5f, y + 0.5f, w - x - 0.5f, h - y - 0.5f});
        const float d = std::min(static_cast<float>(std::sqrt(d2)), edge);
        mask[idx(x, y)] =
            static_cast<float>(kMinimumMask) + static_cast<float>(1 - kMinimumMask) * std::min(1.0f, d / ramp);
      }
    }
  });
  return mask;
}

std::vector<float> focusMask(const UndistortedPhoto& photo, const MaskOptions& options, int threads) {
  const int w = photo.width, h = photo.height;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  auto idx = [w](int x, int y) {
    return static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
  };
  // Perceptual (sRGB-encoded) luminance, as a camera's autofocus sees it; a 4096-entry table
  // with linear interpolation instead of pow() per pixel (error < 1e-4).
  static const std::vector<float> kEncode = [] {
    std::vector<float> t(4097);
    for (std::size_t k = 0; k < t.size(); ++k) t[k] = linearToSrgb(static_cast<float>(k) / 4096.0f);
    return t;
  }();
  std::vector<float> luma(n);
  parallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const float y = std::clamp(
          0.2126f * photo.rgb[i * 3] + 0.7152f * photo.rgb[i * 3 + 1] + 0.0722f * photo.rgb[i * 3 + 2], 0.0f, 1.0f);
      const float f = y * 4096.0f;
      const auto k = std::min<std::size_t>(static_cast<std::size_t>(f), 4095);
      luma[i] = kEncode[k] + (f - static_cast<float>(k)) * (kEncode[k + 1] - kEncode[k]);
    }
  });
  // Box sum of the squared 4-neighbour Laplacian (edges clamped) over the window, separable:
  // running sums along each row, then down each column, in double.
  const int r = focusRadius(options, w, h);
  std::vector<double> across(n);
  parallelFor(static_cast<std::size_t>(h), threads, [&](std::size_t y0, std::size_t y1) {
    std::vector<double> energy(static_cast<std::size_t>(w));
    for (int y = static_cast<int>(y0); y < static_cast<int>(y1); ++y) {
      for (int x = 0; x < w; ++x) {
        const float c = luma[idx(x, y)];
        const float lap = luma[idx(std::max(x - 1, 0), y)] + luma[idx(std::min(x + 1, w - 1), y)] +
                          luma[idx(x, std::max(y - 1, 0))] + luma[idx(x, std::min(y + 1, h - 1))] - 4 * c;
        energy[static_cast<std::size_t>(x)] = static_cast<double>(lap) * lap;
      }
      double sum = 0;
      int lo = 0, hi = 0;  // sum over energy[lo, hi)
      for (int x = 0; x < w; ++x) {
        const int want_lo = std::max(0, x - r), want_hi = std::min(w, x + r + 1);
        while (hi < want_hi) sum += energy[static_cast<std::size_t>(hi++)];
        while (lo < want_lo) sum -= energy[static_cast<std::size_t>(lo++)];
        across[idx(x, y)] = sum;
      }
    }
  });
  std::vector<float> mask(n);
  parallelFor(static_cast<std::size_t>(w), threads, [&](std::size_t x0, std::size_t x1) {
    const std::size_t cols = x1 - x0;
    std::vector<double> sum(cols, 0.0);
    int lo = 0, hi = 0;  // rows [lo, hi) summed
    for (int y = 0; y < h; ++y) {
      const int want_lo = std::max(0, y - r), want_hi = std::min(h, y + r + 1);
      for (; hi < want_hi; ++hi) {
        const double* row = &across[idx(static_cast<int>(x0), hi)];
        for (std::size_t c = 0; c < cols; ++c) sum[c] += row[c];
      }
      for (; lo < want_lo; ++lo) {
        const double* row = &across[idx(static_cast<int>(x0), lo)];
        for (std::size_t c = 0; c < cols; ++c) sum[c] -= row[c];
      }
      for (std::size_t c = 0; c < cols; ++c) {
        const int x = static_cast<int>(x0 + c);
        const int wx = std::min(w, x + r + 1) - std::max(0, x - r);
        const double energy = std::max(0.0, sum[c]) / (static_cast<double>(wx) * (want_hi - want_lo));
        const double focus = energy / (energy + options.focus_reference);
        mask[idx(x, y)] = static_cast<float>(std::max(kMinimumMask, focus));
      }
    }
  });
  return mask;
}

std::vector<float> stencilMask(const UndistortedPhoto& photo, const MaskOptions& options, int threads) {
  const std::size_t n = static_cast<std::size_t>(photo.width) * static_cast<std::size_t>(photo.height);
  std::vector<float> mask(n, 1.0f);
  // The marker's sRGB8 range (±2 codes) as linear bounds, midway to the next code outside it.
  std::array<float, 3> lo{}, hi{};
  for (std::size_t c = 0; c < 3; ++c) {
    const int m = options.stencil_marker[c];
    lo[c] = m - 2 <= 0 ? -1.0f : srgbToLinear((m - 2.5f) / 255.0f);
    hi[c] = m + 2 >= 255 ? 2.0f : srgbToLinear((m + 2.5f) / 255.0f);
  }
  parallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      if (!photo.alpha.empty()) mask[i] = photo.alpha[i];
      const float* p = &photo.rgb[i * 3];
      if (p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1] && p[2] >= lo[2] && p[2] <= hi[2])
        mask[i] = 0.0f;
    }
  });
  return mask;
}

std::vector<double> computeWeightMap(const ViewMaps& maps, const UndistortedPhoto& photo, double z_near,
                                     const MaskOptions& options, int threads) {
  using protocol::ColorMask;
  auto uses = [&](ColorMask m) {
    return std::find(options.masks.begin(), options.masks.end(), m) != options.masks.end();
  };
  std::vector<float> border, focus, stencil;
  if (uses(ColorMask::kBorder)) border = borderMask(maps, photo, options, threads);
  if (uses(ColorMask::kFocus)) focus = focusMask(photo, options, threads);
  if (uses(ColorMask::kStencil)) stencil = stencilMask(photo, options, threads);
  const bool angle = uses(ColorMask::kAngle), depth = uses(ColorMask::kDepth);
  std::vector<double> weights(maps.depth.size(), 0.0);
  parallelFor(weights.size(), threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const float z = maps.depth[i];
      if (!std::isfinite(z) || !photo.valid[i]) continue;
      double w = 1.0;
      if (angle) w *= maps.cosine[i];
      if (depth) w *= std::min(1.0, (z_near / z) * (z_near / z));
      if (!border.empty()) w *= border[i];
      if (!stencil.empty()) w *= stencil[i];
      if (!focus.empty()) w *= focus[i];
      weights[i] = std::clamp(w, 0.0, 1.0);
    }
  });
  return weights;
}

}  // namespace patina::bake::color
