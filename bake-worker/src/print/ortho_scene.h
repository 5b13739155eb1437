// One Embree 3 BVH over a print's surface, traced with parallel rays in packets of 16
// (rtcIntersect16: the rays of a 4 x 4 block of samples share a direction and neighbouring
// origins, the coherent case packets are made for). Coordinates are those of the PrintSurface
// (relative to the index origin). After construction every const member is thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <memory>

#include "print/print_surface.h"

namespace patina::bake {

inline constexpr int kPacketSize = 16;

// 16 rays of one direction: origins and per-ray [tnear, tfar]; `valid[i]` false skips ray i.
struct OrthoPacket {
  alignas(64) std::array<float, kPacketSize> ox{}, oy{}, oz{}, tnear{}, tfar{};
  std::array<bool, kPacketSize> valid{};
};

struct OrthoHits {
  std::array<bool, kPacketSize> hit{};
  std::array<float, kPacketSize> t{}, u{}, v{};
  std::array<std::uint32_t, kPacketSize> triangle{};
};

class OrthoScene {
 public:
  // Builds the BVH (robust, medium quality) on up to `threads` threads (0: all). Throws
  // std::runtime_error with Embree's error code when the device or the build fails.
  OrthoScene(const PrintSurface& surface, int threads);
  ~OrthoScene();
  OrthoScene(const OrthoScene&) = delete;
  OrthoScene& operator=(const OrthoScene&) = delete;

  // The closest hits of the packet's rays along `direction` (rtcIntersect16).
  void intersect16(const OrthoPacket& packet, const std::array<float, 3>& direction, OrthoHits& hits) const;
  // The same rays one at a time (rtcIntersect1 with the coherent flag): the benchmark's baseline.
  void intersect1Each(const OrthoPacket& packet, const std::array<float, 3>& direction, OrthoHits& hits) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace patina::bake
