// Per-point sun visibility over the day (thesis §5.4.1 / §5.5.1): bit i of a point's mask is 1
// when, at time step i, the sun is above the horizon, the point's normal faces it (n.s > 0) and
// a shadow ray from the point towards the sun reaches the sky unoccluded (one ray per step: the
// sun is treated as a directional light, its 0.53 deg disc as a point — a penumbra is not
// resolved). Masks are `words` = ceil(steps / 32) uint32 per point, bit i in word i / 32 at
// position i % 32 (least significant first); unused high bits are 0.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "mesh/mesh.h"
#include "raycast/ray_scene.h"

namespace patina::bake::sun {

struct SunStepDirection {
  Vec3f direction{0, 0, 1};  // unit, towards the sun, mesh frame
  bool up = false;           // the sun is above the horizon at this step
};

inline constexpr int sunMaskWords(int steps) { return (steps + 31) / 32; }

// Masks for `positions` (mesh frame) with unit `normals` (a zero or non-finite normal faces
// nothing: all bits 0). Shadow rays start at scene.offsetOrigin(p, n) and are unbounded.
// `threads` 0 = hardware threads. `progress(fraction)` is called from one thread and returns
// false to cancel, in which case the result is empty. Deterministic: independent of threads.
std::vector<std::uint32_t> computeSunMasks(const RayScene& scene, std::span<const Vec3f> positions,
                                           std::span<const Vec3f> normals, std::span<const SunStepDirection> steps,
                                           int threads = 0, const std::function<bool(double)>& progress = {});

}  // namespace patina::bake::sun
