// EmbreeScene: see embree_scene.h.
#include "raycast/embree_scene.h"

#include <stdexcept>
#include <string>
#include <utility>

#include "raycast/ray_scene.h"

namespace patina::bake {
namespace {

void throwIfError(RTCDevice device, const char* owner, const char* what) {
  const RTCError error = rtcGetDeviceError(device);
  if (error != RTC_ERROR_NONE) {
    throw std::runtime_error(std::string(owner) + ": " + what + " failed (Embree error " +
                             std::to_string(static_cast<int>(error)) + ")");
  }
}

}  // namespace

EmbreeScene::EmbreeScene(const char* owner, std::span<const Vec3f> padded_vertices, std::span<const Triangle> triangles,
                         const EmbreeSceneOptions& options) {
  static_assert(sizeof(Vec3f) == 12 && sizeof(Triangle) == 12, "Embree shares these buffers");
  const std::string config = options.threads > 0 ? "threads=" + std::to_string(options.threads) : std::string();
  device_ = rtcNewDevice(config.empty() ? nullptr : config.c_str());
  if (device_ == nullptr) {
    throw std::runtime_error(std::string(owner) + ": rtcNewDevice failed (Embree error " +
                             std::to_string(static_cast<int>(rtcGetDeviceError(nullptr))) + ")");
  }
  try {
    scene_ = rtcNewScene(device_);
    throwIfError(device_, owner, "rtcNewScene");
    int flags = RTC_SCENE_FLAG_NONE;
    if (options.robust) flags |= RTC_SCENE_FLAG_ROBUST;
    if (options.compact) flags |= RTC_SCENE_FLAG_COMPACT;
    rtcSetSceneFlags(scene_, static_cast<RTCSceneFlags>(flags));
    rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_MEDIUM);
    if (!triangles.empty()) {
      if (padded_vertices.empty()) throw std::invalid_argument(std::string(owner) + ": triangles without vertices");
      RTCGeometry geometry = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
      throwIfError(device_, owner, "rtcNewGeometry");
      // Embree only reads shared buffers.
      rtcSetSharedGeometryBuffer(
          geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
          const_cast<Vec3f*>(padded_vertices.data()),  // NOLINT(cppcoreguidelines-pro-type-const-cast): read only
          0, sizeof(Vec3f), padded_vertices.size() - 1);
      rtcSetSharedGeometryBuffer(
          geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
          const_cast<Triangle*>(triangles.data()),  // NOLINT(cppcoreguidelines-pro-type-const-cast): read only
          0, sizeof(Triangle), triangles.size());
      rtcCommitGeometry(geometry);
      rtcAttachGeometry(scene_, geometry);
      rtcReleaseGeometry(geometry);
      throwIfError(device_, owner, "rtcSetSharedGeometryBuffer");
    }
    {
      ScopedFlushDenormals ftz;
      rtcCommitScene(scene_);
    }
    throwIfError(device_, owner, "rtcCommitScene");
  } catch (...) {
    release();
    throw;
  }
}

EmbreeScene::~EmbreeScene() { release(); }

EmbreeScene::EmbreeScene(EmbreeScene&& other) noexcept
    : device_(std::exchange(other.device_, nullptr)), scene_(std::exchange(other.scene_, nullptr)) {}

EmbreeScene& EmbreeScene::operator=(EmbreeScene&& other) noexcept {
  if (this != &other) {
    release();
    device_ = std::exchange(other.device_, nullptr);
    scene_ = std::exchange(other.scene_, nullptr);
  }
  return *this;
}

void EmbreeScene::release() {
  if (scene_ != nullptr) rtcReleaseScene(scene_);
  if (device_ != nullptr) rtcReleaseDevice(device_);
  scene_ = nullptr;
  device_ = nullptr;
}

}  // namespace patina::bake
