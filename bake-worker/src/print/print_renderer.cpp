// Technical prints: see print_renderer.h.
#include "print/print_renderer.h"

#include <emmintrin.h>  // SSE2, part of x86-64: the one-sample grey path, 4 lanes at a time
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <future>
#include <limits>
#include <memory>
#include <numbers>
#include <vector>

#include "parallel_for.h"
#include "print/ortho_scene.h"
#include "print/section_profile.h"
#include "print/srgb_byte.h"
#include "process_cpu.h"
#include "raycast/ray_scene.h"

namespace patina::bake {

using protocol::PrintRequest;
using protocol::PrintStyle;
using protocol::Status;
using protocol::StatusOr;
namespace fs = std::filesystem;
using nlohmann::json;

std::string sectionSvgName(std::size_t plane) { return "section-" + std::to_string(plane) + ".svg"; }

namespace {

using V3 = std::array<double, 3>;
using Clock = std::chrono::steady_clock;

constexpr std::array<float, 3> kBackgroundRgb = {1.0f, 1.0f, 1.0f};  // linear; paper white
constexpr std::array<float, 3> kCutTintRgb = {0.42f, 0.52f, 0.66f};  // linear; a light blue-grey
constexpr std::array<float, 3> kOutlineRgb = {0.01f, 0.01f, 0.012f};
constexpr std::array<float, 3> kNoColourRgb = {0.5f, 0.5f, 0.5f};  // colour "no data"
constexpr float kAmbientLambert = 0.08f;
// Grey styles (ao, lambert) shade a surface of this albedo, so a fully open face is not the paper.
constexpr float kGreyAlbedo = 0.8f;
constexpr double kRakingElevationDeg = 25.0;  // the lambert light's angle above a face-on surface
constexpr double kExtentMargin = 1.02;        // default window: the silhouette + 2 %

double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
json vec(const V3& v) { return json::array({v[0], v[1], v[2]}); }

float srgbToLinear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

// splitmix64: the deterministic jitter of stratified samples.
double hashUnit(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  std::uint64_t z = a * 0x9E3779B97F4A7C15ULL ^ (b + 0x632BE59BD9B4E019ULL) * 0xBF58476D1CE4E5B9ULL ^ c;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return double(z >> 11) * (1.0 / 9007199254740992.0);
}

// The view: an orthonormal frame, the window and the ray span.
struct Frame {
  V3 center{}, direction{}, up{}, right{};
  double pixel = 0;                       // model units
  std::uint64_t width = 0, height = 0;    // pixels
  double window_w = 0, window_h = 0;      // model units (width x pixel, height x pixel)
  double t_start = 0, t_end = 0;          // rays start t_start before the centre plane, end t_end after it
  double height_min = 0, height_max = 0;  // of the bounds, toward the viewer (depth style)
};

std::array<V3, 8> boundCorners(const PrintSurface& s) {
  std::array<V3, 8> corners{};
  for (std::size_t i = 0; i < 8; ++i) {
    corners[i] = {(i & 1) != 0 ? s.hi[0] : s.lo[0], (i & 2) != 0 ? s.hi[1] : s.lo[1], (i & 4) != 0 ? s.hi[2] : s.lo[2]};
  }
  return corners;
}

StatusOr<Frame> makeFrame(const PrintSurface& surface, const PrintRequest& request, double mm_per_unit) {
  Frame f;
  f.direction = request.direction;
  f.up = request.up;
  f.right = cross(f.direction, f.up);
  const V3 box_centre = {0.5 * (surface.lo[0] + surface.hi[0]), 0.5 * (surface.lo[1] + surface.hi[1]),
                         0.5 * (surface.lo[2] + surface.hi[2])};
  // The silhouette: the vertices' extent across the view.
  double r0 = std::numeric_limits<double>::infinity(), r1 = -r0, u0 = r0, u1 = -r0;
  if (!request.center || !request.extent) {
    for (const Vec3f& p : surface.positions) {
      const V3 q = {p[0], p[1], p[2]};
      const double x = dot(q, f.right), y = dot(q, f.up);
      r0 = std::min(r0, x);
      r1 = std::max(r1, x);
      u0 = std::min(u0, y);
      u1 = std::max(u1, y);
    }
  }
  if (request.center) {
    f.center = *request.center;
  } else {
    // Centred on the silhouette across the view, on the bounds' centre along it.
    const double along = dot(box_centre, f.direction), x = 0.5 * (r0 + r1), y = 0.5 * (u0 + u1);
    for (std::size_t k = 0; k < 3; ++k) f.center[k] = along * f.direction[k] + x * f.right[k] + y * f.up[k];
  }
  std::array<double, 2> window{};
  if (request.extent) {
    window = *request.extent;
  } else {
    const double cx = dot(f.center, f.right), cy = dot(f.center, f.up);
    window = {2.0 * std::max(std::fabs(r1 - cx), std::fabs(cx - r0)) * kExtentMargin,
              2.0 * std::max(std::fabs(u1 - cy), std::fabs(cy - u0)) * kExtentMargin};
    if (!(window[0] > 0) || !(window[1] > 0)) {
      return protocol::invalidArgument("print.extent: the model's silhouette has no area in this view; give an extent");
    }
  }
  PATINA_ASSIGN_OR_RETURN(protocol::PrintImageSize size, request.imageSize(window, mm_per_unit));
  f.pixel = size.pixel;
  f.width = size.width;
  f.height = size.height;
  f.window_w = double(f.width) * f.pixel;
  f.window_h = double(f.height) * f.pixel;
  // Along the view: from before the nearest corner of the bounds to past the farthest.
  double near = std::numeric_limits<double>::infinity(), far = -near;
  for (const V3& corner : boundCorners(surface)) {
    const double t = dot(sub(corner, f.center), f.direction);
    near = std::min(near, t);
    far = std::max(far, t);
  }
  const double diagonal = std::sqrt(dot(sub(surface.hi, surface.lo), sub(surface.hi, surface.lo)));
  const double margin = 0.01 * diagonal + 1e-6;
  f.t_start = -near + margin;
  f.t_end = far + margin;
  f.height_min = -far;
  f.height_max = -near;
  if (!(f.height_max > f.height_min)) f.height_max = f.height_min + 1.0;
  return f;
}

// The preview's zlib level: 3 of OpenImageIO's default 6 halves its write (0.75 -> 0.40 s for a
// 1,329 x 1,700 RGB preview of a colour print) for 10 % more bytes (docs/benchmarks.md).
constexpr int kPreviewPngLevel = 3;

// The TIFF's zip predictor by style. Horizontal differencing (OpenImageIO's default) pays where
// neighbouring pixels differ by small steps, as lambert's smooth shading of a scan, normal maps
// and heights do; an AO or colour print varies from pixel to pixel (the bake's noise, the
// photos' texture) or not at all (the paper, flat faces), and without the predictor its zip
// takes 14-25 % less CPU for -9 .. +6 % of the bytes; a relief's lambert grows by 34 % without
// it (docs/benchmarks.md, "Alternated rounds, the bands' ratio, the TIFF's predictor ...").
enum class TiffPredictor : int { kNone = 1, kHorizontal = 2 };
TiffPredictor predictorOf(PrintStyle style) {
  switch (style) {
    case PrintStyle::kAo:
    case PrintStyle::kColor:
    case PrintStyle::kColorAo: return TiffPredictor::kNone;
    case PrintStyle::kLambert:
    case PrintStyle::kNormal:
    case PrintStyle::kDepth: return TiffPredictor::kHorizontal;
  }
  return TiffPredictor::kHorizontal;
}

// One sample's outcome.
enum class SampleKind : std::uint8_t { kBackground, kSurface, kCut };

struct Shaded {
  SampleKind kind = SampleKind::kBackground;
  std::array<float, 3> rgb{0, 0, 0};  // linear (or the normal's components, or the height in [0])
};

class Shader {
 public:
  Shader(const PrintSurface& surface, const Frame& frame, PrintStyle style) : s_(surface), f_(frame), style_(style) {
    for (int i = 0; i < 256; ++i) srgb_lut_[std::size_t(i)] = srgbToLinear(float(i) / 255.0f);
    const double elevation = kRakingElevationDeg * std::numbers::pi / 180.0;
    const double c = std::cos(elevation) / std::sqrt(2.0), e = std::sin(elevation);
    for (std::size_t k = 0; k < 3; ++k) {
      light_[k] = float(-c * f_.right[k] + c * f_.up[k] - e * f_.direction[k]);  // from the upper left, raking
      right_[k] = float(f_.right[k]);
      up_[k] = float(f_.up[k]);
      direction_[k] = float(f_.direction[k]);
    }
  }

  // Writes the shade of a hit into `out` (in place: returning the struct by value made the
  // compiler reload the colour through a stalled store-to-load forward).
  [[gnu::always_inline]] void shade(std::uint32_t triangle, float u, float v, double height, Shaded& out) const {
    const Triangle& t = s_.triangles[triangle];
    const float w0 = 1.0f - u - v;
    const std::array<float, 3> w = {w0, u, v};
    out.kind = SampleKind::kSurface;
    switch (style_) {
      case PrintStyle::kAo: {
        const float ao = aoValue(triangle, u, v);
        out.rgb = {ao, ao, ao};
        break;
      }
      case PrintStyle::kColor:
      case PrintStyle::kColorAo: {
        out.rgb = colour(t, w);
        if (style_ == PrintStyle::kColorAo) {
          const float ao = interpolate(s_.ao, t, w);
          for (float& c : out.rgb) c *= ao;
        }
        break;
      }
      case PrintStyle::kLambert: {
        const float lit = lambertValue(triangle, u, v);
        out.rgb = {lit, lit, lit};
        break;
      }
      case PrintStyle::kNormal: {
        const F3 n = shadingNormal(t, w);  // view space: x right, y up, z toward the viewer
        out.rgb = {dotf(n, right_), dotf(n, up_), -dotf(n, direction_)};
        break;
      }
      case PrintStyle::kDepth: out.rgb = {float(height), 0, 0}; break;
    }
  }
  using F3 = std::array<float, 3>;
  using Corners = std::array<Vec3f, 3>;  // a triangle's three vertex normals
  // The grey of the ao and lambert styles alone (what shade writes into each channel), from the
  // triangle's corner values (aoCorners, normalCorners) and the hit's barycentrics.
  F3 aoCorners(std::uint32_t triangle) const {
    const Triangle& t = s_.triangles[triangle];
    return {s_.ao[t[0]], s_.ao[t[1]], s_.ao[t[2]]};
  }
  Corners normalCorners(std::uint32_t triangle) const { return normalCorners(s_.triangles[triangle]); }
  Corners normalCorners(const Triangle& t) const { return {s_.normals[t[0]], s_.normals[t[1]], s_.normals[t[2]]}; }
  [[gnu::always_inline]] static float aoGrey(const F3& corners, float u, float v) {
    return kGreyAlbedo * interpolate(corners, {1.0f - u - v, u, v});
  }
  [[gnu::always_inline]] float lambertGrey(const Corners& corners, float u, float v) const {
    const F3 n = shadingNormal(corners, {1.0f - u - v, u, v});
    return kGreyAlbedo * (kAmbientLambert + (1.0f - kAmbientLambert) * std::max(0.0f, dotf(n, light_)));
  }
  [[gnu::always_inline]] float aoValue(std::uint32_t triangle, float u, float v) const {
    return aoGrey(aoCorners(triangle), u, v);
  }
  // The 16 greys of a packet (ray k on triangle[k] at u[k], v[k], 16-byte aligned; a ray whose
  // geometry[k] is invalid missed: the `paper` grey), 4 rays at a time in SSE with aoGrey's /
  // lambertGrey's IEEE single operations in their order (SSE's add, mul, div and sqrt round as
  // the scalar ones do), so the same floats. The corners have a lane a ray: the same in every lane
  // for a packet whose rays all hit one triangle (`one_triangle`: loaded once), each lane its own
  // triangle's for a packet across triangles or partly on the paper. A packet where a hit's
  // interpolated normal has no length is shaded by lambertValue, ray by ray (which turns that one
  // to the viewer).
  using Lanes = std::array<__m128, 3>;  // 3 values (corners or components), 4 rays a vector
  void grey16(bool one_triangle, const std::uint32_t* triangle, const std::uint32_t* geometry, const float* u,
              const float* v, float paper, float* grey) const {
    const bool ok = style_ == PrintStyle::kAo ? grey16As<true>(one_triangle, triangle, geometry, u, v, paper, grey)
                                              : grey16As<false>(one_triangle, triangle, geometry, u, v, paper, grey);
    if (ok) return;
    for (int k = 0; k < kPacketSize; ++k) {
      grey[k] = geometry[k] == RTC_INVALID_GEOMETRY_ID ? paper : lambertValue(triangle[k], u[k], v[k]);
    }
  }
  [[gnu::always_inline]] float lambertValue(std::uint32_t triangle, float u, float v) const {
    return lambertGrey(normalCorners(triangle), u, v);
  }
  // The 16 linear colours of a packet for the color and color+ao styles (what shade writes; a
  // missed ray: `paper`), channel by channel into rgb[channel][ray] (16-byte aligned), 4 rays at
  // a time in SSE with colour()'s and shade()'s IEEE single operations in their order, each lane
  // gathering its own triangle's corners. A corner without coverage adds +0 where colour() skips
  // it: the same floats (the sums start at +0 and never become -0).
  void colour16(const std::uint32_t* triangle, const std::uint32_t* geometry, const float* u, const float* v,
                const F3& paper, std::array<std::array<float, kPacketSize>, 3>& rgb) const {
    int first_hit = 0;
    while (first_hit < kPacketSize && geometry[first_hit] == RTC_INVALID_GEOMETRY_ID) ++first_hit;
    const __m128i miss = _mm_set1_epi32(-1), zero_i = _mm_setzero_si128();
    const __m128 one = _mm_set1_ps(1.0f), zero = _mm_setzero_ps();
    for (int j = 0; j < kPacketSize; j += 4) {
      const __m128 hit = _mm_castsi128_ps(_mm_andnot_si128(
          _mm_cmpeq_epi32(_mm_load_si128(reinterpret_cast<const __m128i*>(geometry + j)), miss), miss));
      std::array<__m128, 3> out{};
      if (_mm_movemask_ps(hit) != 0) {
        // A missed lane reads the first hit's triangle (its colour is replaced by the paper's).
        std::array<const Triangle*, 4> lanes{};
        for (std::size_t i = 0; i < 4; ++i) {
          const int k = j + int(i);
          lanes[i] = &s_.triangles[triangle[geometry[k] == RTC_INVALID_GEOMETRY_ID ? first_hit : k]];
        }
        const __m128 uu = _mm_load_ps(u + j), vv = _mm_load_ps(v + j);
        const std::array<__m128, 3> w = {_mm_sub_ps(_mm_sub_ps(one, uu), vv), uu, vv};
        std::array<__m128, 3> sum = {zero, zero, zero};
        __m128 weight = zero;
        for (std::size_t k = 0; k < 3; ++k) {
          std::array<const Rgba8*, 4> c{};
          for (std::size_t i = 0; i < 4; ++i) c[i] = &s_.colors[(*lanes[i])[k]];
          const __m128i alpha = _mm_setr_epi32((*c[0])[3], (*c[1])[3], (*c[2])[3], (*c[3])[3]);
          const __m128 covered = _mm_castsi128_ps(_mm_andnot_si128(_mm_cmpeq_epi32(alpha, zero_i), miss));
          for (std::size_t ch = 0; ch < 3; ++ch) {
            const __m128 linear = _mm_setr_ps(srgb_lut_[(*c[0])[ch]], srgb_lut_[(*c[1])[ch]], srgb_lut_[(*c[2])[ch]],
                                              srgb_lut_[(*c[3])[ch]]);
            sum[ch] = _mm_add_ps(sum[ch], _mm_and_ps(covered, _mm_mul_ps(w[k], linear)));
          }
          weight = _mm_add_ps(weight, _mm_and_ps(covered, w[k]));
        }
        const __m128 has_colour = _mm_cmpgt_ps(weight, _mm_set1_ps(1e-6f));
        for (std::size_t ch = 0; ch < 3; ++ch) {
          out[ch] = _mm_or_ps(_mm_and_ps(has_colour, _mm_div_ps(sum[ch], weight)),
                              _mm_andnot_ps(has_colour, _mm_set1_ps(kNoColourRgb[ch])));
        }
        if (style_ == PrintStyle::kColorAo) {
          const auto corner_ao = [&](std::size_t k) {
            return _mm_setr_ps(s_.ao[(*lanes[0])[k]], s_.ao[(*lanes[1])[k]], s_.ao[(*lanes[2])[k]],
                               s_.ao[(*lanes[3])[k]]);
          };
          const __m128 ao = _mm_add_ps(_mm_add_ps(_mm_mul_ps(w[0], corner_ao(0)), _mm_mul_ps(w[1], corner_ao(1))),
                                       _mm_mul_ps(w[2], corner_ao(2)));
          for (__m128& c : out) c = _mm_mul_ps(c, ao);
        }
      }
      for (std::size_t ch = 0; ch < 3; ++ch) {
        const __m128 shade = _mm_or_ps(_mm_and_ps(hit, out[ch]), _mm_andnot_ps(hit, _mm_set1_ps(paper[ch])));
        _mm_store_ps(rgb[ch].data() + j, shade);
      }
    }
  }

 private:
  [[gnu::always_inline]] static float interpolate(const F3& corners, const std::array<float, 3>& w) {
    return w[0] * corners[0] + w[1] * corners[1] + w[2] * corners[2];
  }
  static float interpolate(const std::vector<float>& values, const Triangle& t, const std::array<float, 3>& w) {
    return interpolate({values[t[0]], values[t[1]], values[t[2]]}, w);
  }
  std::array<float, 3> colour(const Triangle& t, const std::array<float, 3>& w) const {
    std::array<float, 3> sum{0, 0, 0};
    float weight = 0;
    for (std::size_t k = 0; k < 3; ++k) {
      const Rgba8& c = s_.colors[t[k]];
      if (c[3] == 0) continue;  // coverage 0: no data
      for (std::size_t ch = 0; ch < 3; ++ch) sum[ch] += w[k] * srgb_lut_[c[ch]];
      weight += w[k];
    }
    if (!(weight > 1e-6f)) return kNoColourRgb;
    for (float& c : sum) c /= weight;
    return sum;
  }
  static float dotf(const F3& a, const F3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  // dotf of 4 vectors at a time (components in lanes), in dotf's order.
  static __m128 dot4(const std::array<__m128, 3>& a, const std::array<__m128, 3>& b) {
    return _mm_add_ps(_mm_add_ps(_mm_mul_ps(a[0], b[0]), _mm_mul_ps(a[1], b[1])), _mm_mul_ps(a[2], b[2]));
  }
  static std::array<__m128, 3> splat(const F3& a) { return {_mm_set1_ps(a[0]), _mm_set1_ps(a[1]), _mm_set1_ps(a[2])}; }
  template <bool kAo>
  bool grey16As(bool one_triangle, const std::uint32_t* triangle, const std::uint32_t* geometry, const float* u,
                const float* v, float paper, float* grey) const {
    // A corner value of 4 rays: lane i from triangle `lanes[i]`'s corner k.
    const auto gather = [&](const std::array<const Triangle*, 4>& lanes, std::size_t k, auto&& value) {
      return _mm_setr_ps(value((*lanes[0])[k]), value((*lanes[1])[k]), value((*lanes[2])[k]), value((*lanes[3])[k]));
    };
    const auto ao = [&](std::uint32_t vertex) { return s_.ao[vertex]; };
    std::array<Lanes, 3> corners{};  // [corner][component]; ao: corners[k][0]
    const auto load = [&](const std::array<const Triangle*, 4>& lanes) {
      for (std::size_t k = 0; k < 3; ++k) {
        if constexpr (kAo) {
          corners[k][0] = gather(lanes, k, ao);
        } else {
          for (std::size_t c = 0; c < 3; ++c) {
            corners[k][c] = gather(lanes, k, [&](std::uint32_t vertex) { return s_.normals[vertex][c]; });
          }
        }
      }
    };
    // A missed lane reads the first hit's triangle (any triangle: its grey is replaced by the
    // paper's; primID is not set on a miss).
    int first_hit = 0;
    while (first_hit < kPacketSize && geometry[first_hit] == RTC_INVALID_GEOMETRY_ID) ++first_hit;
    if (first_hit == kPacketSize) {
      std::fill_n(grey, kPacketSize, paper);
      return true;
    }
    const Triangle& first = s_.triangles[triangle[first_hit]];
    if (one_triangle) load({&first, &first, &first, &first});
    std::array<__m128, 4> out{};
    const __m128i miss = _mm_set1_epi32(-1);
    for (int j = 0; j < kPacketSize; j += 4) {
      // The lanes that hit.
      const __m128 hit = _mm_castsi128_ps(_mm_andnot_si128(
          _mm_cmpeq_epi32(_mm_load_si128(reinterpret_cast<const __m128i*>(geometry + j)), miss), miss));
      if (!one_triangle) {
        std::array<const Triangle*, 4> lanes{};
        for (int i = 0; i < 4; ++i) {
          lanes[std::size_t(i)] = geometry[j + i] == RTC_INVALID_GEOMETRY_ID ? &first : &s_.triangles[triangle[j + i]];
        }
        load(lanes);
      }
      const __m128 uu = _mm_load_ps(u + j), vv = _mm_load_ps(v + j);
      __m128 g;
      if constexpr (kAo) {
        g = aoGrey4({corners[0][0], corners[1][0], corners[2][0]}, uu, vv);
      } else {
        __m128 live;
        g = lambertGrey4(corners, uu, vv, live);
        if (_mm_movemask_ps(_mm_or_ps(live, _mm_cmpeq_ps(hit, _mm_setzero_ps()))) != 0xF) return false;
      }
      out[std::size_t(j / 4)] = _mm_or_ps(_mm_and_ps(hit, g), _mm_andnot_ps(hit, _mm_set1_ps(paper)));
    }
    for (int j = 0; j < kPacketSize; j += 4) _mm_store_ps(grey + j, out[std::size_t(j / 4)]);
    return true;
  }
  // aoGrey of 4 rays: the corners' AO (a lane a ray), the barycentrics.
  [[gnu::always_inline]] static __m128 aoGrey4(const Lanes& c, __m128 uu, __m128 vv) {
    const __m128 w0 = _mm_sub_ps(_mm_sub_ps(_mm_set1_ps(1.0f), uu), vv);
    const __m128 sum = _mm_add_ps(_mm_add_ps(_mm_mul_ps(w0, c[0]), _mm_mul_ps(uu, c[1])), _mm_mul_ps(vv, c[2]));
    return _mm_mul_ps(_mm_set1_ps(kGreyAlbedo), sum);
  }
  // lambertGrey of 4 rays; `live`: the lanes whose interpolated normal has a length.
  [[gnu::always_inline]] __m128 lambertGrey4(const std::array<Lanes, 3>& n, __m128 uu, __m128 vv, __m128& live) const {
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
    const std::array<__m128, 3> w = {_mm_sub_ps(_mm_sub_ps(one, uu), vv), uu, vv};
    std::array<__m128, 3> m = {zero, zero, zero};  // shadingNormal's n, from {0, 0, 0}
    for (std::size_t k = 0; k < 3; ++k) {
      for (std::size_t c = 0; c < 3; ++c) m[c] = _mm_add_ps(m[c], _mm_mul_ps(w[k], n[k][c]));
    }
    const __m128 length2 = dot4(m, m);
    live = _mm_cmpgt_ps(length2, zero);
    const __m128 toward = _mm_cmpgt_ps(dot4(m, splat(direction_)), zero);  // seen from behind: turn it
    const __m128 sign = _mm_or_ps(_mm_and_ps(toward, _mm_set1_ps(-1.0f)), _mm_andnot_ps(toward, one));
    const __m128 scale = _mm_div_ps(sign, _mm_sqrt_ps(length2));
    for (__m128& c : m) c = _mm_mul_ps(c, scale);
    const __m128 lit = _mm_max_ps(dot4(m, splat(light_)), zero);  // std::max(0, x): x > 0 ? x : 0
    return _mm_mul_ps(_mm_set1_ps(kGreyAlbedo),
                      _mm_add_ps(_mm_set1_ps(kAmbientLambert), _mm_mul_ps(_mm_set1_ps(1.0f - kAmbientLambert), lit)));
  }
  // The interpolated normal, turned toward the viewer (an open scan seen from behind). In float:
  // a shade is an 8-bit sRGB byte in the end, and float's 24 bits move a byte only where the
  // double result sat within ~1e-7 of a rounding threshold (docs/benchmarks.md "Print rays/s").
  [[gnu::always_inline]] F3 shadingNormal(const Triangle& t, const std::array<float, 3>& w) const {
    return shadingNormal(normalCorners(t), w);
  }
  [[gnu::always_inline]] F3 shadingNormal(const Corners& corners, const std::array<float, 3>& w) const {
    F3 n{0, 0, 0};
    for (std::size_t k = 0; k < 3; ++k) {
      for (std::size_t c = 0; c < 3; ++c) n[c] += w[k] * corners[k][c];
    }
    const float length2 = dotf(n, n);
    if (!(length2 > 0)) return {-direction_[0], -direction_[1], -direction_[2]};
    const float scale = (dotf(n, direction_) > 0 ? -1.0f : 1.0f) / std::sqrt(length2);
    for (float& c : n) c *= scale;
    return n;
  }

  const PrintSurface& s_;
  const Frame& f_;
  PrintStyle style_;
  std::array<float, 256> srgb_lut_{};
  F3 light_{}, right_{}, up_{}, direction_{};
};

// The output format of a style.
struct Layout {
  int channels = 1;
  bool sixteen = false;
};
Layout layoutOf(PrintStyle style) {
  switch (style) {
    case PrintStyle::kColor:
    case PrintStyle::kColorAo:
    case PrintStyle::kNormal: return {3, false};
    case PrintStyle::kDepth: return {1, true};
    default: return {1, false};
  }
}

// A plane in the surface frame, removing where dot(x - point, normal) > 0.
struct Clip {
  V3 point, normal;
  double along = 0;  // dot(view direction, normal)
};

// The scale bar: a nice length (1, 2 or 5 x 10^k model units) near a fifth of the width, bottom
// left, alternating dark and light fifths, with its rectangle in pixels.
struct ScaleBar {
  bool enabled = false;
  double length = 0;  // model units
  std::int64_t x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  bool dark(std::int64_t x, std::int64_t y) const {
    if (x < x0 || x >= x1 || y < y0 || y >= y1) return false;
    if (x == x0 || x == x1 - 1 || y == y0 || y == y1 - 1) return true;  // frame
    const std::int64_t segment = (x - x0) * 5 / std::max<std::int64_t>(1, x1 - x0);
    return segment % 2 == 0;
  }
  bool inside(std::int64_t x, std::int64_t y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
};

ScaleBar makeScaleBar(const Frame& f, bool enabled) {
  ScaleBar bar;
  if (!enabled) return bar;
  const double target = f.window_w / 5.0;
  const double decade = std::pow(10.0, std::floor(std::log10(target)));
  double length = decade;
  for (double m : {2.0, 5.0}) {
    if (m * decade <= target) length = m * decade;
  }
  const auto pixels = std::int64_t(std::lround(length / f.pixel));
  if (pixels < 5) return bar;
  const auto margin = std::int64_t(std::max<double>(2.0, 0.03 * double(std::min(f.width, f.height))));
  const auto thickness = std::int64_t(std::max<double>(3.0, 0.012 * double(std::min(f.width, f.height))));
  bar.enabled = true;
  bar.length = length;
  bar.x0 = margin;
  bar.x1 = margin + pixels;
  bar.y1 = std::int64_t(f.height) - margin;
  bar.y0 = bar.y1 - thickness;
  if (bar.x1 > std::int64_t(f.width) || bar.y0 < 0) bar.enabled = false;
  return bar;
}

// Removes a folder tree when it goes out of scope, unless released.
class FolderGuard {
 public:
  explicit FolderGuard(fs::path dir) : dir_(std::move(dir)) {}
  ~FolderGuard() {
    if (dir_.empty()) return;
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  FolderGuard(const FolderGuard&) = delete;
  FolderGuard& operator=(const FolderGuard&) = delete;
  void release() { dir_.clear(); }

 private:
  fs::path dir_;
};

Status writeText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
  out.flush();
  if (!out) return protocol::ioError("cannot write " + file.string());
  return Status::ok();
}

}  // namespace

StatusOr<PrintResult> renderPrint(const PrintSurface& surface, const PrintRequest& request, const fs::path& out,
                                  const PrintOptions& options, const json& model_description) {
  const auto started = Clock::now();
  for (const std::string& attribute : protocol::printStyleAttributes(request.style)) {
    if (!surface.hasAttribute(attribute)) {
      std::string message = "print.style: ";
      message.append(protocol::printStyleName(request.style))
          .append(" needs the model's ")
          .append(attribute)
          .append(" attribute, which this version does not have");
      return protocol::failedPrecondition(message);
    }
  }
  const std::optional<double> mm_per_unit = protocol::millimetresPerUnit(surface.units);
  if (!mm_per_unit) return protocol::unsupported("print: the model's units '" + surface.units + "' are not known");
  PATINA_ASSIGN_OR_RETURN(Frame frame, makeFrame(surface, request, *mm_per_unit));

  std::error_code ec;
  if (fs::exists(out, ec)) return protocol::failedPrecondition("print: " + out.string() + " already exists");
  const fs::path partial =
      out.parent_path() / ("." + out.filename().string() + ".partial-" + std::to_string(::getpid()));
  fs::remove_all(partial, ec);
  fs::create_directories(partial, ec);
  if (ec) return protocol::ioError("cannot create " + partial.string() + ": " + ec.message());
  FolderGuard guard(partial);

  const Layout layout = layoutOf(request.style);
  const std::size_t bytes_per_channel = layout.sixteen ? 2 : 1;
  const std::size_t pixel_bytes = std::size_t(layout.channels) * bytes_per_channel;
  const std::uint64_t width = frame.width, height = frame.height;

  // The TIFF: tiled, resolution in pixels per centimetre (10 mm / mmPerPixel).
  const fs::path tiff_path = partial / kPrintTiff;
  std::unique_ptr<OIIO::ImageOutput> tiff = OIIO::ImageOutput::create(tiff_path.string());
  if (!tiff) return protocol::internalError("print: OpenImageIO has no TIFF writer: " + OIIO::geterror());
  const OIIO::TypeDesc format = layout.sixteen ? OIIO::TypeDesc::UINT16 : OIIO::TypeDesc::UINT8;
  OIIO::ImageSpec spec(int(width), int(height), layout.channels, format);
  spec.tile_width = kPrintTile;
  spec.tile_height = kPrintTile;
  spec.attribute("compression", request.zip_level > 0 ? protocol::printCompressionName(request.zip_level) : "none");
  if (request.zip_level > 0) spec.attribute("tiff:Predictor", int(predictorOf(request.style)));
  const float pixels_per_cm = float(10.0 / request.mm_per_pixel);
  spec.attribute("XResolution", pixels_per_cm);
  spec.attribute("YResolution", pixels_per_cm);
  spec.attribute("ResolutionUnit", "cm");
  spec.attribute("Software", "patina-bake print");
  const double raw_bytes = double(width) * double(height) * double(pixel_bytes);
  const bool bigtiff = raw_bytes > options.bigtiff_bytes;
  if (bigtiff) spec.attribute("tiff:bigtiff", 1);
  if (layout.channels == 3) spec.attribute("oiio:ColorSpace", "sRGB");
  if (!tiff->open(tiff_path.string(), spec)) {
    return protocol::ioError("print: cannot open " + tiff_path.string() + ": " + tiff->geterror());
  }

  const std::vector<Clip> clips = [&] {
    std::vector<Clip> c;
    for (const protocol::SectionPlane& s : request.sections) {
      c.push_back({s.point, s.normal, dot(frame.direction, s.normal)});
    }
    return c;
  }();
  const auto scene_started = Clock::now();
  OrthoScene scene(surface, options.threads);
  const double scene_seconds = std::chrono::duration<double>(Clock::now() - scene_started).count();
  Shader shader(surface, frame, request.style);
  const SrgbByteTable& srgb = srgbByteTable();
  const ScaleBar bar = makeScaleBar(frame, request.scale_bar);
  const int strata = request.samples == 16 ? 4 : request.samples == 4 ? 2 : 1;  // per side
  const int block = 4 / strata;                                                 // pixels per side of one 16-ray packet
  const std::array<float, 3> direction = {float(frame.direction[0]), float(frame.direction[1]),
                                          float(frame.direction[2])};

  // Preview: a box filter by an integer factor.
  const std::uint64_t factor =
      std::max<std::uint64_t>(1, (std::max(width, height) + kMaxPreviewSide - 1) / kMaxPreviewSide);
  const std::uint64_t preview_w = (width + factor - 1) / factor, preview_h = (height + factor - 1) / factor;
  std::vector<float> preview_sum(preview_w * preview_h * std::size_t(layout.channels), 0.0f);
  std::vector<std::uint32_t> preview_count(preview_w * preview_h, 0);

  // One band: kPrintTile rows (+ kOutlinePixels rows above and below for the outline), the
  // width padded to whole tiles (write_tile reads whole tiles).
  const std::uint64_t tiles_x = (width + kPrintTile - 1) / kPrintTile;
  const std::size_t band_w = std::size_t(tiles_x) * kPrintTile;
  const std::size_t band_rows = kPrintTile + 2 * kOutlinePixels;
  // Band images: with more than one thread the finished band is compressed and written (libtiff,
  // serial) on a thread of its own while the next one is traced, so two alternate; one thread
  // writes in line.
  const bool write_behind = resolveThreads(options.threads) > 1;
  std::array<std::vector<std::uint8_t>, 2> band_images;
  for (std::size_t i = 0; i < (write_behind ? 2u : 1u); ++i) band_images[i].resize(band_w * kPrintTile * pixel_bytes);
  std::vector<std::uint8_t> cut(band_w * band_rows);  // cut coverage, 0..255
  std::atomic<std::uint64_t> rays{0};
  const std::uint64_t bands = (height + kPrintTile - 1) / kPrintTile;
  double trace_seconds = 0, trace_cpu_seconds = 0;

  // Per-print terms of the ray origins, each the product the general expression
  // centre + x right + y up - t_start direction forms, so a one-sample print's rays are
  // bit-identical to it: t_start x direction, and per column centre + x right.
  const V3 start_along = {frame.t_start * frame.direction[0], frame.t_start * frame.direction[1],
                          frame.t_start * frame.direction[2]};
  // Per coordinate (so a packet's 4 columns are 4 neighbouring doubles), padded by a packet's
  // width past the last column so a packet at the right edge reads inside.
  std::array<std::vector<double>, 3> column_right;
  for (std::size_t c = 0; c < 3; ++c) column_right[c].resize(strata == 1 ? width + 4 : 0);
  for (std::uint64_t col = 0; col < column_right[0].size(); ++col) {
    const double x = -0.5 * frame.window_w + (double(std::min(col, width - 1)) + 0.5) * frame.pixel;
    for (std::size_t c = 0; c < 3; ++c) column_right[c][col] = frame.center[c] + x * frame.right[c];
  }
  const std::array<float, 3> background =
      request.style == PrintStyle::kNormal ? std::array<float, 3>{0, 0, 0} : kBackgroundRgb;
  const std::array<float, 3> cut_fill =
      request.style == PrintStyle::kNormal ? std::array<float, 3>{0, 0, 1} : kCutTintRgb;
  // Whether the geometric normal of a triangle faces away from the viewer (a back face).
  auto backFacing = [&](std::uint32_t triangle) {
    const Triangle& t = surface.triangles[triangle];
    const Vec3f& a = surface.positions[t[0]];
    const Vec3f& bb = surface.positions[t[1]];
    const Vec3f& c = surface.positions[t[2]];
    const V3 ng = cross({double(bb[0]) - a[0], double(bb[1]) - a[1], double(bb[2]) - a[2]},
                        {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]});
    return dot(ng, frame.direction) > 0;
  };

  // Only a section makes cut faces (and so outlines and hatching); the depth style draws none.
  const bool any_cut = !clips.empty() && request.style != PrintStyle::kDepth;
  std::array<std::uint8_t, 3> outline_bytes{};
  for (std::size_t ch = 0; ch < 3; ++ch) outline_bytes[ch] = srgb.encode(kOutlineRgb[ch]);
  // A pixel's bytes from its samples: the summed shades (`n` samples, `hit_count` of them on the
  // surface or a cut, `height_sum` their heights for the depth style).
  auto resolvePixel = [&](const std::array<float, 3>& sum, float height_sum, int hit_count, int n, std::uint8_t* p)
      __attribute__((always_inline)) {
    if (request.style == PrintStyle::kDepth) {
      std::uint16_t q = 0;  // no surface
      if (2 * hit_count >= n) {
        const double h = height_sum / float(hit_count);
        const double unit = (h - frame.height_min) / (frame.height_max - frame.height_min);
        q = std::uint16_t(1 + std::lround(std::clamp(unit, 0.0, 1.0) * 65534.0));
      }
      std::memcpy(p, &q, 2);
    } else if (request.style == PrintStyle::kNormal) {
      for (std::size_t ch = 0; ch < 3; ++ch) p[ch] = unitToByte(0.5f * (sum[ch] / float(n)) + 0.5f);
    } else if (layout.channels == 3) {
      for (std::size_t ch = 0; ch < 3; ++ch) p[ch] = srgb.encode(sum[ch] / float(n));
    } else {
      p[0] = srgb.encode(sum[0] / float(n));
    }
  };
  // One 8-bit grey channel shaded by aoValue / lambertValue: the one-sample path's two passes.
  const bool grey_fast = layout.channels == 1 && !layout.sixteen &&
                         (request.style == PrintStyle::kAo || request.style == PrintStyle::kLambert);
  // Three 8-bit channels of colour (color, color+ao) shaded by colour16.
  const bool colour_fast = request.style == PrintStyle::kColor || request.style == PrintStyle::kColorAo;
  // A one-sample pixel that hits nothing.
  std::array<std::uint8_t, 3> background_bytes{};
  resolvePixel(background, 0.0f, 0, 1, background_bytes.data());

  // Writes one band's tiles; the error, or "".
  auto write_band = [&](const std::vector<std::uint8_t>& image, std::int64_t y0) -> std::string {
    for (std::uint64_t tx = 0; tx < tiles_x; ++tx) {
      const std::uint8_t* tile = image.data() + std::size_t(tx) * kPrintTile * pixel_bytes;
      if (!tiff->write_tile(int(tx) * kPrintTile, int(y0), 0, format, tile, OIIO::stride_t(pixel_bytes),
                            OIIO::stride_t(band_w * pixel_bytes))) {
        return "print: writing " + tiff_path.string() + ": " + tiff->geterror();
      }
    }
    return {};
  };
  std::future<std::string> writing;  // the band being written behind; waited for before any return
  auto finish_writing = [&]() -> std::string { return writing.valid() ? writing.get() : std::string(); };

  auto cancelled = [&] { return options.cancelled && options.cancelled(); };
  for (std::uint64_t b = 0; b < bands; ++b) {
    std::vector<std::uint8_t>& band = band_images[write_behind ? b % 2 : 0];
    if (cancelled()) return protocol::failedPrecondition("print cancelled");
    const auto band_started = Clock::now();
    const double band_cpu_started = processCpuSeconds();
    const std::int64_t y0 = std::int64_t(b) * kPrintTile;
    const std::int64_t y1 = std::min<std::int64_t>(y0 + kPrintTile, std::int64_t(height));
    // The rows above and below the band are traced only for the cut's outline.
    const std::int64_t halo = any_cut ? kOutlinePixels : 0;
    const std::int64_t ya = std::max<std::int64_t>(0, y0 - halo);
    const std::int64_t yb = std::min<std::int64_t>(std::int64_t(height), y1 + halo);
    if (strata == 1 && clips.empty()) {
      // The one-sample path without planes writes every pixel of the image in the band's rows:
      // only the tiles' padding (right of the image, below its last row) is cleared.
      const std::size_t row_bytes = band_w * pixel_bytes, image_bytes = std::size_t(width) * pixel_bytes;
      for (std::int64_t row = 0; row < y1 - y0; ++row) {
        std::fill_n(band.begin() + std::ptrdiff_t(std::size_t(row) * row_bytes + image_bytes), row_bytes - image_bytes,
                    0);
      }
      std::fill(band.begin() + std::ptrdiff_t(std::size_t(y1 - y0) * row_bytes), band.end(), 0);
    } else {
      std::fill(band.begin(), band.end(), 0);
    }
    if (any_cut) std::fill(cut.begin(), cut.end(), 0);  // else never written: zero as allocated
    const std::size_t block_rows = std::size_t((yb - ya + block - 1) / block);
    ParallelOptions parallel;
    parallel.threads = options.threads;
    parallel.cancelled = options.cancelled;
    // The rows of one chunk, with the strata and whether any plane clips compile-time constants
    // (the same arithmetic, without the loops, divisions and branches over run-time values).
    auto trace = [&]<int strata, bool kClips>(const ParallelChunk& chunk) {
      constexpr int kBlock = 4 / strata;
      ScopedFlushDenormals ftz;
      OrthoPacket packet;
      preparePacket(packet, direction);
      RTCRay16& ray = packet.rays.ray;
      const RTCHit16& hit = packet.rays.hit;
      std::array<Shaded, kPacketSize> shaded{};
      std::array<bool, kPacketSize> plane_start{};
      Shaded one;
      const auto t_span = float(frame.t_start + frame.t_end);
      std::uint64_t traced = 0;
      std::array<OrthoPacket, 2> pair;  // the one-sample path's packet being traced and the one being shaded
      if constexpr (strata == 1 && !kClips) {
        for (OrthoPacket& p : pair) preparePacket(p, direction);
      }
      // One-sample packets without planes: each ray is its pixel, shaded and encoded straight into
      // the band rows row0.. (no cut coverage: nothing is cut).
      auto shadePixels = [&](const OrthoPacket& done, std::int64_t row0, std::int64_t col0, std::int64_t cols_here,
                             std::int64_t rows_here) __attribute__((always_inline)) {
        const RTCRay16& ray = done.rays.ray;
        const RTCHit16& hit = done.rays.hit;
        // A one-channel grey (ao, lambert) in two passes: the 16 greys (a miss or a skipped
        // lane: the background's), then the 16 bytes, so the lanes' dependent loads overlap and
        // the style is chosen once a packet, not once a ray. The same floats and the same byte
        // (encode(x / 1.0f) is encode(x)).
        if (grey_fast) {
          alignas(16) std::array<float, kPacketSize> grey;
          // Whether the rays all hit one triangle (most packets of a print whose triangles span
          // several pixels: grey16 reads its corners once) or all missed.
          const __m128i first = _mm_set1_epi32(int(hit.primID[0])), miss = _mm_set1_epi32(-1);
          __m128i on_first = _mm_set1_epi32(-1), missed = on_first;
          for (int j = 0; j < kPacketSize; j += 4) {
            const __m128i prim = _mm_load_si128(reinterpret_cast<const __m128i*>(hit.primID + j));
            const __m128i geom = _mm_load_si128(reinterpret_cast<const __m128i*>(hit.geomID + j));
            const __m128i miss_here = _mm_cmpeq_epi32(geom, miss);
            on_first = _mm_and_si128(on_first, _mm_andnot_si128(miss_here, _mm_cmpeq_epi32(prim, first)));
            missed = _mm_and_si128(missed, miss_here);
          }
          const auto fill = [&](std::uint8_t byte) {
            const std::uint32_t four = 0x01010101u * byte;
            for (int sy = 0; sy < rows_here; ++sy) {
              std::uint8_t* p = band.data() + std::size_t(row0 + sy - y0) * band_w + std::size_t(col0);
              if (cols_here == 4) std::memcpy(p, &four, 4);
              else std::memset(p, byte, std::size_t(cols_here));
            }
          };
          if (_mm_movemask_epi8(missed) == 0xFFFF) return fill(background_bytes[0]);  // all paper
          shader.grey16(_mm_movemask_epi8(on_first) == 0xFFFF, hit.primID, hit.geomID, hit.u, hit.v, background[0],
                        grey.data());
          // The encoding is monotone (rising thresholds), so when the least and the greatest
          // grey of the packet (no NaN among them) give one byte, every grey gives it: one byte
          // for the 16 (a packet of paper, or of one smooth shade) instead of 16 look-ups.
          __m128 lo = _mm_load_ps(grey.data()), hi = lo, nan = _mm_cmpunord_ps(lo, lo);
          for (int j = 4; j < kPacketSize; j += 4) {
            const __m128 g = _mm_load_ps(grey.data() + j);
            lo = _mm_min_ps(lo, g);
            hi = _mm_max_ps(hi, g);
            nan = _mm_or_ps(nan, _mm_cmpunord_ps(g, g));
          }
          lo = _mm_min_ps(lo, _mm_movehl_ps(lo, lo));
          lo = _mm_min_ss(lo, _mm_shuffle_ps(lo, lo, 1));
          hi = _mm_max_ps(hi, _mm_movehl_ps(hi, hi));
          hi = _mm_max_ss(hi, _mm_shuffle_ps(hi, hi, 1));
          const std::uint8_t low = srgb.encode(_mm_cvtss_f32(lo));
          if (_mm_movemask_ps(nan) == 0 && low == srgb.encode(_mm_cvtss_f32(hi))) return fill(low);
          for (int sy = 0; sy < rows_here; ++sy) {
            std::uint8_t* p = band.data() + std::size_t(row0 + sy - y0) * band_w + std::size_t(col0);
            for (int sx = 0; sx < cols_here; ++sx) p[sx] = srgb.encode(grey[std::size_t(sy * 4 + sx)]);
          }
          return;
        }
        if (colour_fast) {
          // The colour styles: the 16 colours in SSE, then the 48 bytes (encode(x / 1.0f) is encode(x)).
          alignas(16) std::array<std::array<float, kPacketSize>, 3> rgb;
          shader.colour16(hit.primID, hit.geomID, hit.u, hit.v, background, rgb);
          for (int sy = 0; sy < rows_here; ++sy) {
            std::uint8_t* p = band.data() + (std::size_t(row0 + sy - y0) * band_w + std::size_t(col0)) * 3;
            for (int sx = 0; sx < cols_here; ++sx, p += 3) {
              const auto k = std::size_t(sy * 4 + sx);
              p[0] = srgb.encode(rgb[0][k]);
              p[1] = srgb.encode(rgb[1][k]);
              p[2] = srgb.encode(rgb[2][k]);
            }
          }
          return;
        }
        for (int k = 0; k < kPacketSize; ++k) {
          const int sx = k % 4, sy = k / 4;
          if (sx >= cols_here || sy >= rows_here) continue;
          std::uint8_t* p = band.data() + (std::size_t(row0 + sy - y0) * band_w + std::size_t(col0 + sx)) * pixel_bytes;
          if (hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
            for (std::size_t i = 0; i < pixel_bytes; ++i) p[i] = background_bytes[i];
            continue;
          }
          shader.shade(hit.primID[k], hit.u[k], hit.v[k], frame.t_start - double(ray.tfar[k]), one);
          resolvePixel(one.rgb, one.rgb[0], 1, 1, p);
        }
      };
      for (std::size_t br = chunk.begin; br < chunk.end; ++br) {
        const std::int64_t row0 = ya + std::int64_t(br) * kBlock;
        // The rows' terms of the ray origins (y * up), for each of the packet's 4 sample rows.
        std::array<V3, 4> row_up{};
        if (strata == 1) {
          for (int sy = 0; sy < 4; ++sy) {
            const double y = 0.5 * frame.window_h - (double(row0 + sy) + 0.5) * frame.pixel;
            for (std::size_t c = 0; c < 3; ++c) row_up[std::size_t(sy)][c] = y * frame.up[c];
          }
        }
        const std::int64_t rows_here = std::min<std::int64_t>(kBlock, yb - row0);
        std::int64_t in_row = 0;  // packets of this block row traced so far (the one-sample path)
        for (std::int64_t col0 = 0; col0 < std::int64_t(width); col0 += kBlock) {
          const std::int64_t cols_here = std::min<std::int64_t>(kBlock, std::int64_t(width) - col0);
          // The 4 x 4 samples of `kBlock` x `kBlock` pixels: ray k = (sy * 4 + sx).
          if constexpr (strata == 1 && !kClips) {
            // Packet n is traced while packet n - 1 is shaded: its hits were written a whole trace
            // earlier, so reading them does not wait on rtcIntersect16's vector stores, and its
            // dependent loads overlap the next trace. Each pixel is written once, so the order of
            // the packets does not matter.
            OrthoPacket& now = pair[std::size_t(in_row % 2)];
            RTCRay16& ray = now.rays.ray;
            // One sample per pixel and no plane: every ray of the packet spans the whole view. The
            // origins are the same sums as below, in the same order, rounded once to float.
            // Two columns a lane pair (SSE2 doubles), the conversion to float as float(double).
            float* origin[3] = {ray.org_x, ray.org_y, ray.org_z};
            for (std::size_t c = 0; c < 3; ++c) {
              const double* across = column_right[c].data() + col0;
              const __m128d left = _mm_loadu_pd(across), right = _mm_loadu_pd(across + 2);
              const __m128d start = _mm_set1_pd(start_along[c]);
              for (int sy = 0; sy < 4; ++sy) {
                const __m128d up_term = _mm_set1_pd(row_up[std::size_t(sy)][c]);
                const __m128 l = _mm_cvtpd_ps(_mm_sub_pd(_mm_add_pd(left, up_term), start));
                const __m128 r = _mm_cvtpd_ps(_mm_sub_pd(_mm_add_pd(right, up_term), start));
                _mm_store_ps(origin[c] + sy * 4, _mm_movelh_ps(l, r));
              }
            }
            const __m128i columns = _mm_cmplt_epi32(_mm_setr_epi32(0, 1, 2, 3), _mm_set1_epi32(int(cols_here)));
            const __m128 near = _mm_setzero_ps(), far = _mm_set1_ps(t_span);
            for (int sy = 0; sy < 4; ++sy) {
              _mm_store_si128(reinterpret_cast<__m128i*>(now.valid.data() + sy * 4),
                              sy < rows_here ? columns : _mm_setzero_si128());
              _mm_store_ps(ray.tnear + sy * 4, near);
              _mm_store_ps(ray.tfar + sy * 4, far);
            }
            traced += std::uint64_t(cols_here * rows_here);
            if (options.packets) scene.intersect16(now);
            else scene.intersect1Each(now);
            if (in_row > 0) shadePixels(pair[std::size_t((in_row - 1) % 2)], row0, col0 - 4, 4, rows_here);
            ++in_row;
            continue;
          } else {
            for (int k = 0; k < kPacketSize; ++k) {
              const int sx = k % 4, sy = k / 4;
              const std::int64_t col = col0 + sx / strata, row = row0 + sy / strata;
              const int stratum_x = sx % strata, stratum_y = sy % strata;
              const bool valid = col < std::int64_t(width) && row < yb;
              packet.valid[std::size_t(k)] = valid ? -1 : 0;
              plane_start[std::size_t(k)] = false;
              if (!valid) continue;
              V3 origin{};
              if (strata == 1) {
                // The same sums as below in the same order: (centre + x right) + y up - t_start direction.
                for (std::size_t c = 0; c < 3; ++c) {
                  origin[c] = column_right[c][std::size_t(col)] + row_up[std::size_t(sy)][c] - start_along[c];
                }
              } else {
                const auto sample = std::uint64_t(stratum_y * strata + stratum_x);
                const double jx = hashUnit(std::uint64_t(col), std::uint64_t(row), sample * 2);
                const double jy = hashUnit(std::uint64_t(col), std::uint64_t(row), sample * 2 + 1);
                const double x = -0.5 * frame.window_w + (double(col) + (stratum_x + jx) / strata) * frame.pixel;
                const double y = 0.5 * frame.window_h - (double(row) + (stratum_y + jy) / strata) * frame.pixel;
                for (std::size_t c = 0; c < 3; ++c) {
                  origin[c] = frame.center[c] + x * frame.right[c] + y * frame.up[c] - start_along[c];
                }
              }
              double tnear = 0, tfar = frame.t_start + frame.t_end;
              if constexpr (kClips) {
                for (const Clip& clip : clips) {
                  const double f0 = dot(sub(origin, clip.point), clip.normal), dn = clip.along;
                  if (dn > 0) {
                    tfar = std::min(tfar, -f0 / dn);
                  } else if (dn < 0) {
                    const double t = -f0 / dn;
                    if (t > tnear) {
                      tnear = t;
                      plane_start[std::size_t(k)] = true;
                    }
                  } else if (f0 > 0) {
                    tfar = -1;  // wholly on the removed side
                  }
                }
              }
              if (!(tfar > tnear)) {
                packet.valid[std::size_t(k)] = 0;
                continue;
              }
              ray.org_x[k] = float(origin[0]);
              ray.org_y[k] = float(origin[1]);
              ray.org_z[k] = float(origin[2]);
              ray.tnear[k] = float(tnear);
              ray.tfar[k] = float(tfar);
              ++traced;
            }
          }
          if (options.packets) scene.intersect16(packet);
          else scene.intersect1Each(packet);
          for (int k = 0; k < kPacketSize; ++k) {
            const auto i = std::size_t(k);
            Shaded& out = shaded[i];
            if (packet.valid[i] == 0 || hit.geomID[k] == RTC_INVALID_GEOMETRY_ID) {
              out.kind = SampleKind::kBackground;
              continue;
            }
            if (kClips && plane_start[i] && backFacing(hit.primID[k])) {
              // The first hit beyond the plane is a back face: the ray starts inside the solid.
              out.kind = SampleKind::kCut;
              out.rgb[0] = float(frame.t_start - double(ray.tnear[k]));
            } else {
              shader.shade(hit.primID[k], hit.u[k], hit.v[k], frame.t_start - double(ray.tfar[k]), out);
            }
          }
          // Resolve the block's pixels.
          for (int py = 0; py < kBlock; ++py) {
            const std::int64_t row = row0 + py;
            if (row >= yb) break;
            const bool in_band = row >= y0 && row < y1;  // else an outline row of a neighbouring band
            std::uint8_t* cut_row = cut.data() + std::size_t(row - ya) * band_w;
            std::uint8_t* image_row = in_band ? band.data() + std::size_t(row - y0) * band_w * pixel_bytes : nullptr;
            for (int px = 0; px < kBlock; ++px) {
              const std::int64_t col = col0 + px;
              if (col >= std::int64_t(width)) break;
              std::array<float, 3> sum{0, 0, 0};
              float height_sum = 0;
              int cut_count = 0, hit_count = 0;
              for (int sy = 0; sy < strata; ++sy) {
                for (int sx = 0; sx < strata; ++sx) {
                  const Shaded& s = shaded[std::size_t((py * strata + sy) * 4 + px * strata + sx)];
                  const std::array<float, 3>* value = &background;
                  if (s.kind == SampleKind::kCut) {
                    ++cut_count;
                    value = &cut_fill;
                  } else if (s.kind == SampleKind::kSurface) {
                    value = &s.rgb;
                  }
                  if (s.kind != SampleKind::kBackground) {
                    ++hit_count;
                    height_sum += s.rgb[0];
                  }
                  for (std::size_t ch = 0; ch < 3; ++ch) sum[ch] += (*value)[ch];
                }
              }
              constexpr int kStrata2 = strata * strata;
              cut_row[col] = std::uint8_t((cut_count * 255 + kStrata2 / 2) / kStrata2);
              if (!in_band) continue;
              resolvePixel(sum, height_sum, hit_count, kStrata2, image_row + std::size_t(col) * pixel_bytes);
            }
          }
        }
        if constexpr (strata == 1 && !kClips) {
          if (in_row > 0) {  // the row's last packet
            const std::int64_t last = (in_row - 1) * 4;
            shadePixels(pair[std::size_t((in_row - 1) % 2)], row0, last, std::int64_t(width) - last, rows_here);
          }
        }
      }
      rays += traced;
    };
    const bool complete = parallelFor(block_rows, parallel, [&](const ParallelChunk& chunk) {
      if (strata == 1 && clips.empty()) trace.operator()<1, false>(chunk);
      else if (strata == 1) trace.operator()<1, true>(chunk);
      else if (strata == 2) trace.operator()<2, true>(chunk);
      else trace.operator()<4, true>(chunk);
    });
    if (!complete) return protocol::failedPrecondition("print cancelled");
    // The cut faces' outline, the scale bar and the preview, in parallel over the groups of rows
    // that share a preview row (so each preview pixel sums its pixels in the same order as ever).
    const std::int64_t f = std::int64_t(factor);
    const std::int64_t g0 = y0 / f, g1 = (y1 - 1) / f + 1;
    ParallelOptions finish;
    finish.threads = options.threads;
    parallelFor(std::size_t(g1 - g0), finish, [&](const ParallelChunk& chunk) {
      const std::size_t channels = std::size_t(layout.channels);
      const std::size_t step = layout.sixteen ? 2 : channels;
      // The group's column sums (each channel of each column over the group's rows in this band).
      std::vector<std::uint32_t> column_sum(std::size_t(width) * channels);
      for (std::size_t g = chunk.begin; g < chunk.end; ++g) {
        const std::int64_t group = g0 + std::int64_t(g);
        float* preview_row = preview_sum.data() + std::size_t(group) * preview_w * std::size_t(layout.channels);
        std::uint32_t* count_row = preview_count.data() + std::size_t(group) * preview_w;
        std::fill(column_sum.begin(), column_sum.end(), 0u);
        const std::int64_t group_y0 = std::max(y0, group * f), group_y1 = std::min(y1, (group + 1) * f);
        for (std::int64_t row = group_y0; row < group_y1; ++row) {
          std::uint8_t* image_row = band.data() + std::size_t(row - y0) * band_w * pixel_bytes;
          const bool bar_row = bar.enabled && row >= bar.y0 && row < bar.y1;
          if (any_cut || bar_row) {
            for (std::int64_t col = 0; col < std::int64_t(width); ++col) {
              std::uint8_t* p = image_row + std::size_t(col) * pixel_bytes;
              const bool cut_here = cut[std::size_t(row - ya) * band_w + std::size_t(col)] >= 128;
              bool outline = false;
              if (cut_here && request.style != PrintStyle::kDepth) {
                for (std::int64_t dy = -kOutlinePixels; dy <= kOutlinePixels && !outline; ++dy) {
                  for (std::int64_t dx = -kOutlinePixels; dx <= kOutlinePixels && !outline; ++dx) {
                    const std::int64_t r = row + dy, c = col + dx;
                    if (r < 0 || c < 0 || r >= std::int64_t(height) || c >= std::int64_t(width)) continue;
                    outline = cut[std::size_t(r - ya) * band_w + std::size_t(c)] < 128;
                  }
                }
              }
              if (bar.enabled && bar.inside(col, row)) {
                const bool dark = bar.dark(col, row);
                if (layout.sixteen) {
                  const std::uint16_t q = dark ? 0 : 65535;
                  std::memcpy(p, &q, 2);
                } else {
                  for (int ch = 0; ch < layout.channels; ++ch) p[ch] = dark ? 0 : 255;
                }
              } else if (outline ||
                         (request.cut_face == protocol::CutFace::kHatch && request.style != PrintStyle::kDepth &&
                          request.style != PrintStyle::kNormal && cut_here &&
                          (col + row) % protocol::kHatchSpacingPixels < protocol::kHatchLinePixels)) {
                for (int ch = 0; ch < layout.channels; ++ch) p[ch] = outline_bytes[std::size_t(ch)];
              }
            }
          }
          // Preview accumulation (the high byte of a 16-bit value) into the column sums: one
          // add a byte, in a loop the compiler vectorises.
          const std::uint8_t* first = image_row + (layout.sixteen ? 1 : 0);
          if (step == channels) {
            for (std::size_t i = 0; i < column_sum.size(); ++i) column_sum[i] += first[i];
          } else {
            for (std::size_t col = 0; col < std::size_t(width); ++col) column_sum[col] += first[col * step];
          }
        }
        // The float sums are of whole bytes, at most 400 x 255 per preview pixel (a 40,000 px
        // side is a factor of 20), so they are exact in any order: each group's `factor` x
        // rows block of pixels is summed in integers first.
        const auto rows = std::uint32_t(group_y1 - group_y0);
        for (std::size_t pc = 0; pc < preview_w; ++pc) {
          const std::size_t c0 = pc * std::size_t(f), c1 = std::min<std::size_t>(width, c0 + std::size_t(f));
          for (std::size_t ch = 0; ch < channels; ++ch) {
            std::uint32_t run = 0;
            for (std::size_t col = c0; col < c1; ++col) run += column_sum[col * channels + ch];
            preview_row[pc * channels + ch] += float(run);
          }
          count_row[pc] += std::uint32_t(c1 - c0) * rows;
        }
      }
    });
    // The previous band's write (which used the other image) finishes before this one starts:
    // libtiff writes one tile at a time, in order.
    if (std::string error = finish_writing(); !error.empty()) return protocol::ioError(error);
    if (write_behind) {
      writing = std::async(std::launch::async, write_band, std::cref(band), y0);
    } else if (std::string error = write_band(band, y0); !error.empty()) {
      return protocol::ioError(error);
    }
    trace_seconds += std::chrono::duration<double>(Clock::now() - band_started).count();
    trace_cpu_seconds += processCpuSeconds() - band_cpu_started;
    if (options.progress) options.progress(0.95 * double(b + 1) / double(bands));
  }
  {
    const auto last_started = Clock::now();
    const double last_cpu_started = processCpuSeconds();
    if (std::string error = finish_writing(); !error.empty()) return protocol::ioError(error);
    trace_seconds += std::chrono::duration<double>(Clock::now() - last_started).count();
    trace_cpu_seconds += processCpuSeconds() - last_cpu_started;
  }
  if (!tiff->close()) return protocol::ioError("print: closing " + tiff_path.string() + ": " + tiff->geterror());

  // The preview PNG.
  {
    std::vector<std::uint8_t> pixels(preview_sum.size());
    for (std::size_t i = 0; i < preview_count.size(); ++i) {
      for (int ch = 0; ch < layout.channels; ++ch) {
        const std::size_t j = i * std::size_t(layout.channels) + std::size_t(ch);
        pixels[j] = std::uint8_t(std::lround(preview_sum[j] / float(std::max<std::uint32_t>(1, preview_count[i]))));
      }
    }
    const fs::path preview_path = partial / kPrintPreview;
    std::unique_ptr<OIIO::ImageOutput> png = OIIO::ImageOutput::create(preview_path.string());
    OIIO::ImageSpec preview_spec(int(preview_w), int(preview_h), layout.channels, OIIO::TypeDesc::UINT8);
    preview_spec.attribute("png:compressionLevel", kPreviewPngLevel);
    if (!png || !png->open(preview_path.string(), preview_spec) ||
        !png->write_image(OIIO::TypeDesc::UINT8, pixels.data()) || !png->close()) {
      return protocol::ioError("print: cannot write " + preview_path.string());
    }
  }

  // Sections: one SVG profile per plane.
  json sections = json::array();
  for (std::size_t i = 0; i < request.sections.size(); ++i) {
    if (cancelled()) return protocol::failedPrecondition("print cancelled");
    const protocol::SectionPlane& plane = request.sections[i];
    const PlaneBasis basis = sectionBasis(plane, frame.up);
    const std::vector<Polyline> profile = sectionProfile(surface, basis, plane.normal);
    std::size_t closed = 0;
    for (const Polyline& line : profile) closed += line.closed ? 1 : 0;
    PATINA_RETURN_IF_ERROR(
        writeText(partial / sectionSvgName(i), profileSvg(profile, basis, plane.normal, surface.units, *mm_per_unit)));
    sections.push_back({{"point", vec(plane.point)},
                        {"normal", vec(plane.normal)},
                        {"svg", sectionSvgName(i)},
                        {"basis", {{"origin", vec(basis.point)}, {"x", vec(basis.axis_x)}, {"y", vec(basis.axis_y)}}},
                        {"closed", closed},
                        {"open", profile.size() - closed}});
  }

  // The sidecar. The view matrix maps a model point (index frame, homogeneous) to the image:
  // x = pixels from the left edge, y = pixels from the top edge, z = height toward the viewer from
  // the centre's plane (model units).
  const double s = 1.0 / frame.pixel;
  const json matrix = json::array({
      json::array({s * frame.right[0], s * frame.right[1], s * frame.right[2],
                   -s * dot(frame.center, frame.right) + 0.5 * double(width)}),
      json::array({-s * frame.up[0], -s * frame.up[1], -s * frame.up[2],
                   s * dot(frame.center, frame.up) + 0.5 * double(height)}),
      json::array({-frame.direction[0], -frame.direction[1], -frame.direction[2], dot(frame.center, frame.direction)}),
      json::array({0.0, 0.0, 0.0, 1.0}),
  });
  json sidecar = {
      {"format", "patina-print/1"},
      {"model", model_description},
      {"request", request.toJson()},
      {"units", surface.units},
      {"image",
       {{"file", kPrintTiff},
        {"width", width},
        {"height", height},
        {"channels", layout.channels},
        {"type", layout.sixteen ? "uint16" : "uint8"},
        {"tile", json::array({kPrintTile, kPrintTile})},
        {"compression", protocol::printCompressionName(request.zip_level)},
        {"bigtiff", bigtiff}}},
      {"preview", {{"file", kPrintPreview}, {"width", preview_w}, {"height", preview_h}, {"factor", factor}}},
      {"scale",
       {{"mmPerPixel", request.mm_per_pixel},
        {"pixel", frame.pixel},
        {"pixelsPerCentimetre", 10.0 / request.mm_per_pixel},
        {"mmPerUnit", *mm_per_unit}}},
      {"view",
       {{"direction", vec(frame.direction)},
        {"up", vec(frame.up)},
        {"right", vec(frame.right)},
        {"center", vec(frame.center)},
        {"origin", vec(surface.origin)},
        {"extent", json::array({frame.window_w, frame.window_h})},
        {"matrix", matrix}}},
      {"style", std::string(protocol::printStyleName(request.style))},
      {"samples", request.samples},
      {"sections", sections},
  };
  if (request.style == PrintStyle::kDepth) {
    sidecar["depth"] = {{"min", frame.height_min},
                        {"max", frame.height_max},
                        {"encoding", "0: no surface; 1..65535: height toward the viewer from min to max, linear"}};
  }
  if (bar.enabled) {
    sidecar["scaleBar"] = {
        {"length", bar.length}, {"units", surface.units}, {"pixels", json::array({bar.x0, bar.y0, bar.x1, bar.y1})}};
  }
  PATINA_RETURN_IF_ERROR(writeText(partial / kPrintSidecar, sidecar.dump(2) + "\n"));
  if (cancelled()) return protocol::failedPrecondition("print cancelled");
  fs::rename(partial, out, ec);
  if (ec) return protocol::ioError("cannot rename " + partial.string() + " to " + out.string() + ": " + ec.message());
  guard.release();
  if (options.progress) options.progress(1.0);
  PrintResult result;
  result.sidecar = std::move(sidecar);
  result.rays = rays.load();
  result.scene_seconds = scene_seconds;
  result.trace_seconds = trace_seconds;
  result.trace_cpu_seconds = trace_cpu_seconds;
  result.seconds = std::chrono::duration<double>(Clock::now() - started).count();
  return result;
}

}  // namespace patina::bake
