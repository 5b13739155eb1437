// Based on: thesis §5.5.1 (one shadow ray per vertex and sun position, "any ray tracing
// implementation would work fine"); ray origins offset as BAKE-NOTES "Ray origins" says
// (RayScene::offsetOrigin). Rays of one point go out as one fan (RayScene::occludedFan).
#include "sun/sun_shadows.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace patina::bake::sun {
namespace {

constexpr std::size_t kBlock = 256;  // points per work item (spatial order is kept within one)

}  // namespace

std::vector<std::uint32_t> computeSunMasks(const RayScene& scene, std::span<const Vec3f> positions,
                                           std::span<const Vec3f> normals,
                                           std::span<const SunStepDirection> steps, int threads,
                                           const std::function<bool(double)>& progress) {
  if (normals.size() != positions.size()) {
    throw std::invalid_argument("computeSunMasks: " + std::to_string(normals.size()) + " normals for " +
                                std::to_string(positions.size()) + " points");
  }
  const int words = sunMaskWords(int(steps.size()));
  const std::size_t count = positions.size();
  std::vector<std::uint32_t> masks(count * std::size_t(words), 0u);
  if (count == 0 || steps.empty()) return masks;
  if (threads <= 0) threads = std::max(1, int(std::thread::hardware_concurrency()));

  const std::size_t blocks = (count + kBlock - 1) / kBlock;
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> cancelled{false};
  auto worker = [&](bool reports) {
    ScopedFlushDenormals ftz;
    std::vector<Vec3f> fan;
    std::vector<int> fan_step;
    std::vector<std::uint8_t> hit;
    fan.reserve(steps.size());
    fan_step.reserve(steps.size());
    for (;;) {
      if (cancelled.load(std::memory_order_relaxed)) return;
      const std::size_t b = next.fetch_add(1, std::memory_order_relaxed);
      if (b >= blocks) return;
      const std::size_t end = std::min(count, (b + 1) * kBlock);
      for (std::size_t p = b * kBlock; p < end; ++p) {
        const Vec3f& n = normals[p];
        const double len = std::sqrt(double(n[0]) * n[0] + double(n[1]) * n[1] + double(n[2]) * n[2]);
        if (!(len > 1e-12) || !std::isfinite(len)) continue;  // faces nothing: stays unlit
        const Vec3f un{float(n[0] / len), float(n[1] / len), float(n[2] / len)};
        fan.clear();
        fan_step.clear();
        for (std::size_t i = 0; i < steps.size(); ++i) {
          if (!steps[i].up) continue;
          const Vec3f& s = steps[i].direction;
          if (double(un[0]) * s[0] + double(un[1]) * s[1] + double(un[2]) * s[2] <= 0.0) continue;
          fan.push_back(s);
          fan_step.push_back(int(i));
        }
        if (fan.empty()) continue;
        hit.assign(fan.size(), 0);
        scene.occludedFan(scene.offsetOrigin(positions[p], un), fan, 0.0f, 3.0e38f, hit);
        std::uint32_t* mask = masks.data() + p * std::size_t(words);
        for (std::size_t k = 0; k < fan.size(); ++k) {
          if (!hit[k]) mask[fan_step[k] / 32] |= 1u << (fan_step[k] % 32);
        }
      }
      const std::size_t finished = done.fetch_add(1, std::memory_order_relaxed) + 1;
      if (reports && progress && finished % 16 == 0 && !progress(double(finished) / double(blocks))) {
        cancelled.store(true);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, false);
  worker(true);
  for (std::thread& t : pool) t.join();
  if (cancelled.load() || (progress && !progress(1.0))) return {};
  return masks;
}

}  // namespace patina::bake::sun
