// Based on: thesis §5.5.1 (one shadow ray per vertex and sun position, "any ray tracing
// implementation would work fine"); ray origins offset as BAKE-NOTES "Ray origins" says
// (RayScene::offsetOrigin). Rays of one point go out as one fan (RayScene::occludedFan).
#include "sun/sun_shadows.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>

#include "parallel_for.h"

namespace patina::bake::sun {
namespace {

constexpr std::size_t kBlock = 256;  // points per work item (spatial order is kept within one)

}  // namespace

std::vector<std::uint32_t> computeSunMasks(const RayScene& scene, std::span<const Vec3f> positions,
                                           std::span<const Vec3f> normals, std::span<const SunStepDirection> steps,
                                           int threads, const std::function<bool(double)>& progress) {
  if (normals.size() != positions.size()) {
    throw std::invalid_argument("computeSunMasks: " + std::to_string(normals.size()) + " normals for " +
                                std::to_string(positions.size()) + " points");
  }
  const int words = sunMaskWords(int(steps.size()));
  const std::size_t count = positions.size();
  std::vector<std::uint32_t> masks(count * std::size_t(words), 0u);
  if (count == 0 || steps.empty()) return masks;
  ParallelOptions options;
  options.threads = threads;
  options.grain = kBlock;
  options.progress_every = 16;
  options.progress = progress;
  struct Scratch {
    std::vector<Vec3f> fan;
    std::vector<int> fan_step;
    std::vector<std::uint8_t> hit;
  };
  std::vector<Scratch> scratches(parallelWorkers(count, options));
  const bool finished = parallelFor(count, options, [&](const ParallelChunk& chunk) {
    ScopedFlushDenormals ftz;
    Scratch& scratch = scratches[chunk.worker];
    for (std::size_t p = chunk.begin; p < chunk.end; ++p) {
      const Vec3f& n = normals[p];
      const double len = std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]);
      if (!(len > 1e-12) || !std::isfinite(len)) continue;  // faces nothing: stays unlit
      const Vec3f un{float(n[0] / len), float(n[1] / len), float(n[2] / len)};
      scratch.fan.clear();
      scratch.fan_step.clear();
      for (std::size_t i = 0; i < steps.size(); ++i) {
        if (!steps[i].up) continue;
        const Vec3f& s = steps[i].direction;
        if (double(un[0]) * s[0] + double(un[1]) * s[1] + double(un[2]) * s[2] <= 0.0) continue;
        scratch.fan.push_back(s);
        scratch.fan_step.push_back(int(i));
      }
      if (scratch.fan.empty()) continue;
      scratch.hit.assign(scratch.fan.size(), 0);
      scene.occludedFan(scene.offsetOrigin(positions[p], un), scratch.fan, 0.0f, 3.0e38f, scratch.hit);
      std::uint32_t* mask = masks.data() + p * std::size_t(words);
      for (std::size_t k = 0; k < scratch.fan.size(); ++k) {
        if (!scratch.hit[k]) mask[scratch.fan_step[k] / 32] |= 1u << (scratch.fan_step[k] % 32);
      }
    }
  });
  if (!finished || (progress && !progress(1.0))) return {};
  return masks;
}

}  // namespace patina::bake::sun
