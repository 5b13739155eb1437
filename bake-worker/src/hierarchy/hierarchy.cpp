// Based on: Cignoni et al. 2005, "Batched Multi Triangulation" (§3: partition, simplify with
// locked borders, repartition with shifted boundaries), as realised in Ponchio's nxsbuild; the
// simplifier is meshoptimizer's quadric edge collapse with meshopt_SimplifyLockBorder
// (docs/benchmarks.md "Hierarchy and chunks" compares it with OpenMesh's decimater).
#include "hierarchy/hierarchy.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include <malloc.h>
#include <meshoptimizer.h>

#include "failpoint.h"
#include "hierarchy/cell_spill.h"
#include "hierarchy/triangle_distance.h"
#include "parallel_for.h"

namespace patina::bake {

const char* attributeTypeName(AttributeType type) {
  switch (type) {
    case AttributeType::kInt8: return "int8";
    case AttributeType::kUint8: return "uint8";
    case AttributeType::kInt16: return "int16";
    case AttributeType::kUint16: return "uint16";
    case AttributeType::kInt32: return "int32";
    case AttributeType::kUint32: return "uint32";
    case AttributeType::kFloat32: return "float32";
  }
  return "uint8";
}

std::size_t attributeTypeSize(AttributeType type) {
  switch (type) {
    case AttributeType::kInt8:
    case AttributeType::kUint8: return 1;
    case AttributeType::kInt16:
    case AttributeType::kUint16: return 2;
    case AttributeType::kInt32:
    case AttributeType::kUint32:
    case AttributeType::kFloat32: return 4;
  }
  return 1;
}

nlohmann::json HierarchyStats::toJson() const {
  return {{"inputTriangles", input_triangles},
          {"storedTriangles", stored_triangles},
          {"storedVertices", stored_vertices},
          {"storedOverInput", input_triangles ? static_cast<double>(stored_triangles) / input_triangles : 0.0},
          {"levels", levels},
          {"trianglesPerLevel", triangles_per_level},
          {"seconds", seconds}};
}

std::vector<Vec3f> computeVertexNormals(const Mesh& mesh) {
  // The double sums of a quarter of the vertices at a time (at least 4M vertices: one pass below
  // that): 6 bytes per vertex beside the result instead of 24, for four passes over the triangles.
  const std::size_t nv = mesh.positions.size();
  return computeVertexNormals(mesh, std::max<std::size_t>((nv + 3) / 4, std::size_t{1} << 22));
}

std::vector<Vec3f> computeVertexNormals(const Mesh& mesh, std::size_t block) {
  std::vector<Vec3f> normals(mesh.positions.size());
  computeVertexNormals(viewOf(mesh), block, [&](std::size_t lo, const std::vector<Vec3f>& part) {
    std::copy(part.begin(), part.end(), normals.begin() + static_cast<std::ptrdiff_t>(lo));
  });
  return normals;
}

void computeVertexNormals(const MeshView& mesh, std::size_t block,
                          const std::function<void(std::size_t, const std::vector<Vec3f>&)>& sink) {
  // Each vertex's sum gathers the same terms in the same order as a single pass would, so the
  // normals are bit for bit the same whatever the block.
  const std::size_t nv = mesh.vertex_count;
  const std::size_t nt = mesh.triangle_count;
  block = std::max<std::size_t>(block, 1);
  // The smallest and largest vertex of each run of kRun triangles: scans number vertices
  // coherently, so a block's pass visits few runs.
  constexpr std::size_t kRun = 4096;
  std::vector<std::array<std::uint32_t, 2>> run_range;
  if (nv > block) {
    run_range.resize((nt + kRun - 1) / kRun);
    for (std::size_t r = 0; r < run_range.size(); ++r) {
      std::uint32_t lo_v = 0xffffffffu, hi_v = 0;
      for (std::size_t i = r * kRun, e = std::min(nt, (r + 1) * kRun); i < e; ++i) {
        const Triangle& t = mesh.triangles[i];
        lo_v = std::min({lo_v, t[0], t[1], t[2]});
        hi_v = std::max({hi_v, t[0], t[1], t[2]});
      }
      run_range[r] = {lo_v, hi_v};
      if ((r & 0x3ff) == 0x3ff && mesh.release_pages) mesh.release_pages();
    }
  }
  std::vector<Vec3f> normals;
  std::vector<Vec3d> sum;
  for (std::size_t lo = 0; lo < nv; lo += block) {
    const std::size_t hi = std::min(nv, lo + block);
    sum.assign(hi - lo, Vec3d{0, 0, 0});
    for (std::size_t r = 0, runs = (nt + kRun - 1) / kRun; r < runs; ++r) {
      if (!run_range.empty() && (run_range[r][1] < lo || run_range[r][0] >= hi)) continue;
      if ((r & 0x3ff) == 0x3ff && mesh.release_pages) mesh.release_pages();
      for (std::size_t i = r * kRun, e = std::min(nt, (r + 1) * kRun); i < e; ++i) {
        const Triangle& t = mesh.triangles[i];
        if ((t[0] < lo || t[0] >= hi) && (t[1] < lo || t[1] >= hi) && (t[2] < lo || t[2] >= hi)) continue;
        const Vec3f& a = mesh.positions[t[0]];
        const Vec3f& b = mesh.positions[t[1]];
        const Vec3f& c = mesh.positions[t[2]];
        double ab[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
        double ac[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
        // Cross product = 2 * area * unit normal: area weighting for free.
        double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
        for (std::uint32_t v : t)
          if (v >= lo && v < hi)
            for (int k = 0; k < 3; ++k) sum[v - lo][k] += n[k];
      }
    }
    normals.resize(hi - lo);
    for (std::size_t i = lo; i < hi; ++i) {
      const Vec3d& s = sum[i - lo];
      double len = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
      if (len > 0 && std::isfinite(len)) {
        normals[i - lo] = {float(s[0] / len), float(s[1] / len), float(s[2] / len)};
      } else {
        normals[i - lo] = {0, 0, 1};
      }
    }
    sink(lo, normals);
  }
}

MeshView viewOf(const Mesh& mesh) {
  MeshView view;
  view.origin = mesh.origin;
  view.positions = mesh.positions.data();
  view.vertex_count = mesh.positions.size();
  view.normals = mesh.hasNormals() ? mesh.normals.data() : nullptr;
  view.colors = mesh.hasColors() ? mesh.colors.data() : nullptr;
  view.triangles = mesh.triangles.data();
  view.triangle_count = mesh.triangles.size();
  return view;
}

namespace {

struct StageCancelled {};

double hash01(std::uint64_t x) {
  // splitmix64 finaliser: a deterministic per-(level, path) number in [0, 1).
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  return static_cast<double>(x >> 11) * (1.0 / 9007199254740992.0);
}

// The split quantile of a KD node: the median on even levels; on odd levels a per-node quantile
// in [0.3, 0.7], so a level's cell borders cross the previous level's cells instead of repeating
// its borders (which are locked and would never be simplified).
double splitQuantile(int level, std::uint64_t path) {
  if (level % 2 == 0) return 0.5;
  return 0.3 + 0.4 * hash01((static_cast<std::uint64_t>(level) << 48) ^ path);
}

Vec3f centroid(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  return {(a[0] + b[0] + c[0]) / 3.0f, (a[1] + b[1] + c[1]) / 3.0f, (a[2] + b[2] + c[2]) / 3.0f};
}

int longestAxis(const std::vector<Vec3f>& points, const std::vector<std::uint32_t>& order, std::size_t b,
                std::size_t e) {
  float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::max()};
  float hi[3] = {-lo[0], -lo[1], -lo[2]};
  for (std::size_t i = b; i < e; ++i) {
    const Vec3f& c = points[order[i]];
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], c[k]);
      hi[k] = std::max(hi[k], c[k]);
    }
  }
  int axis = 0;
  for (int k = 1; k < 3; ++k)
    if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
  return axis;
}

// The KD partition of one level, placed on a sample of the level's triangle centroids (each
// sample stands for `weight` triangles): split while a node holds more than max_cell_triangles
// (estimated). A triangle goes to the leaf its centroid falls in. When the sample is the whole
// level (weight 1) the leaves hold exactly <= max_cell_triangles, up to ties at a split value;
// a leaf that ends up over a limit is split again in memory once its triangles are read back
// (splitCell), continuing the same path.
class KdPartition {
 public:
  struct Leaf {
    std::uint64_t path;
    int depth;
  };

  KdPartition() {
    nodes_.push_back({-1, 0, 0, 0, 0});
    leaves_.push_back({1, 0});
  }

  KdPartition(std::vector<Vec3f>& sample, double weight, int level, const HierarchyOptions& options) {
    std::vector<std::uint32_t> order(sample.size());
    for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    build(sample, order, 0, order.size(), 1, 0, weight, level, options);
    if (nodes_.empty()) {
      nodes_.push_back({-1, 0, 0, 0, 0});
      leaves_.push_back({1, 0});
    }
  }

  std::uint32_t cells() const { return static_cast<std::uint32_t>(leaves_.size()); }
  const Leaf& leaf(std::uint32_t cell) const { return leaves_[cell]; }

  std::uint32_t cellOf(const Vec3f& c) const {
    std::uint32_t i = 0;
    while (nodes_[i].axis >= 0) i = c[nodes_[i].axis] < nodes_[i].split ? nodes_[i].left : nodes_[i].right;
    return nodes_[i].cell;
  }

 private:
  struct Node {
    int axis;  // -1: leaf
    float split;
    std::uint32_t left, right, cell;
  };

  std::uint32_t build(std::vector<Vec3f>& sample, std::vector<std::uint32_t>& order, std::size_t b, std::size_t e,
                      std::uint64_t path, int depth, double weight, int level, const HierarchyOptions& options) {
    const std::size_t n = e - b;
    const std::uint32_t id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back({-1, 0, 0, 0, 0});
    if (n <= 1 || static_cast<double>(n) * weight <= options.max_cell_triangles || depth >= 40) {
      nodes_[id].cell = static_cast<std::uint32_t>(leaves_.size());
      leaves_.push_back({path, depth});
      return id;
    }
    const int axis = longestAxis(sample, order, b, e);
    const double q = splitQuantile(level, path);
    std::size_t m = b + std::clamp<std::size_t>(static_cast<std::size_t>(std::llround(q * n)), 1, n - 1);
    std::nth_element(order.begin() + b, order.begin() + m, order.begin() + e,
                     [&](std::uint32_t x, std::uint32_t y) { return sample[x][axis] < sample[y][axis]; });
    const float split = sample[order[m]][axis];
    std::uint32_t left = build(sample, order, b, m, path * 2, depth + 1, weight, level, options);
    std::uint32_t right = build(sample, order, m, e, path * 2 + 1, depth + 1, weight, level, options);
    nodes_[id] = {axis, split, left, right, 0};
    return id;
  }

  std::vector<Node> nodes_;
  std::vector<Leaf> leaves_;
};

// Splits a cell read back over a limit (too many triangles or distinct vertices) in memory,
// exactly (by triangle index), continuing the KD path of its leaf. Returns triangle index lists.
void splitCell(const spill::CellGeometry& cell, const std::vector<Vec3f>& centroids, std::vector<std::uint32_t>& order,
               std::size_t b, std::size_t e, std::uint64_t path, int level, const HierarchyOptions& options,
               std::vector<std::vector<std::uint32_t>>& out, std::vector<std::uint32_t>& stamp, std::uint32_t& mark) {
  const std::size_t n = e - b;
  bool fits = n <= 1 || n <= options.max_cell_triangles;
  if (fits && 3 * n > options.max_node_vertices) {
    ++mark;
    std::size_t distinct = 0;
    for (std::size_t i = b; i < e; ++i)
      for (std::uint32_t v : cell.triangles[order[i]].v)
        if (stamp[v] != mark) {
          stamp[v] = mark;
          ++distinct;
        }
    fits = n <= 1 || distinct <= options.max_node_vertices;
  }
  if (fits) {
    out.emplace_back(order.begin() + b, order.begin() + e);
    return;
  }
  const int axis = longestAxis(centroids, order, b, e);
  std::size_t m =
      b + std::clamp<std::size_t>(static_cast<std::size_t>(std::llround(splitQuantile(level, path) * n)), 1, n - 1);
  std::nth_element(order.begin() + b, order.begin() + m, order.begin() + e,
                   [&](std::uint32_t x, std::uint32_t y) { return centroids[x][axis] < centroids[y][axis]; });
  splitCell(cell, centroids, order, b, m, path * 2, level, options, out, stamp, mark);
  splitCell(cell, centroids, order, m, e, path * 2 + 1, level, options, out, stamp, mark);
}

struct NodeResult {
  PatchNode node;
  spill::Extent geometry;       // the node's record in the DAG's store (options.spill_nodes)
  std::array<Vec3f, 2> bounds;  // of the node's vertices
  spill::Extent output;         // the simplified triangles (one block of the level's output spill)
  std::uint64_t output_triangles = 0;
  double simplify_error = 0;  // sampled Hausdorff(output, node triangles)
};

struct CellResult {
  std::vector<NodeResult> nodes;  // usually one; more when the cell was split in memory
  std::vector<Vec3f> sample;      // centroids of sampled output triangles, for the next partition
};

using LocalTriangles = std::vector<std::array<std::uint32_t, 3>>;

std::array<double, 3> crossOf(const Vec3f& a, const Vec3f& b, const Vec3f& c) {
  const double ab[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
  const double ac[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
  return {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
}

// Simplified triangles folded over against their source region: normal more than 120 degrees
// from the sum of the full-resolution vertex normals (`region`) at its corners. (Between 90
// and 120 degrees occurs legitimately on creases and slivers of a scan, where the averaged
// vertex normals stand for neither side; a fold turns a triangle by ~180.) Zero-area triangles
// have no facing and are not counted.
std::size_t countFlips(const std::vector<Vec3f>& positions, const std::vector<std::array<double, 3>>& region,
                       const LocalTriangles& tris) {
  std::size_t flips = 0;
  for (const auto& t : tris) {
    const auto n = crossOf(positions[t[0]], positions[t[1]], positions[t[2]]);
    double d = 0, nn = 0, rr = 0;
    for (int k = 0; k < 3; ++k) {
      const double r = region[t[0]][k] + region[t[1]][k] + region[t[2]][k];
      d += n[k] * r;
      nn += n[k] * n[k];
      rr += r * r;
    }
    if (d < 0 && d * d > 0.25 * nn * rr) ++flips;
  }
  return flips;
}

LocalTriangles meshoptSimplify(const std::vector<Vec3f>& positions, const LocalTriangles& tris,
                               std::size_t target_triangles) {
  const std::size_t index_count = tris.size() * 3;
  std::vector<unsigned int> destination(index_count);
  float relative_error = 0;
  const std::size_t out_count =
      meshopt_simplify(destination.data(), &tris[0][0], index_count, &positions[0][0], positions.size(), sizeof(Vec3f),
                       std::max<std::size_t>(target_triangles, 1) * 3, std::numeric_limits<float>::max(),
                       meshopt_SimplifyLockBorder, &relative_error);
  LocalTriangles out(out_count / 3);
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = {destination[3 * i], destination[3 * i + 1], destination[3 * i + 2]};
  return out;
}

// Which of `tris` are folded (see countFlips), as a flag per triangle.
std::vector<bool> foldedTriangles(const std::vector<Vec3f>& positions, const std::vector<std::array<double, 3>>& region,
                                  const LocalTriangles& tris) {
  std::vector<bool> folded(tris.size(), false);
  for (std::size_t i = 0; i < tris.size(); ++i) folded[i] = countFlips(positions, region, {tris[i]}) > 0;
  return folded;
}

// meshoptimizer's quadric edge collapse to about half with the border locked, without folded
// triangles. meshoptimizer 0.18 rejects a collapse that flips a triangle, but its test passes
// zero-area triangles (their normal is zero), so on flat regions (and on slivers of a scan) it
// collapses through degenerate triangles and can fold others over, an in-plane displacement
// the error then reports. It has no per-vertex lock, but it locks borders: when the output has
// folded triangles, the input triangles around their corners (1-ring) are frozen, i.e. kept at
// full resolution and left out of the simplifier's input, whose border (locked) then runs
// around them, and the rest is simplified again to the remaining target. The folded corners are
// then not in the simplified part at all, so that fold cannot come back; up to 4 rounds, each
// freezing the rings of the folds it found. Returns the simplified triangles (empty when none).
LocalTriangles simplifyCell(const std::vector<Vec3f>& positions, const std::vector<Vec3f>& normals,
                            const LocalTriangles& tris, const HierarchyOptions& options) {
  const std::size_t target = static_cast<std::size_t>(std::llround(options.simplify_ratio * tris.size()));
  LocalTriangles out = meshoptSimplify(positions, tris, target);
  if (out.empty() || !options.reject_folds) return out;
  // The region normal at a vertex: its full-resolution normal (every vertex is an input vertex).
  std::vector<std::array<double, 3>> region(positions.size());
  for (std::size_t v = 0; v < positions.size(); ++v) region[v] = {normals[v][0], normals[v][1], normals[v][2]};
  std::vector<bool> folded = foldedTriangles(positions, region, out);
  if (std::find(folded.begin(), folded.end(), true) == folded.end()) return out;

  std::vector<bool> frozen_vertex(positions.size(), false);  // corners whose 1-ring is frozen
  for (int round = 0; round < 4; ++round) {
    for (std::size_t i = 0; i < out.size(); ++i)
      if (folded[i])
        for (std::uint32_t v : out[i]) frozen_vertex[v] = true;
    LocalTriangles frozen, rest;
    for (const auto& t : tris)
      (frozen_vertex[t[0]] || frozen_vertex[t[1]] || frozen_vertex[t[2]] ? frozen : rest).push_back(t);
    LocalTriangles simplified;
    if (!rest.empty()) {
      const std::size_t rest_target = target > frozen.size() ? target - frozen.size() : rest.size() / 2;
      simplified = meshoptSimplify(positions, rest, std::max<std::size_t>(rest_target, 1));
      if (simplified.empty()) simplified = rest;
    }
    folded = foldedTriangles(positions, region, simplified);
    out = std::move(frozen);
    out.insert(out.end(), simplified.begin(), simplified.end());
    folded.insert(folded.begin(), out.size() - simplified.size(), false);  // frozen: input triangles
    if (std::find(folded.begin(), folded.end(), true) == folded.end()) break;
  }
  return out;
}

// One node from the cell triangles `subset` (indices into cell.triangles): its vertices, its
// triangles grouped by source, and, unless `simplify` is false, its simplification to about
// half with the border locked, written to `output` as one block.
NodeResult processNode(const spill::CellGeometry& cell, std::vector<std::uint32_t> subset, int level, bool simplify,
                       bool colors, const HierarchyOptions& options, spill::File* output, std::size_t sample_stride,
                       std::vector<Vec3f>& sample, std::vector<std::uint32_t>& local) {
  NodeResult result;
  PatchNode& node = result.node;
  node.level = level;
  std::stable_sort(subset.begin(), subset.end(), [&](std::uint32_t a, std::uint32_t b) {
    return cell.triangles[a].source < cell.triangles[b].source;
  });
  // cell.vertices is sorted by id, so sorted cell indices give ascending source_vertices.
  // The distinct vertices, ascending: `local` (scratch per cell) marks those already taken, so
  // only the distinct ones (about a sixth of the corners) are sorted.
  constexpr std::uint32_t kUnseen = std::numeric_limits<std::uint32_t>::max();
  for (std::uint32_t t : subset)
    for (std::uint32_t v : cell.triangles[t].v) local[v] = kUnseen;
  std::vector<std::uint32_t> used;
  used.reserve(subset.size() / 2 + 16);
  for (std::uint32_t t : subset)
    for (std::uint32_t v : cell.triangles[t].v)
      if (local[v] == kUnseen) {
        local[v] = 0;
        used.push_back(v);
      }
  std::sort(used.begin(), used.end());
  if (used.size() > options.max_node_vertices)
    throw std::runtime_error("buildHierarchy: cell has " + std::to_string(used.size()) + " vertices");
  node.source_vertices.reserve(used.size());
  node.positions.reserve(used.size());
  node.normals.reserve(used.size());
  if (colors) node.colors.reserve(used.size());
  for (std::uint32_t i = 0; i < used.size(); ++i) {
    const spill::Vertex& v = cell.vertices[used[i]];
    local[used[i]] = i;
    node.source_vertices.push_back(v.id);
    node.positions.push_back(v.position);
    node.normals.push_back(v.normal);
    if (colors) node.colors.push_back(v.color);
  }
  std::vector<std::array<std::uint32_t, 3>> local_tris;
  local_tris.reserve(subset.size());
  node.triangles.reserve(subset.size());
  for (std::size_t i = 0; i < subset.size(); ++i) {
    const spill::Triangle& t = cell.triangles[subset[i]];
    std::array<std::uint32_t, 3> l{local[t.v[0]], local[t.v[1]], local[t.v[2]]};
    local_tris.push_back(l);
    node.triangles.push_back(
        {static_cast<std::uint16_t>(l[0]), static_cast<std::uint16_t>(l[1]), static_cast<std::uint16_t>(l[2])});
    if (node.patches.empty() || node.patches.back().child != t.source) {
      node.patches.push_back({t.source, static_cast<std::uint32_t>(i), 0});
    }
    ++node.patches.back().triangle_count;
  }
  node.patches.shrink_to_fit();
  node.vertex_count = static_cast<std::uint32_t>(node.positions.size());
  node.triangle_count = static_cast<std::uint32_t>(node.triangles.size());
  if (!simplify) return result;

  LocalTriangles out = simplifyCell(node.positions, node.normals, local_tris, options);
  if (out.empty()) {
    out = local_tris;  // a node must hand at least one triangle to its parent; keep it as is
  } else if (out.size() != local_tris.size()) {
    result.simplify_error = sampledHausdorff(node.positions, out, local_tris, options.error_samples);
  }
  // The output block: the vertices the simplified triangles use, then the triangles.
  std::vector<char> out_uses(node.positions.size(), 0);
  for (const auto& t : out)
    for (std::uint32_t v : t) out_uses[v] = 1;
  std::vector<std::uint32_t> out_used;  // ascending
  out_used.reserve(out.size() / 2 + 16);
  for (std::uint32_t v = 0; v < out_uses.size(); ++v)
    if (out_uses[v]) out_used.push_back(v);
  std::vector<spill::Vertex> block_vertices;
  block_vertices.reserve(out_used.size());
  std::vector<std::uint32_t> block_index(node.positions.size(), 0);
  for (std::uint32_t i = 0; i < out_used.size(); ++i) {
    const std::uint32_t v = out_used[i];
    block_index[v] = i;
    block_vertices.push_back(
        {node.source_vertices[v], node.positions[v], node.normals[v], colors ? node.colors[v] : Rgba8{0, 0, 0, 0}});
  }
  std::vector<spill::Triangle> block_triangles;
  block_triangles.reserve(out.size());
  for (std::size_t i = 0; i < out.size(); ++i) {
    const auto& t = out[i];
    block_triangles.push_back({{block_index[t[0]], block_index[t[1]], block_index[t[2]]}, 0});
    if (i % sample_stride == 0)
      sample.push_back(centroid(node.positions[t[0]], node.positions[t[1]], node.positions[t[2]]));
  }
  result.output = spill::writeBlock(*output, block_vertices, block_triangles);
  result.output_triangles = out.size();
  return result;
}

// What the build keeps of a finished node once it is out of the simplifier: its own bounding
// sphere (the children's spheres are added when the DAG is complete), the bounds of its
// vertices, and with a store its geometry written there and dropped from memory.
void finishNode(NodeResult& result, RecordStore* store) {
  PatchNode& node = result.node;
  double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                  std::numeric_limits<double>::max()};
  double hi[3] = {-lo[0], -lo[1], -lo[2]};
  Vec3f flo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  Vec3f fhi{-flo[0], -flo[1], -flo[2]};
  for (const Vec3f& p : node.positions)
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min<double>(lo[k], p[k]);
      hi[k] = std::max<double>(hi[k], p[k]);
      flo[k] = std::min(flo[k], p[k]);
      fhi[k] = std::max(fhi[k], p[k]);
    }
  result.bounds = {flo, fhi};
  double center[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
  double r2 = 0;
  for (const Vec3f& p : node.positions) {
    double dx = p[0] - center[0], dy = p[1] - center[1], dz = p[2] - center[2];
    r2 = std::max(r2, dx * dx + dy * dy + dz * dz);
  }
  // Float positions are exact; the radius is widened by a few ulp so it really contains them.
  node.sphere = {center[0], center[1], center[2], std::sqrt(r2) * (1 + 1e-6)};
  if (store == nullptr) return;
  const std::vector<std::uint8_t> record = encodeNodeGeometry(node);
  result.geometry = store->append(record.data(), record.size());
  static std::atomic<int> spilled{0};
  if (++spilled == 8) failpoint("buildHierarchy.nodeSpilled");
  std::vector<Vec3f>().swap(node.positions);
  std::vector<Vec3f>().swap(node.normals);
  std::vector<Rgba8>().swap(node.colors);
  std::vector<std::uint32_t>().swap(node.source_vertices);
  std::vector<Triangle16>().swap(node.triangles);
}

}  // namespace

std::string HierarchyOptions::cacheKey() const {
  return nlohmann::json{{"maxCellTriangles", max_cell_triangles}, {"maxNodeVertices", max_node_vertices},
                        {"rootTriangles", root_triangles},        {"simplifyRatio", simplify_ratio},
                        {"errorSamples", error_samples},          {"rejectFolds", reject_folds},
                        {"partitionSamples", partition_samples}}
      .dump();
}

protocol::StatusOr<PatchDag> buildPatchDag(const Mesh& mesh, const HierarchyOptions& options) {
  return buildPatchDag(viewOf(mesh), options);
}

protocol::StatusOr<PatchDag> buildPatchDag(const MeshView& mesh, const HierarchyOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (mesh.triangle_count == 0) return protocol::invalidArgument("buildHierarchy: the mesh has no triangles");
  if (options.max_node_vertices < 3 || options.max_node_vertices > 65535)
    return protocol::invalidArgument("buildHierarchy: max_node_vertices must be in [3, 65535]");
  if (options.max_cell_triangles < 1 || options.root_triangles < 1)
    return protocol::invalidArgument("buildHierarchy: cell sizes must be positive");
  const int threads = resolveThreads(options.threads);
  auto cancelled = [&] { return options.cancelled && options.cancelled(); };
  if (cancelled()) return protocol::failedPrecondition("bake cancelled");

  PatchDag dag;
  dag.origin = mesh.origin;
  dag.has_colors = mesh.colors != nullptr;
  dag.stats.input_triangles = mesh.triangle_count;
  const bool colors = dag.has_colors;
  const std::size_t samples_max = std::max<std::uint32_t>(options.partition_samples, 1);
  // Routing threads: each has its own cell buffers (memory: spill_buffer_bytes each).
  const int route_threads = std::min(threads, 2);
  auto bufferTriangles = [&](std::size_t cells) {
    return std::clamp<std::size_t>(options.spill_buffer_bytes / (100 * std::max<std::size_t>(cells, 1)), 64, 8192);
  };

  // Spill files are anonymous (cell_spill.h): nothing to clean up on any way out.
  const std::filesystem::path& folder = options.temp_dir;
  std::unique_ptr<spill::File> cells_file;
  try {
    cells_file = std::make_unique<spill::File>(folder, "level0.cells");
    if (options.spill_nodes) dag.geometry = std::make_shared<RecordStore>(folder, "nodes");
  } catch (const std::runtime_error& e) {
    return protocol::ioError(std::string("buildHierarchy: ") + e.what());
  }
  try {
    std::vector<std::vector<spill::Extent>> cell_blocks;
    KdPartition partition;

    // --- the finest level: the input mesh, partitioned and spilled --------------------------
    {
      const std::size_t n = mesh.triangle_count;
      std::vector<Vec3f> computed_normals;
      if (mesh.normals == nullptr) {
        computed_normals.resize(mesh.vertex_count);
        computeVertexNormals(mesh, std::max<std::size_t>((mesh.vertex_count + 3) / 4, std::size_t{1} << 22),
                             [&](std::size_t lo, const std::vector<Vec3f>& part) {
                               std::copy(part.begin(), part.end(),
                                         computed_normals.begin() + static_cast<std::ptrdiff_t>(lo));
                             });
      }
      const Vec3f* normals = mesh.normals != nullptr ? mesh.normals : computed_normals.data();
      auto release_pages = [&] {
        if (mesh.release_pages) mesh.release_pages();
      };
      if (n > options.root_triangles) {
        const std::size_t stride = (n + samples_max - 1) / samples_max;
        std::vector<Vec3f> sample;
        sample.reserve(n / stride + 1);
        for (std::size_t i = 0; i < n; i += stride) {
          const Triangle& t = mesh.triangles[i];
          sample.push_back(centroid(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]));
          // Every page of the arrays is touched at a small stride: drop them every 4M triangles.
          if ((i / (std::size_t{1} << 22)) != ((i + stride) / (std::size_t{1} << 22))) release_pages();
        }
        release_pages();
        partition = KdPartition(sample, static_cast<double>(n) / sample.size(), 0, options);
      }
      auto vertex = [&](std::uint32_t v) {
        return spill::Vertex{v, mesh.positions[v], normals[v], colors ? mesh.colors[v] : Rgba8{0, 0, 0, 0}};
      };
      std::vector<std::unique_ptr<spill::Router>> routers;
      routers.reserve(static_cast<std::size_t>(route_threads));
      for (int r = 0; r < route_threads; ++r)
        routers.push_back(
            std::make_unique<spill::Router>(*cells_file, partition.cells(), bufferTriangles(partition.cells())));
      parallelForEach(routers.size(), route_threads, [&](std::size_t r) {
        const std::size_t b = n * r / routers.size(), e = n * (r + 1) / routers.size();
        for (std::size_t i = b; i < e; ++i) {
          if ((i & 0xffff) == 0 && cancelled()) throw StageCancelled{};
          if ((i & 0x3fffff) == 0x3fffff) release_pages();
          const Triangle& t = mesh.triangles[i];
          const std::uint32_t cell =
              partition.cellOf(centroid(mesh.positions[t[0]], mesh.positions[t[1]], mesh.positions[t[2]]));
          routers[r]->add(cell, vertex(t[0]), vertex(t[1]), vertex(t[2]), kSinkNode);
        }
        routers[r]->finish();
      });
      cell_blocks.assign(partition.cells(), {});
      for (auto& router : routers)
        for (std::uint32_t c = 0; c < partition.cells(); ++c)
          cell_blocks[c].insert(cell_blocks[c].end(), router->blocks()[c].begin(), router->blocks()[c].end());
    }
    // From here on the build reads only its spill files.
    if (options.on_input_released) options.on_input_released();
    malloc_trim(0);

    std::vector<PatchNode> nodes;                // by temporary id: finest level first
    std::vector<double> simplify_error;          // by temporary id
    std::vector<spill::Extent> geometry;         // by temporary id: the node's record (spill_nodes)
    std::optional<std::array<Vec3f, 2>> finest;  // bounds of the finest level's vertices
    std::vector<std::size_t> level_start;        // temporary id of each level's first node
    std::size_t level_size = dag.stats.input_triangles;
    const double work_total = 2.0 * static_cast<double>(level_size);
    double work_done = 0;

    for (int level = 0;; ++level) {
      if (cancelled()) return protocol::failedPrecondition("bake cancelled");
      const bool last = level_size <= options.root_triangles;
      // Sampled output centroids for the next partition: about samples_max in all.
      const std::size_t sample_stride = std::max<std::size_t>(
          1, static_cast<std::size_t>(static_cast<double>(level_size) * options.simplify_ratio / samples_max));
      std::unique_ptr<spill::File> output;
      if (!last) output = std::make_unique<spill::File>(folder, "level" + std::to_string(level) + ".out");
      std::vector<CellResult> results(cell_blocks.size());
      std::atomic<std::size_t> cells_done{0};
      std::mutex progress_mutex;
      parallelForEach(cell_blocks.size(), threads, [&](std::size_t c) {
        if (cancelled()) throw StageCancelled{};
        if (cell_blocks[c].empty()) return;
        spill::CellGeometry cell = spill::readCell(*cells_file, cell_blocks[c]);
        std::vector<std::uint32_t> all(cell.triangles.size());
        for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
        std::vector<std::vector<std::uint32_t>> parts;
        // One part when the cell fits a node; at the last level the root may also hold up to
        // root_triangles.
        if ((cell.triangles.size() <= options.max_cell_triangles || last) &&
            cell.vertices.size() <= options.max_node_vertices) {
          parts.push_back(std::move(all));
        } else {
          std::vector<Vec3f> centroids(cell.triangles.size());
          for (std::size_t i = 0; i < centroids.size(); ++i) {
            const auto& v = cell.triangles[i].v;
            centroids[i] =
                centroid(cell.vertices[v[0]].position, cell.vertices[v[1]].position, cell.vertices[v[2]].position);
          }
          std::vector<std::uint32_t> stamp(cell.vertices.size(), 0);
          std::uint32_t mark = 0;
          const auto& leaf = partition.leaf(static_cast<std::uint32_t>(c));
          splitCell(cell, centroids, all, 0, all.size(), leaf.path, level, options, parts, stamp, mark);
        }
        std::vector<std::uint32_t> local(cell.vertices.size());
        for (auto& part : parts) {
          results[c].nodes.push_back(processNode(cell, std::move(part), level, !last, colors, options, output.get(),
                                                 sample_stride, results[c].sample, local));
          finishNode(results[c].nodes.back(), dag.geometry.get());
        }
        std::size_t done = ++cells_done;
        if (options.on_progress && (done % 8 == 0 || done == cell_blocks.size())) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          double fraction = (work_done + static_cast<double>(level_size) * done / cell_blocks.size()) / work_total;
          options.on_progress(std::min(fraction, 0.99));
        }
      });
      cells_file.reset();  // this level's cells are nodes now
      work_done += static_cast<double>(level_size);
      dag.stats.triangles_per_level.push_back(level_size);

      // Temporary ids in cell order; the next level's triangles name them as their source.
      const std::size_t base = nodes.size();
      level_start.push_back(base);
      std::vector<spill::Extent> outputs;
      std::size_t output_size = 0;
      std::vector<Vec3f> sample;
      for (CellResult& r : results) {
        for (NodeResult& nr : r.nodes) {
          nr.node.id = static_cast<std::uint32_t>(nodes.size());
          simplify_error.push_back(nr.simplify_error);
          geometry.push_back(nr.geometry);
          if (level == 0) {
            if (!finest) finest = nr.bounds;
            for (int k = 0; k < 3; ++k) {
              (*finest)[0][k] = std::min((*finest)[0][k], nr.bounds[0][k]);
              (*finest)[1][k] = std::max((*finest)[1][k], nr.bounds[1][k]);
            }
          }
          outputs.push_back(nr.output);
          output_size += nr.output_triangles;
          nodes.push_back(std::move(nr.node));
        }
        sample.insert(sample.end(), r.sample.begin(), r.sample.end());
        std::vector<Vec3f>().swap(r.sample);
      }
      results.clear();
      results.shrink_to_fit();
      // Stop when this level is the root, or when simplification stalls (locked borders only):
      // another level would store the same triangles again. This level's nodes are then roots.
      const bool stalled = !last && static_cast<double>(output_size) > 0.85 * static_cast<double>(level_size);
      if (last || stalled) break;

      // --- the next level: the simplified outputs, repartitioned and spilled ----------------
      const int next_level = level + 1;
      partition = output_size <= options.root_triangles
                      ? KdPartition()
                      : KdPartition(sample, static_cast<double>(output_size) / std::max<std::size_t>(sample.size(), 1),
                                    next_level, options);
      std::vector<Vec3f>().swap(sample);
      cells_file = std::make_unique<spill::File>(folder, "level" + std::to_string(next_level) + ".cells");
      std::vector<std::unique_ptr<spill::Router>> routers;
      routers.reserve(static_cast<std::size_t>(route_threads));
      for (int r = 0; r < route_threads; ++r)
        routers.push_back(
            std::make_unique<spill::Router>(*cells_file, partition.cells(), bufferTriangles(partition.cells())));
      const std::size_t count = outputs.size();
      parallelForEach(routers.size(), route_threads, [&](std::size_t r) {
        const std::size_t b = count * r / routers.size(), e = count * (r + 1) / routers.size();
        for (std::size_t i = b; i < e; ++i) {
          if (cancelled()) throw StageCancelled{};
          spill::CellGeometry block = spill::readCell(*output, {outputs[i]});
          const auto source = static_cast<std::uint32_t>(base + i);
          for (const spill::Triangle& t : block.triangles) {
            const spill::Vertex& a = block.vertices[t.v[0]];
            const spill::Vertex& b2 = block.vertices[t.v[1]];
            const spill::Vertex& c2 = block.vertices[t.v[2]];
            routers[r]->add(partition.cellOf(centroid(a.position, b2.position, c2.position)), a, b2, c2, source);
          }
        }
        routers[r]->finish();
      });
      cell_blocks.assign(partition.cells(), {});
      for (auto& router : routers)
        for (std::uint32_t c = 0; c < partition.cells(); ++c)
          cell_blocks[c].insert(cell_blocks[c].end(), router->blocks()[c].begin(), router->blocks()[c].end());
      routers.clear();
      output.reset();
      level_size = output_size;
      // Hand the freed level buffers back to the OS (glibc keeps them otherwise, and RSS is what
      // the out-of-core budget measures).
      malloc_trim(0);
    }
    malloc_trim(0);
    const int levels = static_cast<int>(level_start.size());
    dag.stats.levels = levels;

    // Renumber coarse to fine: the last level first, each level's nodes in cell order. Children
    // keep their relative order, so patches stay sorted by child with the sink last.
    const std::size_t total = nodes.size();
    std::vector<std::uint32_t> final_id(total);
    {
      std::uint32_t next_id = 0;
      for (int level = levels - 1; level >= 0; --level) {
        const std::size_t b = static_cast<std::size_t>(level_start[level]);
        const std::size_t e = level + 1 < levels ? static_cast<std::size_t>(level_start[level + 1]) : total;
        for (std::size_t t = b; t < e; ++t) final_id[t] = next_id++;
      }
    }
    dag.nodes.resize(total);
    std::vector<double> h(total);
    for (std::size_t t = 0; t < total; ++t) {
      PatchNode& node = nodes[t];
      node.id = final_id[t];
      for (Patch& p : node.patches)
        if (p.child != kSinkNode) p.child = final_id[p.child];
      h[node.id] = simplify_error[t];
      if (dag.geometry) dag.geometry->place(node.id, geometry[t]);
      dag.nodes[node.id] = std::move(node);
    }
    nodes.clear();
    for (PatchNode& node : dag.nodes) {
      for (const Patch& p : node.patches)
        if (p.child != kSinkNode && (node.children.empty() || node.children.back() != p.child))
          node.children.push_back(p.child);
      for (std::uint32_t c : node.children) dag.nodes[c].parents.push_back(node.id);
    }
    // Errors and spheres, fine to coarse (children have larger ids than their parents).
    for (std::size_t i = total; i-- > 0;) {
      PatchNode& node = dag.nodes[i];
      double error = 0;
      for (std::uint32_t c : node.children) error = std::max(error, dag.nodes[c].error + h[c]);
      node.error = error;
      // The node's own sphere (finishNode), widened to contain its children's.
      const double center[3] = {node.sphere[0], node.sphere[1], node.sphere[2]};
      double r = node.sphere[3];
      for (std::uint32_t c : node.children) {
        const auto& s = dag.nodes[c].sphere;
        double dx = s[0] - center[0], dy = s[1] - center[1], dz = s[2] - center[2];
        r = std::max(r, std::sqrt(dx * dx + dy * dy + dz * dz) + s[3]);
      }
      node.sphere = {center[0], center[1], center[2], r};
      dag.stats.stored_triangles += node.triangleCount();
      dag.stats.stored_vertices += node.vertexCount();
    }
    for (const PatchNode& node : dag.nodes)
      if (node.parents.empty()) dag.roots.push_back(node.id);
    dag.finest_bounds = finest;
    dag.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (options.on_progress) options.on_progress(1.0);
    return dag;
  } catch (const StageCancelled&) {
    return protocol::failedPrecondition("bake cancelled");
  }
}

void PatchDag::loadGeometry(PatchNode& node) const {
  if (!geometry) return;
  const std::vector<std::uint8_t> record = geometry->read(node.id);
  if (!decodeNodeGeometry(record, node) || node.positions.size() != node.vertex_count ||
      node.triangles.size() != node.triangle_count)
    throw std::runtime_error("node " + std::to_string(node.id) + ": malformed geometry record");
}

void PatchDag::releaseGeometry(PatchNode& node) const {
  if (!geometry) return;
  std::vector<Vec3f>().swap(node.positions);
  std::vector<Vec3f>().swap(node.normals);
  std::vector<Rgba8>().swap(node.colors);
  std::vector<std::uint32_t>().swap(node.source_vertices);
  std::vector<Triangle16>().swap(node.triangles);
}

void forEachNode(PatchDag& dag, const std::function<void(PatchNode&)>& visit, int threads) {
  parallelForEach(dag.nodes.size(), resolveThreads(threads), [&](std::size_t i) {
    PatchNode& node = dag.nodes[i];
    dag.loadGeometry(node);
    visit(node);
    dag.releaseGeometry(node);
  });
}

protocol::Status validateCut(const PatchDag& dag, const std::vector<bool>& selected) {
  if (selected.size() != dag.nodes.size())
    return protocol::invalidArgument("cut: has " + std::to_string(selected.size()) + " flags for " +
                                     std::to_string(dag.nodes.size()) + " nodes");
  for (std::uint32_t r : dag.roots)
    if (!selected[r]) return protocol::invalidArgument("cut: root node " + std::to_string(r) + " is not selected");
  for (const PatchNode& node : dag.nodes) {
    if (!selected[node.id]) continue;
    for (std::uint32_t p : node.parents)
      if (!selected[p])
        return protocol::invalidArgument("cut: node " + std::to_string(node.id) + " is selected without its parent " +
                                         std::to_string(p));
  }
  return protocol::Status::ok();
}

}  // namespace patina::bake
