// One Embree 3 device and scene over one triangle geometry, built the way every tracer here
// builds it (docs/bake-notes.md): ROBUST (+ COMPACT on request), MEDIUM quality, no
// "set_affinity" (it pins every later thread to CPU 0), FTZ/DAZ around the commit. RayScene
// (lighting and colour bakes), OrthoScene (prints) and the deviation bake's closest-point scene
// own one each and add their own queries on top.
#pragma once

#include <embree3/rtcore.h>

#include <cstddef>
#include <span>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake {

struct EmbreeSceneOptions {
  bool robust = true;
  bool compact = false;  // ~72 B/triangle and no build peak instead of ~84 B (+~135 B peak)
  int threads = 0;       // Embree threads for the build; 0 = all hardware threads
};

class EmbreeScene {
 public:
  // Builds the BVH over `vertices` and `triangles`, which Embree shares (no copy): both must
  // outlive the scene and stay unchanged. `vertices` must hold one spare element past the last
  // vertex (Embree reads vertex buffers with 16-byte loads): pass a vector padded with
  // padForEmbree(). Empty `triangles` give an empty scene that nothing hits. Throws
  // std::runtime_error "<owner>: <call> failed (Embree error N)" when the device or the build fails.
  EmbreeScene(const char* owner, std::span<const Vec3f> padded_vertices, std::span<const Triangle> triangles,
              const EmbreeSceneOptions& options = {});
  ~EmbreeScene();
  EmbreeScene(EmbreeScene&& other) noexcept;
  EmbreeScene& operator=(EmbreeScene&& other) noexcept;
  EmbreeScene(const EmbreeScene&) = delete;
  EmbreeScene& operator=(const EmbreeScene&) = delete;

  RTCScene scene() const { return scene_; }

 private:
  void release();
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
};

// Appends the spare vertex EmbreeScene needs; call once, after the last vertex.
inline void padForEmbree(std::vector<Vec3f>& vertices) { vertices.push_back({0.0f, 0.0f, 0.0f}); }

}  // namespace patina::bake
