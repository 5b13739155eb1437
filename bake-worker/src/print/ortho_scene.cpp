// The print's Embree scene: see ortho_scene.h. Built by EmbreeScene (raycast/embree_scene.h),
// the same choices as every tracer; FTZ/DAZ in every tracing thread.
#include "print/ortho_scene.h"

#include <embree3/rtcore.h>

#include <optional>
#include <vector>

#include "raycast/embree_scene.h"
#include "raycast/ray_scene.h"

namespace patina::bake {

struct OrthoScene::Impl {
  std::vector<Vec3f> vertices;  // + Embree's padding vertex; Embree shares them
  std::optional<EmbreeScene> embree;
  RTCScene scene = nullptr;
};

OrthoScene::OrthoScene(const PrintSurface& surface, int threads) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  s.vertices = surface.positions;
  padForEmbree(s.vertices);
  // The surface's triangles are shared too: it outlives the scene (print_renderer.h).
  s.embree.emplace("print", s.vertices, surface.triangles, EmbreeSceneOptions{.robust = true, .threads = threads});
  s.scene = s.embree->scene();
}

OrthoScene::~OrthoScene() = default;

void OrthoScene::intersect16(const OrthoPacket& packet, const std::array<float, 3>& direction, OrthoHits& hits) const {
  alignas(64) RTCRayHit16 rays;
  alignas(64) std::array<int, kPacketSize> valid{};
  for (int i = 0; i < kPacketSize; ++i) {
    valid[i] = packet.valid[i] ? -1 : 0;
    rays.ray.org_x[i] = packet.ox[i];
    rays.ray.org_y[i] = packet.oy[i];
    rays.ray.org_z[i] = packet.oz[i];
    rays.ray.dir_x[i] = direction[0];
    rays.ray.dir_y[i] = direction[1];
    rays.ray.dir_z[i] = direction[2];
    rays.ray.tnear[i] = packet.tnear[i];
    rays.ray.tfar[i] = packet.tfar[i];
    rays.ray.time[i] = 0.0f;
    rays.ray.mask[i] = 0xFFFFFFFFu;
    rays.ray.id[i] = unsigned(i);
    rays.ray.flags[i] = 0;
    rays.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    rays.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid.data(), impl_->scene, &context, &rays);
  for (int i = 0; i < kPacketSize; ++i) {
    hits.hit[i] = packet.valid[i] && rays.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID;
    if (!hits.hit[i]) continue;
    hits.t[i] = rays.ray.tfar[i];
    hits.u[i] = rays.hit.u[i];
    hits.v[i] = rays.hit.v[i];
    hits.triangle[i] = rays.hit.primID[i];
  }
}

void OrthoScene::intersect1Each(const OrthoPacket& packet, const std::array<float, 3>& direction,
                                OrthoHits& hits) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (int i = 0; i < kPacketSize; ++i) {
    hits.hit[i] = false;
    if (!packet.valid[i]) continue;
    RTCRayHit ray{};
    ray.ray.org_x = packet.ox[i];
    ray.ray.org_y = packet.oy[i];
    ray.ray.org_z = packet.oz[i];
    ray.ray.dir_x = direction[0];
    ray.ray.dir_y = direction[1];
    ray.ray.dir_z = direction[2];
    ray.ray.tnear = packet.tnear[i];
    ray.ray.tfar = packet.tfar[i];
    ray.ray.mask = 0xFFFFFFFFu;
    ray.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    ray.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &context, &ray);
    if (ray.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    hits.hit[i] = true;
    hits.t[i] = ray.ray.tfar;
    hits.u[i] = ray.hit.u;
    hits.v[i] = ray.hit.v;
    hits.triangle[i] = ray.hit.primID;
  }
}

}  // namespace patina::bake
