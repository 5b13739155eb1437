// Ray casting against the full-resolution mesh (a cross-team contract: the lighting bakes and
// the colour bake's depth/normal maps both trace through it).
//
// A RayScene is one Embree 3 BVH over a Mesh, built once per bake (robust build; compact mode on
// request). All coordinates in and out are in the mesh's own frame: positions relative to
// `Mesh::origin`, float, the same numbers as `Mesh::positions`. Internally the scene is
// re-centred on its bounding-box centre (computed in double), so a mesh whose float positions
// sit far from 0 still traces at the precision its coordinates have. After construction every
// const member is thread-safe: call from any number of threads at once. Each tracing thread
// should run with FTZ/DAZ on (ScopedFlushDenormals); the batch queries set it themselves.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake {

class RayScene;

// The numbers a scene's queries depend on besides its triangles: the re-centring point (mesh
// frame, double) and the model's mean edge and diagonal (rayEpsilon, obscurance's default
// distance). A block of a larger model (lighting/block_tracing.h) takes the whole model's, so a
// vertex gets the same ray origins in every block and in the single-BVH bake.
struct RaySceneFrame {
  Vec3d centre{0.0, 0.0, 0.0};
  float mean_edge = 0.0f;
  float diagonal = 0.0f;
};

struct RaySceneOptions {
  // COMPACT mode: ~72 B/triangle and no build peak instead of ~84 B (+~135 B peak), a few
  // percent slower traversal. Use for meshes whose BVH would not fit otherwise.
  bool compact = false;
  // Threads Embree may use for the BVH build; 0 = all hardware threads.
  int build_threads = 0;
  // The frame to use instead of the mesh's own (bounding-box centre, mean edge, diagonal).
  std::optional<RaySceneFrame> frame;
  // Per mesh vertex, the id triangleVertexIds reports (e.g. the full-resolution vertex a block's
  // vertex is); empty: the vertex index. Size must equal the vertex count (else invalid_argument).
  std::vector<std::uint32_t> vertex_ids;
  // Far field (lighting/block_tracing.h): every query traces this scene's triangles for t in
  // [tnear, min(tfar, far_field_from)] and, where that misses, `far_field` for t in
  // [max(tnear, far_field_from), tfar]. Hits on the far field report triangle index
  // triangleCount() + its own index. The far scene must be in the same mesh frame.
  std::shared_ptr<const RayScene> far_field;
  float far_field_from = 0.0f;
};

// One ray in the mesh frame. `direction` need not be unit length; distances are in units of
// |direction| (unit directions give world units). Hits at t outside [tnear, tfar] are ignored.
struct Ray {
  Vec3f origin{0.0f, 0.0f, 0.0f};
  Vec3f direction{0.0f, 0.0f, 1.0f};
  float tnear = 0.0f;
  float tfar = 3.0e38f;  // effectively unbounded
};

// Closest hit. When `hit` is false the other fields are unspecified (zero).
struct RayHit {
  bool hit = false;
  float distance = 0.0f;                     // ray parameter t of the hit
  std::uint32_t triangle = 0;                // index into Mesh::triangles
  float u = 0.0f, v = 0.0f;                  // barycentrics: point = (1-u-v)*v0 + u*v1 + v*v2
  Vec3f geometric_normal{0.0f, 0.0f, 0.0f};  // unit, (v1-v0)x(v2-v0) orientation (CCW front)
};

class RayScene {
 public:
  // Builds the BVH. Every triangle of `mesh` is inserted (degenerate ones never hit). Throws
  // std::invalid_argument naming the triangle when an index is out of range, and
  // std::runtime_error with Embree's message when the device or the build fails. The mesh is
  // copied; it need not outlive the scene.
  explicit RayScene(const Mesh& mesh, const RaySceneOptions& options = {});
  ~RayScene();
  RayScene(RayScene&&) noexcept;
  RayScene& operator=(RayScene&&) noexcept;
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;

  // True when any triangle is hit at t in [tnear, tfar] (either side of the triangle).
  bool occluded(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const;
  // Closest hit at t in [tnear, tfar].
  RayHit intersect(const Vec3f& origin, const Vec3f& direction, float tnear, float tfar) const;

  // Batch variants (Embree stream queries, rtcOccluded1M / rtcIntersect1M): same answers as the
  // single-ray calls, faster for many incoherent rays. `occluded_out[i]` is 1 or 0;
  // `hits_out.size()` / `occluded_out.size()` must equal `rays.size()` (else
  // std::invalid_argument). Callable from several threads on disjoint outputs.
  void occludedBatch(std::span<const Ray> rays, std::span<std::uint8_t> occluded_out) const;
  void intersectBatch(std::span<const Ray> rays, std::span<RayHit> hits_out) const;

  // Same-origin variants ("fans": the k rays of one vertex): rays origin + t * directions[i],
  // t in [tnear, tfar]; the origin is converted once. Same answers as the single-ray calls.
  void occludedFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                   std::span<std::uint8_t> occluded_out) const;
  void intersectFan(const Vec3f& origin, std::span<const Vec3f> directions, float tnear, float tfar,
                    std::span<RayHit> hits_out) const;

  // Offset for ray origins near `point` (mesh frame), in world units: the larger of a few float
  // ulps of |point| (the coordinates' own precision) and a fixed fraction of the mesh's
  // mean edge length (1e-4; so the result scales with the model and does not change when the model
  // is moved via Mesh::origin). Start secondary rays at `point + normal * rayEpsilon(point)`
  // (offsetOrigin) with tnear = 0, or at `point` with tnear = rayEpsilon(point) when no normal
  // is known.
  float rayEpsilon(const Vec3f& point) const;
  Vec3f offsetOrigin(const Vec3f& point, const Vec3f& unit_normal) const;

  // Mean edge length of the non-degenerate triangles (world units); 0 for an empty mesh (or the
  // frame's, when one was given).
  float meanEdgeLength() const;
  RaySceneFrame frame() const;
  // The ids (RaySceneOptions::vertex_ids, else indices) of the vertices of hit triangle
  // `triangle` (RayHit::triangle, far-field hits included). Throws std::out_of_range.
  std::array<std::uint32_t, 3> triangleVertexIds(std::uint32_t triangle) const;
  // Length of the bounding-box diagonal (world units); 0 for an empty mesh.
  float diagonal() const;
  std::size_t triangleCount() const;  // this scene's own triangles (not the far field's)
  const Vec3d& meshOrigin() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// RAII: sets flush-to-zero and denormals-are-zero for the calling thread (Embree's requirement
// for tracing threads) and restores the previous mode on destruction.
class ScopedFlushDenormals {
 public:
  ScopedFlushDenormals();
  ~ScopedFlushDenormals();
  ScopedFlushDenormals(const ScopedFlushDenormals&) = delete;
  ScopedFlushDenormals& operator=(const ScopedFlushDenormals&) = delete;

 private:
  unsigned int saved_csr_;
};

}  // namespace patina::bake
