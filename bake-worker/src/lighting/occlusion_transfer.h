// Per-vertex lighting kernels over a RayScene (thesis ch. 4): ambient occlusion, obscurance,
// diffuse bounces, and spherical-harmonic directional occlusion (thesis 4.5.1, 5.5.2).
//
// All kernels are pure functions of (scene, full-resolution mesh, query points + normals,
// options): no globals, deterministic for a given input (directions depend only on each query
// vertex's position/normal bits and the seed, not on thread count or order). Positions are in
// the mesh frame (relative to Mesh::origin), as RayScene expects.
//
// Definitions (1 = fully open, unit sky, the hemisphere about the unit normal n):
//   AO(p)  = (1/pi) * integral V(p,w) (n.w) dw                       (V = 1 where w sees sky)
//   obscurance(p) = (1/pi) * integral rho(d(p,w)) (n.w) dw,  rho(d) = (1 - e^{-4 d/dmax}) /
//            (1 - e^{-4}) for d < dmax, 1 beyond (Zhukov et al. 1998 / Iones et al. 2003)
//   bounces: E_0 = AO; E_{b+1}(p) = AO(p) + albedo * (1/pi) * integral (1-V) E_b(hit) (n.w) dw,
//            E_b(hit) interpolated barycentrically from the full-resolution vertices (a gather
//            iteration, thesis 4.4). Irradiance under a unit sky divided by pi; stays in [0,1].
//   SH transfer: t_j(p) = (1/pi) * integral V(p,w) (n.w) Y_j(w) dw (+ the same bounce gather
//            per coefficient). For an environment with SH projection L_j = integral L Y_j dw,
//            the normalised irradiance is E(p) = sum_j L_j t_j; a unit sky (L_0 = 2 sqrt(pi))
//            gives E = AO.
// Estimator: k cosine-weighted low-discrepancy directions (hemisphere_sampling.h); AO is the
// mean visibility, error about 0.5/sqrt(k) at worst (iid bound), ~k^-0.75 measured.
// Ray origins: p + n * scene.rayEpsilon(p) (model-scaled, see ray_scene.h).
// Degenerate input: a query normal that is zero, non-finite or shorter than 1e-6 is replaced
// by a uniform-sphere estimate (AO = the fraction of open directions over the full sphere; SH:
// that fraction times Y00 and zeros); a non-finite position gives AO = 1 (nothing to trace).
// Every output is finite; AO-type outputs are in [0,1].
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "mesh/mesh.h"
#include "raycast/ray_scene.h"

namespace patina::bake::lighting {

struct TransferOptions {
  int rays = 128;                     // directions per vertex, >= 1
  std::optional<float> max_distance;  // world units, > 0: occluders farther count as open
  bool obscurance = false;            // distance-weighted; ignores `bounces`
  float obscurance_distance = 0.0f;   // dmax; 0 = max_distance, else 0.1 x scene diagonal
  int bounces = 0;                    // 0..3 diffuse bounces
  float albedo = 0.5f;                // diffuse reflectance used by the bounces, [0,1]
  int sh_order = -1;                  // -1: scalar AO; 1 or 2: SH transfer (4 or 9 values)
  int threads = 0;                    // 0 = hardware threads
  std::uint64_t seed = 0x5041544eu;   // changes every Cranley-Patterson shift
};

// The points to shade, in the mesh frame. `normals` has one entry per position (need not be
// unit: it is normalised). `ids`, when not empty, has one entry per position and names the
// point for its direction set (the stage passes the full-resolution vertex index, so a vertex
// gets the same directions in every node and when the model is moved or scaled); when empty the
// position and normal bits are hashed instead.
struct SurfacePoints {
  std::span<const Vec3f> positions;
  std::span<const Vec3f> normals;
  std::span<const std::uint64_t> ids;
};

// Progress in [0,1]; return false to cancel (the kernel then returns an empty vector).
using ProgressCallback = std::function<bool(double fraction)>;

// Per query point: 1 value (sh_order = -1) or shCoefficientCount(sh_order) values, interleaved
// point by point. `full_resolution` is the mesh the scene was built from (used for bounce interpolation; its
// normals are computed with areaWeightedNormals when absent). Throws std::invalid_argument on
// bad options or mismatched sizes.
std::vector<float> computeTransfer(const RayScene& scene, const Mesh& full_resolution, const SurfacePoints& points,
                                   const TransferOptions& options, const ProgressCallback& progress = {});

// One pass of computeTransfer over `points` alone (what a block of a blocked bake traces,
// block_tracing.h): the direct term when `previous` is empty, else the bounce gather with
// `previous` holding `components` values per vertex id (RayScene::triangleVertexIds: the
// full-resolution vertex index), the previous bounce of every vertex a hit can land on.
// computeTransfer(..) with bounces b equals b + 1 such passes over all full-resolution vertices
// (ids = indices) of which the last is taken at the query points. Obscurance ignores `previous`.
std::vector<float> shadePass(const RayScene& scene, const SurfacePoints& points, const TransferOptions& options,
                             std::span<const float> previous, const ProgressCallback& progress = {});

// Convenience: scalar AO / obscurance / bounced irradiance per point (sh_order forced to -1).
std::vector<float> computeAmbientOcclusion(const RayScene& scene, const Mesh& full_resolution,
                                           const SurfacePoints& points, TransferOptions options,
                                           const ProgressCallback& progress = {});

// The rays the first pass traces for one point named `id` (as in SurfacePoints::ids): for the
// speed benchmark's bare Embree loop over the very same rays. Empty for a non-finite position.
void pointRays(const RayScene& scene, const Vec3f& position, const Vec3f& normal, std::uint64_t id,
               const TransferOptions& options, std::vector<Ray>& rays);

// Area-weighted vertex normals computed in double; faces with area below 1e-12 x (longest
// edge)^2 are skipped (OpenMesh counts slivers fully, BAKE-NOTES). A vertex with no usable face
// gets (0,0,0).
std::vector<Vec3f> areaWeightedNormals(const Mesh& mesh);

// Number of rays a computeTransfer call traces (for rays/s metrics): points x rays x passes,
// where passes = 1 + bounces over the full-resolution vertices as needed.
std::uint64_t tracedRayCount(std::size_t query_points, std::size_t full_resolution_vertices,
                             const TransferOptions& options);

}  // namespace patina::bake::lighting
