#include "raycast/shared_ray_scene.h"

#include <algorithm>
#include <cstring>
#include <iterator>
#include <map>
#include <mutex>

namespace patina::bake {
namespace {

struct Entry {
  std::uint64_t fingerprint = 0;
  std::shared_ptr<const RayScene> scene;
};

std::mutex& cacheMutex() {
  static std::mutex mutex;
  return mutex;
}

std::map<const Mesh*, Entry>& cache() {
  static std::map<const Mesh*, Entry> entries;
  return entries;
}

std::uint64_t mix(std::uint64_t h, std::uint64_t v) {
  h ^= v + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
  return h;
}

// Sizes plus up to 257 sampled vertices and triangles: cheap, and different for another mesh.
std::uint64_t fingerprintOf(const Mesh& mesh) {
  std::uint64_t h = mix(mesh.positions.size(), mesh.triangles.size());
  const std::size_t nv = mesh.positions.size(), nt = mesh.triangles.size();
  for (std::size_t s = 0; s <= 256; ++s) {
    if (nv > 0) {
      const Vec3f& p = mesh.positions[(nv - 1) * s / 256];
      std::uint32_t bits[3];
      std::memcpy(bits, p.data(), sizeof bits);
      for (const std::uint32_t b : bits) h = mix(h, b);
    }
    if (nt > 0) {
      const Triangle& t = mesh.triangles[(nt - 1) * s / 256];
      for (const std::uint32_t i : t) h = mix(h, i);
    }
  }
  return h;
}

}  // namespace

std::shared_ptr<const RayScene> sharedRayScene(const Mesh& mesh) {
  const std::uint64_t fingerprint = fingerprintOf(mesh);
  std::lock_guard<std::mutex> lock(cacheMutex());
  // At most one cached scene: a bake that failed before its last tracing stage (and so never
  // released) costs memory only until the next bake asks for its own scene. Holders of the
  // evicted shared_ptr keep theirs.
  for (auto it = cache().begin(); it != cache().end();) {
    it = it->first == &mesh ? std::next(it) : cache().erase(it);
  }
  Entry& entry = cache()[&mesh];
  if (!entry.scene || entry.fingerprint != fingerprint) {
    RaySceneOptions options;
    options.compact = mesh.triangleCount() > kCompactTriangles;
    entry.scene.reset();
    entry.scene = std::make_shared<const RayScene>(mesh, options);
    entry.fingerprint = fingerprint;
  }
  return entry.scene;
}

void releaseSharedRayScene(const Mesh& mesh) {
  std::lock_guard<std::mutex> lock(cacheMutex());
  cache().erase(&mesh);
}

}  // namespace patina::bake
