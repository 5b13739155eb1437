// Based on: thesis ch. 4 (4.1 AO term, 4.4 multiple bounces, 4.5.1 SH), §5.5.2 (SH vertex
// response with interreflection); Zhukov, Iones, Kronin 1998 (obscurance); Malley's method and
// Cranley-Patterson rotated Hammersley sets for the directions.
#include "lighting/occlusion_transfer.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>

#include "lighting/hemisphere_sampling.h"
#include "lighting/spherical_harmonics.h"
#include "parallel_for.h"

namespace patina::bake::lighting {
namespace {

constexpr std::size_t kBlock = 32;  // points per work item (keeps spatial order per thread)
constexpr float kInfinity = std::numeric_limits<float>::infinity();

struct DirectionTable;

struct Pass {
  const RayScene* scene;
  std::span<const Vec3f> positions;
  std::span<const Vec3f> normals;
  std::span<const std::uint64_t> ids;  // empty: hash position + normal
  bool index_ids = false;              // use the point index as its id (full-res passes)
  const TransferOptions* options;
  int components;                   // 1 or 4/9
  std::span<const float> previous;  // per vertex id (RayScene::triangleVertexIds), `components` each
  bool has_previous = false;
  float tfar;
  float dmax;  // obscurance distance
  const DirectionTable* table = nullptr;
  std::vector<float>* out;
};

struct Scratch {
  std::vector<std::uint8_t> occluded;
  std::vector<RayHit> hits;
  std::vector<Vec3f> directions;
};

float obscuranceWeight(float d, float dmax) {
  if (!(d < dmax)) return 1.0f;
  static const float kNorm = 1.0f / (1.0f - std::exp(-4.0f));
  return (1.0f - std::exp(-4.0f * d / dmax)) * kNorm;
}

// The k-point Hammersley set, precomputed once per pass: the per-vertex Cranley-Patterson shift
// of u is a rotation of the azimuth (2 pi u), so cos/sin are tabulated and rotated per vertex;
// the shift of v changes only sqrt terms.
struct DirectionTable {
  std::vector<float> cos_u, sin_u, v;
  explicit DirectionTable(std::uint32_t k) : cos_u(k), sin_u(k), v(k) {
    for (std::uint32_t i = 0; i < k; ++i) {
      const auto uv = hammersleyPoint(i, k, 0.0f, 0.0f);
      const double phi = 2.0 * 3.14159265358979323846 * double(uv[0]);
      cos_u[i] = float(std::cos(phi));
      sin_u[i] = float(std::sin(phi));
      v[i] = uv[1];
    }
  }
};

// The directions of one point (cosine-weighted rotated Hammersley about the normal; uniform
// over the sphere when the normal is unusable) and its ray origin / tnear. Returns whether the
// normal was usable.
bool buildPointDirections(const RayScene& scene, const DirectionTable& table, const Vec3f& p, const Vec3f& raw_n,
                          std::uint64_t hash, std::vector<Vec3f>& directions, Vec3f& origin, float& tnear) {
  const double nl = std::sqrt(double(raw_n[0]) * raw_n[0] + double(raw_n[1]) * raw_n[1] + double(raw_n[2]) * raw_n[2]);
  const bool has_normal = std::isfinite(nl) && nl > 1e-6;
  const auto shift = shiftsFromHash(hash);
  const std::size_t k = table.v.size();
  directions.resize(k);
  const double rot = 2.0 * 3.14159265358979323846 * double(shift[0]);
  const float cr = float(std::cos(rot)), sr = float(std::sin(rot));
  auto vAt = [&](std::size_t i) {
    float v = table.v[i] + shift[1];
    return v >= 1.0f ? v - 1.0f : v;
  };
  if (has_normal) {
    const Vec3f n{float(raw_n[0] / nl), float(raw_n[1] / nl), float(raw_n[2] / nl)};
    Vec3f t, b;
    orthonormalBasis(n, t, b);
    origin = scene.offsetOrigin(p, n);
    tnear = 0.0f;
    for (std::size_t i = 0; i < k; ++i) {
      const float v = vAt(i);
      const float r = std::sqrt(v), z = std::sqrt(std::max(0.0f, 1.0f - v));
      const float cx = table.cos_u[i] * cr - table.sin_u[i] * sr;
      const float cy = table.sin_u[i] * cr + table.cos_u[i] * sr;
      const float lx = r * cx, ly = r * cy;
      directions[i] = {t[0] * lx + b[0] * ly + n[0] * z, t[1] * lx + b[1] * ly + n[1] * z,
                       t[2] * lx + b[2] * ly + n[2] * z};
    }
  } else {
    origin = p;
    tnear = scene.rayEpsilon(p);
    for (std::size_t i = 0; i < k; ++i) {
      const float z = 1.0f - 2.0f * vAt(i);
      const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
      const float cx = table.cos_u[i] * cr - table.sin_u[i] * sr;
      const float cy = table.sin_u[i] * cr + table.cos_u[i] * sr;
      directions[i] = {r * cx, r * cy, z};
    }
  }
  return has_normal;
}

void shadePoint(const Pass& pass, std::size_t index, Scratch& s) {
  const TransferOptions& o = *pass.options;
  const int c = pass.components;
  float* out = pass.out->data() + index * std::size_t(c);
  const Vec3f& p = pass.positions[index];
  const Vec3f& raw_n = pass.normals[index];
  const bool scalar = o.sh_order < 0;
  if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) {
    std::fill(out, out + c, 0.0f);
    out[0] = scalar ? 1.0f : 0.28209479f;
    return;
  }
  const std::uint32_t k = std::uint32_t(o.rays);
  const std::uint64_t hash = pass.index_ids     ? vertexIdHash(index, o.seed)
                             : pass.ids.empty() ? vertexHash(p, raw_n, o.seed)
                                                : vertexIdHash(pass.ids[index], o.seed);
  Vec3f origin;
  float tnear = 0.0f;
  const bool has_normal = buildPointDirections(*pass.scene, *pass.table, p, raw_n, hash, s.directions, origin, tnear);

  double acc[kMaxShCoefficients] = {};
  float y[kMaxShCoefficients];
  auto addBasis = [&](const Vec3f& d, double weight) {
    if (scalar) {
      acc[0] += weight;
      return;
    }
    evaluateShBasis(o.sh_order, d, y);
    for (int j = 0; j < c; ++j) acc[j] += weight * double(y[j]);
  };

  const bool need_hits = o.obscurance || (pass.has_previous && has_normal);
  if (!need_hits) {
    s.occluded.resize(k);
    pass.scene->occludedFan(origin, s.directions, tnear, pass.tfar, s.occluded);
    for (std::uint32_t i = 0; i < k; ++i) {
      if (!s.occluded[i]) addBasis(s.directions[i], 1.0);
    }
  } else {
    s.hits.resize(k);
    pass.scene->intersectFan(origin, s.directions, tnear, pass.tfar, s.hits);
    for (std::uint32_t i = 0; i < k; ++i) {
      const RayHit& h = s.hits[i];
      if (!h.hit) {
        addBasis(s.directions[i], 1.0);
        continue;
      }
      if (o.obscurance) {
        addBasis(s.directions[i], obscuranceWeight(h.distance, pass.dmax));
        continue;
      }
      // Bounce gather: light re-emitted by the hit point, E_prev interpolated.
      const std::array<std::uint32_t, 3> tri = pass.scene->triangleVertexIds(h.triangle);
      const double w0 = 1.0 - double(h.u) - double(h.v), w1 = h.u, w2 = h.v;
      const float* e0 = pass.previous.data() + std::size_t(tri[0]) * c;
      const float* e1 = pass.previous.data() + std::size_t(tri[1]) * c;
      const float* e2 = pass.previous.data() + std::size_t(tri[2]) * c;
      for (int j = 0; j < c; ++j) {
        acc[j] += double(o.albedo) * (w0 * e0[j] + w1 * e1[j] + w2 * e2[j]);
      }
    }
  }
  for (int j = 0; j < c; ++j) {
    double v = acc[j] / double(k);
    if (!has_normal && j > 0) v = 0.0;
    if (!std::isfinite(v)) v = 0.0;
    out[j] = float(v);
  }
  if (scalar) out[0] = std::clamp(out[0], 0.0f, 1.0f);
}

// Runs one pass over all points on `threads` threads; returns false when cancelled.
bool runPass(const Pass& pass, int threads, const ProgressCallback& progress, double progress_lo, double progress_hi) {
  const std::size_t count = pass.positions.size();
  ParallelOptions options;
  options.threads = threads;
  options.grain = kBlock;
  options.progress_every = 64;
  if (progress) {
    options.progress = [&](double f) { return progress(progress_lo + (progress_hi - progress_lo) * f); };
  }
  std::vector<Scratch> scratch(parallelWorkers(count, options));
  const bool finished = parallelFor(count, options, [&](const ParallelChunk& chunk) {
    ScopedFlushDenormals ftz;
    for (std::size_t i = chunk.begin; i < chunk.end; ++i) shadePoint(pass, i, scratch[chunk.worker]);
  });
  if (!finished) return false;
  return !progress || progress(progress_hi);
}

}  // namespace

std::vector<Vec3f> areaWeightedNormals(const Mesh& mesh) {
  std::vector<Vec3d> sum(mesh.positions.size(), Vec3d{0.0, 0.0, 0.0});
  for (const Triangle& t : mesh.triangles) {
    if (t[0] >= sum.size() || t[1] >= sum.size() || t[2] >= sum.size()) continue;
    const Vec3f& a = mesh.positions[t[0]];
    const Vec3f& b = mesh.positions[t[1]];
    const Vec3f& c = mesh.positions[t[2]];
    const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    const double e3[3] = {double(c[0]) - b[0], double(c[1]) - b[1], double(c[2]) - b[2]};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                         e1[0] * e2[1] - e1[1] * e2[0]};  // 2 x area x unit normal
    const double twice_area = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    auto len2 = [](const double* e) { return e[0] * e[0] + e[1] * e[1] + e[2] * e[2]; };
    const double longest2 = std::max({len2(e1), len2(e2), len2(e3)});
    if (!std::isfinite(twice_area) || !(twice_area > 2e-12 * longest2)) continue;
    for (int v = 0; v < 3; ++v) {
      for (int a3 = 0; a3 < 3; ++a3) sum[t[v]][a3] += n[a3];
    }
  }
  std::vector<Vec3f> normals(sum.size(), Vec3f{0.0f, 0.0f, 0.0f});
  for (std::size_t i = 0; i < sum.size(); ++i) {
    const double l = std::sqrt(sum[i][0] * sum[i][0] + sum[i][1] * sum[i][1] + sum[i][2] * sum[i][2]);
    if (l > 0.0 && std::isfinite(l)) {
      normals[i] = {float(sum[i][0] / l), float(sum[i][1] / l), float(sum[i][2] / l)};
    }
  }
  return normals;
}

std::uint64_t tracedRayCount(std::size_t query_points, std::size_t full_resolution_vertices,
                             const TransferOptions& options) {
  const std::uint64_t k = std::uint64_t(std::max(options.rays, 0));
  const int full_passes = options.obscurance ? 0 : options.bounces;
  return k * (std::uint64_t(query_points) + std::uint64_t(full_passes) * full_resolution_vertices);
}

namespace {

void validate(const SurfacePoints& points, const TransferOptions& options) {
  const std::span<const Vec3f> positions = points.positions;
  const std::span<const Vec3f> normals = points.normals;
  if (options.rays < 1 || options.rays > (1 << 20)) {
    throw std::invalid_argument("computeTransfer: rays must be in [1, 1048576], got " + std::to_string(options.rays));
  }
  if (options.bounces < 0 || options.bounces > 3) {
    throw std::invalid_argument("computeTransfer: bounces must be in [0, 3], got " + std::to_string(options.bounces));
  }
  if (options.sh_order != -1 && options.sh_order != 1 && options.sh_order != 2) {
    throw std::invalid_argument("computeTransfer: sh_order must be -1, 1 or 2, got " +
                                std::to_string(options.sh_order));
  }
  if (!(options.albedo >= 0.0f && options.albedo <= 1.0f)) {
    throw std::invalid_argument("computeTransfer: albedo must be in [0, 1]");
  }
  if (options.max_distance && !(*options.max_distance > 0.0f)) {
    throw std::invalid_argument("computeTransfer: max_distance must be > 0");
  }
  if (!points.ids.empty() && points.ids.size() != positions.size()) {
    throw std::invalid_argument("computeTransfer: " + std::to_string(positions.size()) + " positions but " +
                                std::to_string(points.ids.size()) + " ids");
  }
  if (positions.size() != normals.size()) {
    throw std::invalid_argument("computeTransfer: " + std::to_string(positions.size()) + " positions but " +
                                std::to_string(normals.size()) + " normals");
  }
}

Pass basePass(const RayScene& scene, const TransferOptions& options) {
  Pass base{};
  base.scene = &scene;
  base.options = &options;
  base.components = options.sh_order < 0 ? 1 : shCoefficientCount(options.sh_order);
  base.tfar = options.max_distance ? *options.max_distance : kInfinity;
  base.dmax = options.obscurance_distance > 0.0f ? options.obscurance_distance
              : options.max_distance             ? *options.max_distance
                                                 : 0.1f * scene.diagonal();
  if (!(base.dmax > 0.0f)) base.dmax = 1.0f;
  return base;
}

}  // namespace

std::vector<float> computeTransfer(const RayScene& scene, const Mesh& full_resolution, const SurfacePoints& points,
                                   const TransferOptions& options, const ProgressCallback& progress) {
  validate(points, options);
  const std::span<const Vec3f> positions = points.positions;
  const std::span<const Vec3f> normals = points.normals;
  const int components = options.sh_order < 0 ? 1 : shCoefficientCount(options.sh_order);
  const int threads = resolveThreads(options.threads);
  Pass base = basePass(scene, options);
  const DirectionTable table(std::uint32_t(options.rays));
  base.table = &table;

  const int full_passes = options.obscurance ? 0 : options.bounces;
  const double total = double(positions.size()) + double(full_passes) * double(full_resolution.positions.size());
  double done = 0.0;
  auto span_of = [&](double n) { return total > 0.0 ? n / total : 1.0; };

  std::vector<float> previous;
  std::vector<Vec3f> computed_normals;
  if (full_passes > 0) {
    std::span<const Vec3f> full_normals = full_resolution.normals;
    if (full_resolution.normals.size() != full_resolution.positions.size()) {
      computed_normals = areaWeightedNormals(full_resolution);
      full_normals = computed_normals;
    }
    for (int b = 0; b < full_passes; ++b) {
      std::vector<float> current(full_resolution.positions.size() * std::size_t(components));
      Pass pass = base;
      pass.positions = full_resolution.positions;
      pass.normals = full_normals;
      pass.index_ids = true;
      pass.previous = previous;
      pass.has_previous = b > 0;
      pass.out = &current;
      const double n = double(full_resolution.positions.size());
      if (!runPass(pass, threads, progress, span_of(done), span_of(done + n))) return {};
      done += n;
      previous = std::move(current);
    }
  }
  std::vector<float> result(positions.size() * std::size_t(components));
  Pass pass = base;
  pass.positions = positions;
  pass.normals = normals;
  pass.ids = points.ids;
  pass.previous = previous;
  pass.has_previous = full_passes > 0;
  pass.out = &result;
  if (!runPass(pass, threads, progress, span_of(done), 1.0)) return {};
  return result;
}

std::vector<float> shadePass(const RayScene& scene, const SurfacePoints& points, const TransferOptions& options,
                             std::span<const float> previous, const ProgressCallback& progress) {
  validate(points, options);
  Pass pass = basePass(scene, options);
  const DirectionTable table(std::uint32_t(options.rays));
  pass.table = &table;
  std::vector<float> result(points.positions.size() * std::size_t(pass.components));
  pass.positions = points.positions;
  pass.normals = points.normals;
  pass.ids = points.ids;
  pass.previous = previous;
  pass.has_previous = !previous.empty() && !options.obscurance;
  pass.out = &result;
  if (!runPass(pass, resolveThreads(options.threads), progress, 0.0, 1.0)) return {};
  return result;
}

void pointRays(const RayScene& scene, const Vec3f& position, const Vec3f& normal, std::uint64_t id,
               const TransferOptions& options, std::vector<Ray>& rays) {
  rays.clear();
  if (!std::isfinite(position[0]) || !std::isfinite(position[1]) || !std::isfinite(position[2])) return;
  const DirectionTable table(std::uint32_t(options.rays));
  std::vector<Vec3f> directions;
  Vec3f origin;
  float tnear = 0.0f;
  buildPointDirections(scene, table, position, normal, vertexIdHash(id, options.seed), directions, origin, tnear);
  const float tfar = options.max_distance ? *options.max_distance : kInfinity;
  for (const Vec3f& d : directions) rays.push_back(Ray{origin, d, tnear, tfar});
}

std::vector<float> computeAmbientOcclusion(const RayScene& scene, const Mesh& full_resolution,
                                           const SurfacePoints& points, TransferOptions options,
                                           const ProgressCallback& progress) {
  options.sh_order = -1;
  return computeTransfer(scene, full_resolution, points, options, progress);
}

}  // namespace patina::bake::lighting
