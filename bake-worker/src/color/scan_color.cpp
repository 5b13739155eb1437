#include "color/scan_color.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <unordered_map>

#include "parallel_for.h"

namespace patina::bake::color {
namespace {

// Samples per triangle side: one per texel along the longest UV edge, at most this many (a
// triangle spanning a whole 8k atlas is sampled 512 x 512 = 262,144 times, not 67 million).
constexpr int kMaxSamplesPerSide = 512;
// At least this many, so the inner third of every corner holds samples (about 4 at 6).
constexpr int kMinSamplesPerSide = 6;
// A vertex's footprint: where its barycentric coordinate exceeds this (the inner third of its
// one-ring), weighted by how far it does (a tent peaking at the vertex).
constexpr double kInner = 2.0 / 3.0;
// ΔE histogram for the 95th percentile: bins of 0.05 up to 100.
constexpr int kHistogramBins = 2000;
constexpr double kBinWidth = 0.05;

int wrap(int i, int n) {
  const int m = i % n;
  return m < 0 ? m + n : m;
}

// The regular barycentric grid of a triangle: n^2 equal-area sub-triangles, each sampled at its
// centroid. Calls visit(b0, b1, b2) with the barycentric coordinates of every sample.
template <typename Visit>
void forEachSample(int n, Visit&& visit) {
  const double inv = 1.0 / n;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; i + j < n; ++j) {
      const double a = (i + 1.0 / 3.0) * inv, b = (j + 1.0 / 3.0) * inv;
      visit(1.0 - a - b, a, b);
      if (i + j <= n - 2) {
        const double c = (i + 2.0 / 3.0) * inv, d = (j + 2.0 / 3.0) * inv;
        visit(1.0 - c - d, c, d);
      }
    }
  }
}

double area3d(const Mesh& mesh, const Triangle& t) {
  const Vec3f& a = mesh.positions[t[0]];
  const Vec3f& b = mesh.positions[t[1]];
  const Vec3f& c = mesh.positions[t[2]];
  const double ux = double(b[0]) - a[0], uy = double(b[1]) - a[1], uz = double(b[2]) - a[2];
  const double vx = double(c[0]) - a[0], vy = double(c[1]) - a[1], vz = double(c[2]) - a[2];
  const double x = uy * vz - uz * vy, y = uz * vx - ux * vz, z = ux * vy - uy * vx;
  return 0.5 * std::sqrt(x * x + y * y + z * z);
}

// Samples per side for a triangle of `image` with these UVs.
int samplesPerSide(const PhotoImage& image, const std::array<std::array<float, 2>, 3>& uv) {
  double longest = 0;
  for (int k = 0; k < 3; ++k) {
    const auto& p = uv[static_cast<std::size_t>(k)];
    const auto& q = uv[static_cast<std::size_t>((k + 1) % 3)];
    const double du = double(p[0] - q[0]) * image.width, dv = double(p[1] - q[1]) * image.height;
    longest = std::max(longest, std::sqrt(du * du + dv * dv));
  }
  if (!std::isfinite(longest)) return kMinSamplesPerSide;
  return std::clamp(static_cast<int>(std::ceil(longest)), kMinSamplesPerSide, kMaxSamplesPerSide);
}

// What colours a material's triangles: the texture times the factor, or the factor alone.
struct Source {
  const PhotoImage* image = nullptr;
  Rgb factor{1, 1, 1};
  bool active = false;
  Rgb sample(float u, float v) const {
    if (image == nullptr) return factor;
    Rgb c = sampleTexture(*image, u, v);
    for (int k = 0; k < 3; ++k) c[std::size_t(k)] *= factor[std::size_t(k)];
    return c;
  }
};

}  // namespace

Rgb sampleTexture(const PhotoImage& image, float u, float v) {
  // Pixel centres at half-integers; the top row of the image is v = 1.
  const double x = double(u) * image.width - 0.5;
  const double y = (1.0 - double(v)) * image.height - 0.5;
  const double fx0 = std::floor(x), fy0 = std::floor(y);
  if (!std::isfinite(fx0) || !std::isfinite(fy0) || std::fabs(fx0) > 1e9 || std::fabs(fy0) > 1e9) {
    return {image.rgb[0], image.rgb[1], image.rgb[2]};
  }
  const double fx = x - fx0, fy = y - fy0;
  const int x0 = wrap(static_cast<int>(fx0), image.width), x1 = wrap(static_cast<int>(fx0) + 1, image.width);
  const int y0 = wrap(static_cast<int>(fy0), image.height), y1 = wrap(static_cast<int>(fy0) + 1, image.height);
  auto px = [&](int xx, int yy) {
    return &image.rgb[(static_cast<std::size_t>(yy) * static_cast<std::size_t>(image.width) +
                       static_cast<std::size_t>(xx)) *
                      3];
  };
  const float* a = px(x0, y0);
  const float* b = px(x1, y0);
  const float* c = px(x0, y1);
  const float* d = px(x1, y1);
  Rgb out{};
  for (int k = 0; k < 3; ++k) {
    const double top = a[k] + (b[k] - a[k]) * fx;
    const double bottom = c[k] + (d[k] - c[k]) * fx;
    out[static_cast<std::size_t>(k)] = static_cast<float>(top + (bottom - top) * fy);
  }
  return out;
}

nlohmann::json ScanColors::toJson() const {
  nlohmann::json list = nlohmann::json::array();
  for (const TextureLoss& t : textures) {
    list.push_back({{"file", t.texture},
                    {"width", t.width},
                    {"height", t.height},
                    {"triangles", t.triangles},
                    {"deltaE", {{"mean", t.mean_delta_e}, {"p95", t.p95_delta_e}, {"max", t.max_delta_e}}}});
  }
  return {{"source", textures.empty() ? "material" : "texture"},
          {"texturedVertices", textured_vertices},
          {"untexturedVertices", untextured_vertices},
          {"seconds", seconds},
          {"textures", list}};
}

ScanColors colorsFromTextures(const Mesh& mesh, const ScanTexturing& texturing,
                              const std::vector<const PhotoImage*>& images,
                              const std::vector<std::string>& texture_names, int threads) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t nt = mesh.triangles.size();
  const std::size_t nv = mesh.positions.size();
  // The image and texture (report) index of each triangle, or none.
  std::map<std::string, std::size_t> texture_index;
  std::vector<std::size_t> material_texture(images.size(), SIZE_MAX);
  ScanColors out;
  for (std::size_t m = 0; m < images.size(); ++m) {
    if (images[m] == nullptr) continue;
    auto [it, added] = texture_index.emplace(texture_names.at(m), out.textures.size());
    if (added) out.textures.push_back({texture_names[m], images[m]->width, images[m]->height, 0, 0, 0, 0});
    material_texture[m] = it->second;
  }
  // What colours each material: its image times its factor (MTL Kd), or the factor alone.
  std::vector<Source> sources(images.size());
  for (std::size_t m = 0; m < images.size(); ++m) {
    Source& src = sources[m];
    src.image = images[m];
    if (m < texturing.materials.size() && texturing.materials[m].has_factor) {
      const auto& f = texturing.materials[m].factor;
      src.factor = {f[0], f[1], f[2]};
      src.active = true;
    }
    if (src.image != nullptr) src.active = true;
  }
  auto sourceOf = [&](std::size_t t) -> const Source* {
    if (t >= texturing.triangle_material.size()) return nullptr;
    const std::uint32_t m = texturing.triangle_material[t];
    if (m == kNoMaterial || m >= sources.size() || !sources[m].active) return nullptr;
    if (sources[m].image == nullptr) return &sources[m];  // a flat colour needs no UVs
    if (texturing.corner_uv.empty()) return nullptr;
    const auto& c = texturing.corner_uv[t];
    if (c[0] == kNoUv || c[1] == kNoUv || c[2] == kNoUv) return nullptr;
    return &sources[m];
  };
  auto imageOf = [&](std::size_t t) -> const PhotoImage* {
    const Source* src = sourceOf(t);
    return src != nullptr ? src->image : nullptr;
  };
  auto uvsOf = [&](std::size_t t) {
    if (imageOf(t) == nullptr) return std::array<std::array<float, 2>, 3>{};
    const auto& c = texturing.corner_uv[t];
    return std::array<std::array<float, 2>, 3>{texturing.uvs[c[0]], texturing.uvs[c[1]], texturing.uvs[c[2]]};
  };

  // Pass 1: each corner's hat-weighted texture sum (linear RGB) and weight, per triangle, so the
  // triangles run in parallel without sharing a vertex accumulator.
  std::vector<std::array<float, 4>> corner_sum(nt * 3, {0, 0, 0, 0});
  std::vector<Rgb> corner_point(nt * 3, {0, 0, 0});  // the texture at the corner's own UV
  ParallelOptions parallel;
  parallel.threads = threads;
  parallel.grain = 256;
  parallelFor(nt, parallel, [&](const ParallelChunk& chunk) {
    for (std::size_t t = chunk.begin; t < chunk.end; ++t) {
      const Source* src = sourceOf(t);
      if (src == nullptr) continue;
      const auto uv = uvsOf(t);
      for (int k = 0; k < 3; ++k) {
        corner_point[t * 3 + std::size_t(k)] = src->sample(uv[std::size_t(k)][0], uv[std::size_t(k)][1]);
      }
      const int n = src->image != nullptr ? samplesPerSide(*src->image, uv) : kMinSamplesPerSide;
      const double weight = area3d(mesh, mesh.triangles[t]) / (double(n) * n);
      std::array<double, 12> acc{};
      forEachSample(n, [&](double b0, double b1, double b2) {
        const float u = static_cast<float>(b0 * uv[0][0] + b1 * uv[1][0] + b2 * uv[2][0]);
        const float v = static_cast<float>(b0 * uv[0][1] + b1 * uv[1][1] + b2 * uv[2][1]);
        const Rgb c = src->sample(u, v);
        double b[3] = {b0, b1, b2};
        for (double& x : b) x = std::max(0.0, x - kInner);  // the tent over the inner third
        for (int k = 0; k < 3; ++k) {
          for (int ch = 0; ch < 3; ++ch) acc[std::size_t(k * 4 + ch)] += b[k] * c[std::size_t(ch)];
          acc[std::size_t(k * 4 + 3)] += b[k];
        }
      });
      for (int k = 0; k < 3; ++k) {
        for (int ch = 0; ch < 4; ++ch) {
          corner_sum[t * 3 + std::size_t(k)][std::size_t(ch)] =
              static_cast<float>(acc[std::size_t(k * 4 + ch)] * weight);
        }
      }
    }
  });

  // Gather per vertex: every wedge of a vertex adds its footprint (seams average).
  std::vector<std::array<double, 4>> sum(nv, {0, 0, 0, 0});
  std::vector<std::array<double, 4>> point(nv, {0, 0, 0, 0});  // fallback for zero-area footprints
  for (std::size_t t = 0; t < nt; ++t) {
    if (sourceOf(t) == nullptr) continue;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.triangles[t][std::size_t(k)];
      for (int ch = 0; ch < 4; ++ch) sum[v][std::size_t(ch)] += corner_sum[t * 3 + std::size_t(k)][std::size_t(ch)];
      for (int ch = 0; ch < 3; ++ch) point[v][std::size_t(ch)] += corner_point[t * 3 + std::size_t(k)][std::size_t(ch)];
      point[v][3] += 1;
    }
  }
  corner_sum = {};
  corner_point = {};
  out.colors.resize(nv);
  for (std::size_t v = 0; v < nv; ++v) {
    const std::array<double, 4>& s = sum[v][3] > 0 ? sum[v] : point[v];
    if (s[3] > 0) {
      ++out.textured_vertices;
      out.colors[v] = {linearToSrgb8(static_cast<float>(s[0] / s[3])), linearToSrgb8(static_cast<float>(s[1] / s[3])),
                       linearToSrgb8(static_cast<float>(s[2] / s[3])), 255};
    } else {
      ++out.untextured_vertices;
      out.colors[v] = mesh.hasColors() ? mesh.colors[v] : Rgba8{128, 128, 128, 255};
    }
  }
  sum = {};
  point = {};

  // Pass 2: the loss, per texture: texture vs the vertex colours re-interpolated.
  const std::size_t ntex = out.textures.size();
  if (ntex > 0) {
    const std::size_t workers = parallelWorkers(nt, parallel);
    struct Acc {
      std::vector<double> weight, sum, max;
      std::vector<std::uint64_t> triangles;
      std::vector<double> histogram;  // ntex * kHistogramBins
    };
    std::vector<Acc> accs(workers);
    for (Acc& a : accs) {
      a.weight.assign(ntex, 0);
      a.sum.assign(ntex, 0);
      a.max.assign(ntex, 0);
      a.triangles.assign(ntex, 0);
      a.histogram.assign(ntex * kHistogramBins, 0);
    }
    parallelFor(nt, parallel, [&](const ParallelChunk& chunk) {
      Acc& a = accs[chunk.worker];
      for (std::size_t t = chunk.begin; t < chunk.end; ++t) {
        const PhotoImage* image = imageOf(t);
        if (image == nullptr) continue;  // the loss is the textures'; a flat colour loses nothing
        const Source& src = sources[texturing.triangle_material[t]];
        const std::size_t tex = material_texture[texturing.triangle_material[t]];
        const auto uv = uvsOf(t);
        const Triangle& tri = mesh.triangles[t];
        const int n = samplesPerSide(*image, uv);
        const double weight = area3d(mesh, tri) / (double(n) * n);
        ++a.triangles[tex];
        if (weight <= 0) continue;
        forEachSample(n, [&](double b0, double b1, double b2) {
          const float u = static_cast<float>(b0 * uv[0][0] + b1 * uv[1][0] + b2 * uv[2][0]);
          const float v = static_cast<float>(b0 * uv[0][1] + b1 * uv[1][1] + b2 * uv[2][1]);
          const Rgb texel = src.sample(u, v);
          Rgb drawn{};
          for (int ch = 0; ch < 3; ++ch) {
            const double s = b0 * out.colors[tri[0]][std::size_t(ch)] + b1 * out.colors[tri[1]][std::size_t(ch)] +
                             b2 * out.colors[tri[2]][std::size_t(ch)];
            drawn[std::size_t(ch)] = srgbToLinear(static_cast<float>(s / 255.0));
          }
          const double de = deltaE76(texel, drawn);
          a.weight[tex] += weight;
          a.sum[tex] += weight * de;
          a.max[tex] = std::max(a.max[tex], de);
          const int bin = std::min(kHistogramBins - 1, static_cast<int>(de / kBinWidth));
          a.histogram[tex * kHistogramBins + std::size_t(bin)] += weight;
        });
      }
    });
    for (std::size_t tex = 0; tex < ntex; ++tex) {
      double weight = 0, total = 0, worst = 0;
      std::uint64_t triangles = 0;
      std::vector<double> histogram(kHistogramBins, 0);
      for (const Acc& a : accs) {
        weight += a.weight[tex];
        total += a.sum[tex];
        worst = std::max(worst, a.max[tex]);
        triangles += a.triangles[tex];
        for (int b = 0; b < kHistogramBins; ++b)
          histogram[std::size_t(b)] += a.histogram[tex * kHistogramBins + std::size_t(b)];
      }
      TextureLoss& loss = out.textures[tex];
      loss.triangles = triangles;
      loss.mean_delta_e = weight > 0 ? total / weight : 0;
      loss.max_delta_e = worst;
      double seen = 0;
      for (int b = 0; b < kHistogramBins; ++b) {
        seen += histogram[std::size_t(b)];
        if (seen >= 0.95 * weight) {
          loss.p95_delta_e = (b + 1) * kBinWidth;
          break;
        }
      }
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace patina::bake::color
