// The print's Embree scene: see ortho_scene.h. Built by EmbreeScene (raycast/embree_scene.h),
// the same choices as every tracer; FTZ/DAZ in every tracing thread.
#include "print/ortho_scene.h"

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

void preparePacket(OrthoPacket& packet, const std::array<float, 3>& direction) {
  RTCRay16& r = packet.rays.ray;
  for (int i = 0; i < kPacketSize; ++i) {
    packet.valid[i] = 0;
    r.org_x[i] = r.org_y[i] = r.org_z[i] = 0.0f;
    r.tnear[i] = 0.0f;
    r.tfar[i] = 0.0f;
    r.dir_x[i] = direction[0];
    r.dir_y[i] = direction[1];
    r.dir_z[i] = direction[2];
    r.time[i] = 0.0f;
    r.mask[i] = 0xFFFFFFFFu;
    r.id[i] = unsigned(i);
    r.flags[i] = 0;
    packet.rays.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    packet.rays.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
  }
}

void OrthoScene::intersect16(OrthoPacket& packet) const {
  // Embree writes the hit of a ray that hits and leaves the others: every lane starts as a miss.
  for (int i = 0; i < kPacketSize; ++i) packet.rays.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(packet.valid.data(), impl_->scene, &context, &packet.rays);
}

void OrthoScene::intersect1Each(OrthoPacket& packet) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  RTCRay16& r = packet.rays.ray;
  RTCHit16& h = packet.rays.hit;
  for (int i = 0; i < kPacketSize; ++i) {
    h.geomID[i] = RTC_INVALID_GEOMETRY_ID;
    if (packet.valid[i] == 0) continue;
    RTCRayHit ray{};
    ray.ray.org_x = r.org_x[i];
    ray.ray.org_y = r.org_y[i];
    ray.ray.org_z = r.org_z[i];
    ray.ray.dir_x = r.dir_x[i];
    ray.ray.dir_y = r.dir_y[i];
    ray.ray.dir_z = r.dir_z[i];
    ray.ray.tnear = r.tnear[i];
    ray.ray.tfar = r.tfar[i];
    ray.ray.mask = 0xFFFFFFFFu;
    ray.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    ray.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &context, &ray);
    if (ray.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    r.tfar[i] = ray.ray.tfar;
    h.u[i] = ray.hit.u;
    h.v[i] = ray.hit.v;
    h.primID[i] = ray.hit.primID;
    h.geomID[i] = ray.hit.geomID;
  }
}

}  // namespace patina::bake
