// The print's Embree scene: see ortho_scene.h. Same build choices as raycast/ray_scene.cpp
// (ROBUST + MEDIUM, no affinity, FTZ/DAZ around the build and in every tracing thread).
#include "print/ortho_scene.h"

#include <embree3/rtcore.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "raycast/ray_scene.h"

namespace patina::bake {
namespace {

void throwIfError(RTCDevice device, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE) {
    throw std::runtime_error(std::string("print: Embree ") + what + " failed (error " +
                             std::to_string(static_cast<int>(error)) + ")");
  }
}

}  // namespace

struct OrthoScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Vec3f> vertices;  // + one padding vertex (Embree's 16-byte loads)
  ~Impl() {
    if (scene != nullptr) rtcReleaseScene(scene);
    if (device != nullptr) rtcReleaseDevice(device);
  }
};

OrthoScene::OrthoScene(const PrintSurface& surface, int threads) : impl_(std::make_unique<Impl>()) {
  Impl& s = *impl_;
  const std::string config = threads > 0 ? "threads=" + std::to_string(threads) : std::string();
  s.device = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (s.device == nullptr) throw std::runtime_error("print: rtcNewDevice failed");
  s.scene = rtcNewScene(s.device);
  throwIfError(s.device, "rtcNewScene");
  rtcSetSceneFlags(s.scene, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(s.scene, RTC_BUILD_QUALITY_MEDIUM);
  s.vertices = surface.positions;
  s.vertices.push_back({0.0f, 0.0f, 0.0f});
  RTCGeometry geometry = rtcNewGeometry(s.device, RTC_GEOMETRY_TYPE_TRIANGLE);
  throwIfError(s.device, "rtcNewGeometry");
  rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, s.vertices.data(), 0,
                             sizeof(Vec3f), surface.positions.size());
  // Embree only reads the index buffer; the surface outlives the scene (print_renderer.h).
  rtcSetSharedGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
      const_cast<Triangle*>(surface.triangles.data()),  // NOLINT(cppcoreguidelines-pro-type-const-cast): read only
      0, sizeof(Triangle), surface.triangles.size());
  throwIfError(s.device, "rtcSetSharedGeometryBuffer");
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(s.scene, geometry);
  rtcReleaseGeometry(geometry);
  {
    ScopedFlushDenormals ftz;
    rtcCommitScene(s.scene);
  }
  throwIfError(s.device, "rtcCommitScene");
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
    hits.ng[i] = {rays.hit.Ng_x[i], rays.hit.Ng_y[i], rays.hit.Ng_z[i]};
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
    hits.ng[i] = {ray.hit.Ng_x, ray.hit.Ng_y, ray.hit.Ng_z};
  }
}

}  // namespace patina::bake
