// One Embree 3 BVH over a print's surface, traced with parallel rays in packets of 16
// (rtcIntersect16: the rays of a 4 x 4 block of samples share a direction and neighbouring
// origins, the coherent case packets are made for). Coordinates are those of the PrintSurface
// (relative to the index origin). After construction every const member is thread-safe.
#pragma once

#include <embree3/rtcore.h>

#include <array>
#include <cstdint>
#include <memory>

#include "print/print_surface.h"

namespace patina::bake {

inline constexpr int kPacketSize = 16;

// 16 rays of one direction in Embree's own layout, so the caller writes each ray's fields once
// where rtcIntersect16 reads them (no copy in or out). Set up once with preparePacket (direction,
// time, mask, id, flags); then per trace the caller writes `valid` (-1: trace, 0: skip) and, for
// the valid rays, rays.ray.org_x/y/z, tnear and tfar. After intersect16, ray i hit where
// rays.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID: its distance in rays.ray.tfar[i], its triangle
// in rays.hit.primID[i], barycentrics in rays.hit.u/v[i]. A skipped ray never hits.
struct OrthoPacket {
  alignas(64) RTCRayHit16 rays;
  alignas(64) std::array<int, kPacketSize> valid{};
};

// Fills the fields every trace of `packet` shares.
void preparePacket(OrthoPacket& packet, const std::array<float, 3>& direction);

class OrthoScene {
 public:
  // Builds the BVH (robust, medium quality) on up to `threads` threads (0: all). Throws
  // std::runtime_error with Embree's error code when the device or the build fails.
  OrthoScene(const PrintSurface& surface, int threads);
  ~OrthoScene();
  OrthoScene(const OrthoScene&) = delete;
  OrthoScene& operator=(const OrthoScene&) = delete;

  // The closest hits of the packet's valid rays (rtcIntersect16, coherent).
  void intersect16(OrthoPacket& packet) const;
  // The same rays one at a time (rtcIntersect1 with the coherent flag): the benchmark's baseline.
  void intersect1Each(OrthoPacket& packet) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace patina::bake
