// The multiresolution patch DAG (DESIGN.md "Multiresolution structure"): a Nexus-style batched
// multi-triangulation. The full-resolution triangles are partitioned into cells (<= 32K
// triangles); each cell becomes a finest-level node whose one patch points to the sink. Every
// node is simplified to about half with its border locked; the simplified triangles of all nodes
// of a level are repartitioned with shifted split planes into the next level's nodes, each split
// into patches by the finer node (child) its triangles came from; repeat until a level fits in
// one root of <= ~4K triangles.
//
// Rendering a node means drawing those of its patches whose child node is not selected; a
// selection ("cut") is valid when it contains every root and, with every node, all of that
// node's parents. Every valid cut is crack-free, because the simplifier never moves or removes a
// vertex on a cell border: the simplified output of a node has exactly that node's border.
//
// Vertices are never moved either (edge collapses onto existing vertices): every vertex of every
// node is a full-resolution input vertex, named by `source_vertices`. A bake stage may therefore
// compute a per-vertex value once per input vertex and scatter it to all nodes.
//
// Based on: Cignoni, Ganovelli, Gobbetti, Marton, Ponchio, Scopigno 2005, "Batched
// Multi Triangulation" (IEEE Visualization), and Ponchio's Nexus (nxsbuild).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/node_store.h"
#include "mesh/mesh.h"
#include "patina/protocol/status.h"

namespace patina::bake {

// Component type of a per-vertex attribute. Names in the index: "int8", "uint8", "int16",
// "uint16", "int32", "uint32", "float32".
enum class AttributeType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32 };

const char* attributeTypeName(AttributeType type);
std::size_t attributeTypeSize(AttributeType type);  // bytes per component

// A per-vertex attribute a bake stage attaches to a node, e.g. {"ao", kUint8, 1, ...,
// {"scale": 1/255}}. `data` holds node.vertexCount() * components values of `type`, vertex
// after vertex, little-endian. encodePatches writes it into each of the node's Draco patches as
// a GENERIC attribute (lossless: no Draco quantization) and lists it in the index `attributes`
// array as {"name","dracoId","type","components", ...encoding}. Every node of a model must carry
// the same attributes (same name, type, components, encoding), in the same order.
struct VertexAttribute {
  std::string name;  // unique per node; not "position" / "normal"
  AttributeType type = AttributeType::kUint8;
  int components = 1;  // 1..16
  std::vector<std::uint8_t> data;
  nlohmann::json encoding = nlohmann::json::object();  // merged into the index entry
};

inline constexpr std::uint32_t kSinkNode = 0xffffffffu;

// The triangles [triangle_begin, triangle_begin + triangle_count) of a node that replace the
// child node `child` (kSinkNode for full-resolution triangles: the finest level).
struct Patch {
  std::uint32_t child = kSinkNode;
  std::uint32_t triangle_begin = 0;
  std::uint32_t triangle_count = 0;
};

using Triangle16 = std::array<std::uint16_t, 3>;

struct PatchNode {
  std::uint32_t id = 0;  // index in PatchDag::nodes
  int level = 0;         // 0 = finest
  // Per-vertex data (<= 65,535 vertices). Positions are relative to the mesh origin, exactly the
  // input's floats; normals are unit (from the input, or area-weighted when the input has none);
  // colours are present when the input has them.
  std::vector<Vec3f> positions;
  std::vector<Vec3f> normals;
  std::vector<Rgba8> colors;
  std::vector<std::uint32_t> source_vertices;  // input vertex index of each vertex
  std::vector<Triangle16> triangles;           // grouped by patch, in `patches` order
  std::vector<Patch> patches;                  // sorted by child; the sink (if any) last
  std::vector<VertexAttribute> attributes;     // attached by bake stages
  // Geometric error in model units: a (sampled two-sided Hausdorff) bound on the distance between
  // this node's triangles and the full-resolution surface of its region. 0 for finest nodes.
  // Saturated: >= every child's error.
  double error = 0;
  // Bounding sphere {x, y, z, r} relative to the mesh origin, containing the node's vertices and
  // every child's sphere (saturated).
  std::array<double, 4> sphere{0, 0, 0, 0};
  std::vector<std::uint32_t> children;  // distinct non-sink children, ascending
  std::vector<std::uint32_t> parents;   // ascending
  // The node's vertex and triangle counts, set by the builder: they stay when the geometry above
  // is in the DAG's store and not loaded (PatchDag::geometry).
  std::uint32_t vertex_count = 0;
  std::uint32_t triangle_count = 0;

  std::size_t vertexCount() const { return positions.empty() ? vertex_count : positions.size(); }
  std::size_t triangleCount() const { return triangles.empty() ? triangle_count : triangles.size(); }
};

struct HierarchyOptions {
  std::uint32_t max_cell_triangles = 32768;  // per node
  std::uint32_t max_node_vertices = 65535;   // per node (16-bit indices)
  std::uint32_t root_triangles = 4096;       // stop when a level fits one node of this size
  double simplify_ratio = 0.5;               // target triangles / cell triangles per level
  // Edge-midpoint samples (0..3) per simplified triangle for the Hausdorff estimate, besides its
  // centroid; the removed vertices and the input centroids are always sampled.
  int error_samples = 1;
  int threads = 0;  // 0 = std::thread::hardware_concurrency()
  // Re-simplify a cell whose output has a triangle folded over (> 120 degrees from its region's
  // normal; meshoptimizer 0.18 folds on flat regions) and keep the try with the fewest folds.
  bool reject_folds = true;
  // Out-of-core build: each level's partition lives in temporary spill files in a private folder
  // made under `temp_dir` (empty: $TMPDIR, else /tmp) and removed when the build returns, fails
  // or is cancelled. The buildHierarchy stage uses the output file's folder.
  std::filesystem::path temp_dir;
  // Split planes are placed on at most this many sampled triangle centroids per level (16 B
  // each); a level with fewer triangles is partitioned exactly.
  std::uint32_t partition_samples = 1u << 20;
  // Memory for the per-cell write buffers of each (of up to 2) routing threads.
  std::size_t spill_buffer_bytes = std::size_t{24} << 20;
  // Streamed output (issue 20): each finished node's geometry goes to an anonymous file in
  // temp_dir (PatchDag::geometry) as soon as it is built, so the returned DAG holds only the
  // nodes' metadata; the bytes of every node are the same either way.
  bool spill_nodes = false;
  // Called once, on the calling thread, as soon as the build has read all it needs from the
  // input mesh (after the finest level is spilled, before any simplification): the caller may
  // free the mesh then; buildPatchDag does not touch it again.
  std::function<void()> on_input_released;
  // Progress in [0, 1]; return false from `cancelled` to keep going.
  std::function<void(double)> on_progress;
  std::function<bool()> cancelled;

  // The options that shape the DAG, as canonical JSON text: the bake cache's hierarchy key
  // (pipeline.cpp). Every field above that changes the result is in it; threads, temp_dir,
  // spill_buffer_bytes, spill_nodes and the callbacks are not (the build gives the same bytes whatever they are).
  std::string cacheKey() const;
};

struct HierarchyStats {
  std::uint64_t input_triangles = 0;
  std::uint64_t stored_triangles = 0;  // over all nodes
  std::uint64_t stored_vertices = 0;
  int levels = 0;
  std::vector<std::uint64_t> triangles_per_level;  // [0] = finest
  double seconds = 0;
  nlohmann::json toJson() const;
};

// Nodes are stored coarse to fine: the roots come first (node 0 is a root). A model has one root
// unless simplification stalls (e.g. thousands of open single-triangle components, whose borders
// are all locked); then every node of the last level is a root.
struct PatchDag {
  Vec3d origin{0, 0, 0};  // the mesh origin (world units)
  std::vector<PatchNode> nodes;
  std::vector<std::uint32_t> roots;
  HierarchyStats stats;
  bool has_colors = false;
  // Streamed form: when set, every node's positions, normals, colors, source_vertices and
  // triangles are its record in this store (encodeNodeGeometry) and empty in `nodes`, which then
  // hold the metadata (patches, counts, error, sphere, children, parents) and the attributes the
  // bake stages attached. forEachNode and loadGeometry load a node's geometry back.
  std::shared_ptr<RecordStore> geometry;
  // Bounds of the finest level's vertices (relative to origin), set by the builder; absent for a
  // DAG made by hand, when positionGridFor computes them from the nodes.
  std::optional<std::array<Vec3f, 2>> finest_bounds;

  bool streamed() const { return geometry != nullptr; }
  // Fills node's geometry from the store (a no-op for an in-memory DAG). Throws
  // std::runtime_error "node <id>: malformed geometry record" on a bad record.
  void loadGeometry(PatchNode& node) const;
  // Drops a node's loaded geometry again (a no-op for an in-memory DAG).
  void releaseGeometry(PatchNode& node) const;
};

// Builds the DAG of `mesh` (which must have >= 1 triangle and fewer than 2^32 vertices), out of
// core: each level's cells are spilled to temporary files and simplified a few at a time (one
// per thread), so the build's own working memory is bounded by a constant (cell buffers,
// centroid samples, one cell per thread) besides the finished nodes it returns; the input mesh
// is read only until on_input_released. Returns kIoError("buildHierarchy: cannot create a
// temporary folder in <dir>: <reason>") when the spill folder cannot be made,
// kFailedPrecondition("bake cancelled") when options.cancelled() says so; throws
// std::runtime_error on an internal failure or a spill I/O error (the folder is removed either way).
protocol::StatusOr<PatchDag> buildPatchDag(const Mesh& mesh, const HierarchyOptions& options = {});

// The finest level's input as plain arrays: a Mesh's vectors (viewOf), or the memory-mapped
// files of a streamed ingest (ingest/streamed_ply.h), so the build needs no whole Mesh in memory
// (issue 20 item 4). The build reads it only until on_input_released.
struct MeshView {
  Vec3d origin{0, 0, 0};
  const Vec3f* positions = nullptr;
  std::size_t vertex_count = 0;
  const Vec3f* normals = nullptr;  // nullptr: the area-weighted ones are computed
  const Rgba8* colors = nullptr;   // nullptr: no colours
  const Triangle* triangles = nullptr;
  std::size_t triangle_count = 0;
  // Called now and then (from several threads at once) while the arrays are read: the owner of
  // memory-mapped arrays drops their resident pages, which fault back in from the page cache
  // when read again, so file-backed RSS stays bounded. May be empty.
  std::function<void()> release_pages;
};
MeshView viewOf(const Mesh& mesh);
// The same build over a view: the bytes of the DAG are those of buildPatchDag(mesh) for the
// mesh the view shows.
protocol::StatusOr<PatchDag> buildPatchDag(const MeshView& input, const HierarchyOptions& options = {});

// Area-weighted unit vertex normals of `mesh` (accumulated in double); (0, 0, 1) for vertices
// no non-degenerate triangle uses. Used when the input has no normals.
// Computed for blocks of vertices at a time (a quarter of them, at least 4M), so the double sums
// take 6 bytes per vertex, not 24 (issue 20: ingest's peak).
std::vector<Vec3f> computeVertexNormals(const Mesh& mesh);
// The same with `block_vertices` per pass over the triangles; the result does not depend on it.
std::vector<Vec3f> computeVertexNormals(const Mesh& mesh, std::size_t block_vertices);
// The same over a view, handed out a block of vertices at a time: sink(first vertex, normals of
// [first, first + normals.size())), blocks in order; only one block is in memory at a time.
// Passes over the triangles skip runs of 4096 whose vertices all lie outside the block (the
// result does not change: a skipped triangle has no corner in it).
void computeVertexNormals(const MeshView& mesh, std::size_t block_vertices,
                          const std::function<void(std::size_t, const std::vector<Vec3f>&)>& sink);

// Calls visit(node) once for every node, on up to `threads` threads (0 = all cores); `visit` may
// change the node's `attributes` (nothing else) and must be thread-safe across nodes. For a
// streamed DAG the node's geometry is loaded for the call and dropped after it (one node per
// thread in memory).
void forEachNode(PatchDag& dag, const std::function<void(PatchNode&)>& visit, int threads = 0);

// The nodes to draw for a selection: `selected[id]` says whether node id is in the cut. Returns
// kInvalidArgument when the selection is not valid (a root missing, or a node selected without
// all its parents). For each selected node, the patches to draw are those whose child is the
// sink or not selected.
protocol::Status validateCut(const PatchDag& dag, const std::vector<bool>& selected);

}  // namespace patina::bake
