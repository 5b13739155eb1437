// One RayScene per bake (issue 7: "one Embree 3 scene of the full-resolution mesh per bake,
// shared by all lighting stages"): the first stage that traces builds it, later stages of the
// same bake reuse it, and the last tracing stage releases it; at most one scene is cached. Keyed by the mesh object and
// a fingerprint of its contents, so a later bake whose BakeState lands at the same address never sees a stale scene.
// Thread-safe.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "raycast/ray_scene.h"

namespace patina::bake {

// The scene for `mesh`, built on first use (compact mode above kCompactTriangles triangles).
std::shared_ptr<const RayScene> sharedRayScene(const Mesh& mesh);
// Drops the cached scene for `mesh` (holders of the shared_ptr keep theirs alive).
void releaseSharedRayScene(const Mesh& mesh);

inline constexpr std::size_t kCompactTriangles = 20'000'000;

}  // namespace patina::bake
