// Bakes by blocks (issue 20 item 2): the tracing stages (AO, SH occlusion, sun shadows) shade
// the model a spatial block at a time instead of over one BVH of the whole full-resolution mesh.
//
// A block is a set of finest-level DAG nodes of at most `block_triangles` triangles, from a kd
// split of their sphere centres (compact boxes: the halo ring is small beside the block). Its rays see
//   * near field: the full-resolution triangles (of the finest nodes, loaded from the DAG's
//     node store, never from state.mesh) whose boxes meet the block's box grown by `halo`,
//     traced for t in [0, halo];
//   * far field: the triangles of one coarser DAG level (`far_level`, the whole model, one BVH
//     shared by all blocks), traced for t in [halo, tfar] where the near field missed.
// Each block's BVH is built, used and freed. Every full-resolution vertex a node uses is shaded
// once, by the first block whose finest nodes hold it, with the ids (full-resolution vertex
// index) and the ray frame (RaySceneFrame: centre, mean edge, diagonal) of the whole model, so
// its directions and ray origin are the single-BVH bake's and nothing depends on the thread
// count. Coarse nodes' vertices are full-resolution vertices (hierarchy.h), so they are covered.
//
// Error model (docs/benchmarks.md "Bakes by blocks"): the near field is exact; the far field
// differs from the surface by at most the level's node error e (hierarchy.h PatchNode::error),
// so a ray that leaves its surface at elevation a can only be misjudged beyond the halo if
// halo * sin(a) < e: under cosine weighting that is a fraction (e / halo)^2 of the rays, the
// worst-case AO bias. The halo is halo_factor x e (16: <= 0.4 %); with an AO maxDistance the
// halo is maxDistance and there is no far field (exact).
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "lighting/occlusion_transfer.h"
#include "raycast/ray_scene.h"

namespace patina::bake::lighting {

struct BlockSettings {
  // Finest-level triangles per block; 0 = the single-BVH bake over state.mesh.
  std::uint32_t block_triangles = 2'000'000;
  // Halo = halo_factor x the far level's largest node error.
  double halo_factor = 16.0;
  // The far field is the finest DAG level with at most this many triangles (and at most a
  // sixteenth of the finest level's); below that, the coarsest level.
  std::uint64_t far_triangles = 2'000'000;
  std::string cacheKey() const;
};

// The points of one block to shade (mesh frame): positions, unit normals and full-resolution
// vertex indices (ids); `block` is its index in the plan and `box` the box of the vertices of
// its own finest nodes (every triangle it owns lies inside).
struct BlockPoints {
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;
  std::vector<std::uint64_t> ids;
  std::size_t block = 0;
  std::array<Vec3f, 2> box{};
};

class BlockTracer {
 public:
  // Plans the blocks of `dag` (an in-memory or streamed DAG; one pass over the finest nodes'
  // geometry for the model frame). `max_distance`: the rays' tfar when bounded (AO maxDistance):
  // then the halo is that distance and no far field is built. Throws std::invalid_argument
  // for block_triangles == 0, halo_factor <= 0 or a DAG without finest nodes.
  BlockTracer(const PatchDag& dag, const BlockSettings& settings, std::optional<float> max_distance, int threads);
  ~BlockTracer();

  // For each block in order: builds its scene (near + far field), calls visit(scene, points,
  // progress) where `progress` maps the block's own fraction into the whole sweep's and returns
  // false to cancel, then frees the scene. Each vertex is in exactly one block's points.
  // Returns false when visit returned false.
  // With `empty_blocks`, a block whose vertices were all shaded by earlier blocks is visited
  // too (with no points): a depth map needs every block's triangles, not only new vertices.
  using Visit = std::function<bool(const RayScene&, const BlockPoints&, const std::function<bool(double)>& progress)>;
  bool forEachBlock(const Visit& visit, const std::function<bool(double)>& progress = {}, bool empty_blocks = false);
  // The same blocks and points (each vertex in exactly one block, the same one as forEachBlock
  // gives it) without building any scene: for passes that only read the points.
  bool forEachBlockPoints(const std::function<bool(const BlockPoints&)>& visit);

  // Points are the full-resolution vertices the finest nodes use; a point's rank is its index
  // among them in ascending vertex order (lighting/dag_vertices.h DagVertices order).
  std::size_t pointCount() const { return point_count_; }
  std::uint64_t pointRank(std::uint64_t id) const;

  // One past the largest full-resolution vertex index the finest nodes use.
  std::size_t vertexCount() const { return vertex_count_; }
  std::size_t blockCount() const { return blocks_.size(); }
  // BVH build seconds so far (far field + every block's near field).
  double buildSeconds() const { return build_seconds_; }
  // The plan and what the sweeps built, for a stage's report.
  nlohmann::json metrics() const;

 private:
  std::shared_ptr<const RayScene> farField();
  // The block's points (vertices not yet in `shaded`, which it marks), in block order.
  BlockPoints blockPoints(std::size_t b, std::vector<std::uint8_t>& shaded) const;
  const PatchDag& dag_;
  BlockSettings settings_;
  int threads_;
  RaySceneFrame frame_;
  std::vector<std::vector<std::uint32_t>> blocks_;  // finest node ids
  std::vector<std::array<Vec3f, 2>> block_boxes_;
  std::vector<std::uint32_t> finest_;
  std::vector<std::array<Vec3f, 2>> node_boxes_;  // per finest_ entry: its vertices' box
  std::size_t vertex_count_ = 0;
  std::vector<std::uint64_t> used_bits_;  // bit per vertex id: some finest node uses it
  std::vector<std::uint64_t> rank_base_;  // per word of used_bits_: used ids before it
  std::size_t point_count_ = 0;
  float halo_ = std::numeric_limits<float>::infinity();
  int far_level_ = -1;  // -1: no far field
  double far_error_ = 0;
  std::uint64_t far_triangle_count_ = 0;
  std::shared_ptr<const RayScene> far_;
  double build_seconds_ = 0;
  std::uint64_t largest_near_triangles_ = 0;
  std::uint64_t near_triangles_total_ = 0;
};

// The per-vertex values (indexed by full-resolution vertex, `components` each) for a node's
// vertices, in node order. Throws std::runtime_error when a vertex was never shaded (NaN).
std::vector<float> nodeValuesById(const PatchNode& node, std::span<const float> values, int components);

// computeTransfer by blocks: the value of every full-resolution vertex a finest node uses
// (indexed by vertex, `components` = 1 or shCoefficientCount(sh_order) each; NaN for vertices no
// node uses), with bounces as 1 + bounces sweeps over the blocks (shadePass). Empty when
// cancelled. `rays_traced` gets points x rays x sweeps.
std::vector<float> blockedTransfer(BlockTracer& tracer, const TransferOptions& options,
                                   const std::function<bool(double)>& progress, std::uint64_t& rays_traced);

}  // namespace patina::bake::lighting
