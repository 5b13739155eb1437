// Embree 3 scene of the full-resolution mesh. Notes that shaped it (docs/bake-notes.md):
// ROBUST + MEDIUM quality (robust turns HIGH into binned SAH anyway); no "set_affinity" (it pins
// every later thread to CPU 0); FTZ/DAZ in every tracing thread; positions re-centred in double
// so a far-from-zero mesh frame does not eat the float mantissa inside the BVH.
#include "raycast/ray_scene.h"

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "raycast/embree_scene.h"

namespace patina::bake {
namespace {

constexpr float kEpsilonEdgeFraction = 1e-4f;  // of the mean edge length
constexpr float kEpsilonUlps = 16.0f;          // of the point's largest coordinate
constexpr unsigned kStreamChunk = 256;         // rays per rtcOccluded1M / rtcIntersect1M call

float ulpOf(float magnitude) {
  const float a = std::fabs(magnitude);
  return std::nextafter(a, std::numeric_limits<float>::infinity()) - a;
}

// One Embree ray from an origin already in the scene's local (re-centred) frame.
inline void fillLocalRay(const float (&o)[3], const Vec3f& d, float tnear, float tfar, RTCRay& r) {
  r.org_x = o[0];
  r.org_y = o[1];
  r.org_z = o[2];
  r.tnear = tnear;
  r.dir_x = d[0];
  r.dir_y = d[1];
  r.dir_z = d[2];
  r.time = 0.0f;
  r.tfar = tfar;
  r.mask = 0xFFFFFFFFu;
  r.id = 0;
  r.flags = 0;
}

}  // namespace

struct RayScene::Impl {
  Vec3d centre{0.0, 0.0, 0.0};  // mesh-frame bounding-box centre; Embree sees p - centre
  std::vector<Vec3f> local;     // re-centred vertex positions + Embree's padding (Embree shares them)
  std::vector<Triangle> triangles;
  std::optional<EmbreeScene> embree;  // after the buffers it shares: released before them
  RTCScene scene = nullptr;
  Vec3d mesh_origin{0.0, 0.0, 0.0};
  float mean_edge = 0.0f;
  float diagonal = 0.0f;

  void toLocal(const Vec3f& p, float* out) const {
    for (int a = 0; a < 3; ++a) {
      out[a] = static_cast<float>(static_cast<double>(p[a]) - centre[a]);
    }
  }

  void fillRay(const Ray& ray, RTCRay& r) const {
    float o[3];
    toLocal(ray.origin, o);
    fillLocalRay(o, ray.direction, ray.tnear, ray.tfar, r);
  }

  std::shared_ptr<const RayScene> far;  // far field, traced beyond far_from
  float far_from = 0.0f;
  std::vector<std::uint32_t> vertex_ids;

  // This scene's own triangles only (the public queries add the far field).
  bool occluded(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const;
  RayHit intersect(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const;
  void occludedBatch(std::span<const Ray> rays, std::span<std::uint8_t> occluded_out) const;
  void intersectBatch(std::span<const Ray> rays, std::span<RayHit> hits_out) const;
  void occludedFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                   std::span<std::uint8_t> occluded_out) const;
  void intersectFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                    std::span<RayHit> hits_out) const;

  RayHit readHit(const RTCRayHit& rh) const {
    RayHit hit;
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return hit;
    hit.hit = true;
    hit.distance = rh.ray.tfar;
    hit.triangle = rh.hit.primID;
    hit.u = rh.hit.u;
    hit.v = rh.hit.v;
    const Triangle& t = triangles[hit.triangle];
    const Vec3f& a = local[t[0]];
    const Vec3f& b = local[t[1]];
    const Vec3f& c = local[t[2]];
    const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (len > 0.0) {
      hit.geometric_normal = {float(n[0] / len), float(n[1] / len), float(n[2] / len)};
    }
    return hit;
  }
};

RayScene::RayScene(const Mesh& mesh, const RaySceneOptions& options) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.mesh_origin = mesh.origin;
  const std::size_t n = mesh.positions.size();
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      if (mesh.triangles[i][c] >= n) {
        throw std::invalid_argument("RayScene: triangle " + std::to_string(i) + ": vertex index " +
                                    std::to_string(mesh.triangles[i][c]) + " out of range (" + std::to_string(n) +
                                    " vertices)");
      }
    }
  }

  Vec3d lo{std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity(),
           std::numeric_limits<double>::infinity()};
  Vec3d hi{-lo[0], -lo[1], -lo[2]};
  for (const Vec3f& p : mesh.positions) {
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], double(p[a]));
      hi[a] = std::max(hi[a], double(p[a]));
    }
  }
  if (options.frame) {
    s.centre = options.frame->centre;
    s.diagonal = options.frame->diagonal;
  } else if (n > 0) {
    double d2 = 0.0;
    for (int a = 0; a < 3; ++a) {
      s.centre[a] = 0.5 * (lo[a] + hi[a]);
      d2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
    }
    s.diagonal = float(std::sqrt(d2));
  }
  s.local.resize(n);
  for (std::size_t i = 0; i < n; ++i) s.toLocal(mesh.positions[i], s.local[i].data());
  s.triangles = mesh.triangles;

  if (!options.vertex_ids.empty() && options.vertex_ids.size() != n) {
    throw std::invalid_argument("RayScene: " + std::to_string(options.vertex_ids.size()) + " vertex ids for " +
                                std::to_string(n) + " vertices");
  }
  s.vertex_ids = options.vertex_ids;
  s.far = options.far_field;
  s.far_from = options.far_field_from;

  double edge_sum = 0.0;
  std::size_t edge_count = 0;
  for (const Triangle& t : options.frame ? std::span<const Triangle>() : std::span<const Triangle>(mesh.triangles)) {
    for (int e = 0; e < 3; ++e) {
      const Vec3f& a = mesh.positions[t[e]];
      const Vec3f& b = mesh.positions[t[(e + 1) % 3]];
      const double dx = double(a[0]) - b[0], dy = double(a[1]) - b[1], dz = double(a[2]) - b[2];
      const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
      if (len > 0.0 && std::isfinite(len)) {
        edge_sum += len;
        ++edge_count;
      }
    }
  }
  s.mean_edge = options.frame ? options.frame->mean_edge : edge_count > 0 ? float(edge_sum / double(edge_count)) : 0.0f;

  // Shared buffers: the copies kept for normals are the ones Embree reads (no duplicate).
  padForEmbree(s.local);
  s.embree.emplace("RayScene", s.local, s.triangles,
                   EmbreeSceneOptions{.robust = true, .compact = options.compact, .threads = options.build_threads});
  s.scene = s.embree->scene();
}

RayScene::~RayScene() = default;
RayScene::RayScene(RayScene&&) noexcept = default;
RayScene& RayScene::operator=(RayScene&&) noexcept = default;

bool RayScene::Impl::occluded(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay r;
  fillRay(Ray{origin, direction, tnear, tfar}, r);
  rtcOccluded1(scene, &context, &r);
  return r.tfar < 0.0f;  // Embree sets tfar to -inf on a hit
}

RayHit RayScene::Impl::intersect(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  fillRay(Ray{origin, direction, tnear, tfar}, rh.ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(scene, &context, &rh);
  return readHit(rh);
}

void RayScene::Impl::occludedBatch(std::span<const Ray> rays, std::span<std::uint8_t> occluded_out) const {
  ScopedFlushDenormals ftz;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay chunk[kStreamChunk];
  for (std::size_t start = 0; start < rays.size(); start += kStreamChunk) {
    const unsigned m = unsigned(std::min<std::size_t>(kStreamChunk, rays.size() - start));
    for (unsigned i = 0; i < m; ++i) fillRay(rays[start + i], chunk[i]);
    rtcOccluded1M(scene, &context, chunk, m, sizeof(RTCRay));
    for (unsigned i = 0; i < m; ++i) occluded_out[start + i] = chunk[i].tfar < 0.0f ? 1 : 0;
  }
}

void RayScene::Impl::intersectBatch(std::span<const Ray> rays, std::span<RayHit> hits_out) const {
  ScopedFlushDenormals ftz;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  std::vector<RTCRayHit> chunk(kStreamChunk);
  for (std::size_t start = 0; start < rays.size(); start += kStreamChunk) {
    const unsigned m = unsigned(std::min<std::size_t>(kStreamChunk, rays.size() - start));
    for (unsigned i = 0; i < m; ++i) {
      fillRay(rays[start + i], chunk[i].ray);
      chunk[i].hit.geomID = RTC_INVALID_GEOMETRY_ID;
      chunk[i].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(scene, &context, chunk.data(), m, sizeof(RTCRayHit));
    for (unsigned i = 0; i < m; ++i) hits_out[start + i] = readHit(chunk[i]);
  }
}

void RayScene::Impl::occludedFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                                 std::span<std::uint8_t> occluded_out) const {
  ScopedFlushDenormals ftz;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  float o[3];
  toLocal(origin, o);
  RTCRay chunk[kStreamChunk];
  for (std::size_t start = 0; start < directions.size(); start += kStreamChunk) {
    const unsigned m = unsigned(std::min<std::size_t>(kStreamChunk, directions.size() - start));
    for (unsigned i = 0; i < m; ++i) {
      fillLocalRay(o, directions[start + i], tnear, tfar, chunk[i]);
    }
    rtcOccluded1M(scene, &context, chunk, m, sizeof(RTCRay));
    for (unsigned i = 0; i < m; ++i) occluded_out[start + i] = chunk[i].tfar < 0.0f ? 1 : 0;
  }
}

void RayScene::Impl::intersectFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                                  std::span<RayHit> hits_out) const {
  ScopedFlushDenormals ftz;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  float o[3];
  toLocal(origin, o);
  std::vector<RTCRayHit> chunk(std::min<std::size_t>(kStreamChunk, directions.size()));
  for (std::size_t start = 0; start < directions.size(); start += kStreamChunk) {
    const unsigned m = unsigned(std::min<std::size_t>(kStreamChunk, directions.size() - start));
    for (unsigned i = 0; i < m; ++i) {
      fillLocalRay(o, directions[start + i], tnear, tfar, chunk[i].ray);
      chunk[i].hit.geomID = RTC_INVALID_GEOMETRY_ID;
      chunk[i].hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect1M(scene, &context, chunk.data(), m, sizeof(RTCRayHit));
    for (unsigned i = 0; i < m; ++i) hits_out[start + i] = readHit(chunk[i]);
  }
}

bool RayScene::occluded(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const {
  const Impl& s = *impl_;
  if (!s.far) return s.occluded(origin, direction, tnear, tfar);
  if (s.occluded(origin, direction, tnear, std::min(tfar, s.far_from))) return true;
  return tfar > s.far_from && s.far->occluded(origin, direction, std::max(tnear, s.far_from), tfar);
}

RayHit RayScene::intersect(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const {
  const Impl& s = *impl_;
  if (!s.far) return s.intersect(origin, direction, tnear, tfar);
  RayHit hit = s.intersect(origin, direction, tnear, std::min(tfar, s.far_from));
  if (hit.hit || !(tfar > s.far_from)) return hit;
  hit = s.far->intersect(origin, direction, std::max(tnear, s.far_from), tfar);
  if (hit.hit) hit.triangle += std::uint32_t(s.triangles.size());
  return hit;
}

void RayScene::occludedBatch(std::span<const Ray> rays, std::span<std::uint8_t> occluded_out) const {
  if (rays.size() != occluded_out.size()) {
    throw std::invalid_argument("RayScene::occludedBatch: " + std::to_string(rays.size()) + " rays but " +
                                std::to_string(occluded_out.size()) + " outputs");
  }
  const Impl& s = *impl_;
  if (!s.far) return s.occludedBatch(rays, occluded_out);
  std::vector<Ray> near(rays.begin(), rays.end());
  for (Ray& r : near) r.tfar = std::min(r.tfar, s.far_from);
  s.occludedBatch(near, occluded_out);
  std::vector<Ray> far;
  std::vector<std::size_t> which;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (occluded_out[i] || !(rays[i].tfar > s.far_from)) continue;
    far.push_back(rays[i]);
    far.back().tnear = std::max(rays[i].tnear, s.far_from);
    which.push_back(i);
  }
  std::vector<std::uint8_t> far_out(far.size());
  s.far->occludedBatch(far, far_out);
  for (std::size_t j = 0; j < which.size(); ++j) occluded_out[which[j]] = far_out[j];
}

void RayScene::intersectBatch(std::span<const Ray> rays, std::span<RayHit> hits_out) const {
  if (rays.size() != hits_out.size()) {
    throw std::invalid_argument("RayScene::intersectBatch: " + std::to_string(rays.size()) + " rays but " +
                                std::to_string(hits_out.size()) + " outputs");
  }
  const Impl& s = *impl_;
  if (!s.far) return s.intersectBatch(rays, hits_out);
  std::vector<Ray> near(rays.begin(), rays.end());
  for (Ray& r : near) r.tfar = std::min(r.tfar, s.far_from);
  s.intersectBatch(near, hits_out);
  std::vector<Ray> far;
  std::vector<std::size_t> which;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (hits_out[i].hit || !(rays[i].tfar > s.far_from)) continue;
    far.push_back(rays[i]);
    far.back().tnear = std::max(rays[i].tnear, s.far_from);
    which.push_back(i);
  }
  std::vector<RayHit> far_out(far.size());
  s.far->intersectBatch(far, far_out);
  for (std::size_t j = 0; j < which.size(); ++j) {
    hits_out[which[j]] = far_out[j];
    if (far_out[j].hit) hits_out[which[j]].triangle += std::uint32_t(s.triangles.size());
  }
}

void RayScene::occludedFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                           std::span<std::uint8_t> occluded_out) const {
  if (directions.size() != occluded_out.size()) {
    throw std::invalid_argument("RayScene::occludedFan: " + std::to_string(directions.size()) + " directions but " +
                                std::to_string(occluded_out.size()) + " outputs");
  }
  const Impl& s = *impl_;
  if (!s.far) return s.occludedFan(origin, directions, tnear, tfar, occluded_out);
  s.occludedFan(origin, directions, tnear, std::min(tfar, s.far_from), occluded_out);
  if (!(tfar > s.far_from)) return;
  thread_local std::vector<Vec3f> far;
  thread_local std::vector<std::uint32_t> which;
  thread_local std::vector<std::uint8_t> far_out;
  far.clear();
  which.clear();
  for (std::size_t i = 0; i < directions.size(); ++i) {
    if (occluded_out[i]) continue;
    far.push_back(directions[i]);
    which.push_back(std::uint32_t(i));
  }
  far_out.resize(far.size());
  s.far->occludedFan(origin, far, std::max(tnear, s.far_from), tfar, far_out);
  for (std::size_t j = 0; j < which.size(); ++j) occluded_out[which[j]] = far_out[j];
}

void RayScene::intersectFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                            std::span<RayHit> hits_out) const {
  if (directions.size() != hits_out.size()) {
    throw std::invalid_argument("RayScene::intersectFan: " + std::to_string(directions.size()) + " directions but " +
                                std::to_string(hits_out.size()) + " outputs");
  }
  const Impl& s = *impl_;
  if (!s.far) return s.intersectFan(origin, directions, tnear, tfar, hits_out);
  s.intersectFan(origin, directions, tnear, std::min(tfar, s.far_from), hits_out);
  if (!(tfar > s.far_from)) return;
  thread_local std::vector<Vec3f> far;
  thread_local std::vector<std::uint32_t> which;
  thread_local std::vector<RayHit> far_out;
  far.clear();
  which.clear();
  for (std::size_t i = 0; i < directions.size(); ++i) {
    if (hits_out[i].hit) continue;
    far.push_back(directions[i]);
    which.push_back(std::uint32_t(i));
  }
  far_out.resize(far.size());
  s.far->intersectFan(origin, far, std::max(tnear, s.far_from), tfar, far_out);
  for (std::size_t j = 0; j < which.size(); ++j) {
    hits_out[which[j]] = far_out[j];
    if (far_out[j].hit) hits_out[which[j]].triangle += std::uint32_t(s.triangles.size());
  }
}

float RayScene::rayEpsilon(const Vec3f& point) const {
  const float magnitude = std::max({std::fabs(point[0]), std::fabs(point[1]), std::fabs(point[2])});
  const float from_ulp = kEpsilonUlps * ulpOf(std::isfinite(magnitude) ? magnitude : 0.0f);
  const float from_model = kEpsilonEdgeFraction * impl_->mean_edge;
  return std::max(from_ulp, from_model);
}

Vec3f RayScene::offsetOrigin(const Vec3f& point, const Vec3f& unit_normal) const {
  const float eps = rayEpsilon(point);
  return {point[0] + unit_normal[0] * eps, point[1] + unit_normal[1] * eps, point[2] + unit_normal[2] * eps};
}

float RayScene::meanEdgeLength() const { return impl_->mean_edge; }
RaySceneFrame RayScene::frame() const { return {impl_->centre, impl_->mean_edge, impl_->diagonal}; }

std::array<std::uint32_t, 3> RayScene::triangleVertexIds(std::uint32_t triangle) const {
  const Impl& s = *impl_;
  if (triangle >= s.triangles.size()) {
    if (s.far && triangle - s.triangles.size() < s.far->triangleCount()) {
      return s.far->triangleVertexIds(std::uint32_t(triangle - s.triangles.size()));
    }
    throw std::out_of_range("RayScene::triangleVertexIds: triangle " + std::to_string(triangle) + " out of range");
  }
  const Triangle& t = s.triangles[triangle];
  if (s.vertex_ids.empty()) return {t[0], t[1], t[2]};
  return {s.vertex_ids[t[0]], s.vertex_ids[t[1]], s.vertex_ids[t[2]]};
}
float RayScene::diagonal() const { return impl_->diagonal; }
std::size_t RayScene::triangleCount() const { return impl_->triangles.size(); }
const Vec3d& RayScene::meshOrigin() const { return impl_->mesh_origin; }

ScopedFlushDenormals::ScopedFlushDenormals() : saved_csr_(_mm_getcsr()) {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

ScopedFlushDenormals::~ScopedFlushDenormals() { _mm_setcsr(saved_csr_); }

}  // namespace patina::bake
