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
#include <mutex>
#include <stdexcept>
#include <thread>

#include <malloc.h>
#include <meshoptimizer.h>

#include "hierarchy/triangle_distance.h"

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
  std::vector<Vec3d> sum(mesh.positions.size(), Vec3d{0, 0, 0});
  for (const Triangle& t : mesh.triangles) {
    const Vec3f& a = mesh.positions[t[0]];
    const Vec3f& b = mesh.positions[t[1]];
    const Vec3f& c = mesh.positions[t[2]];
    double ab[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    double ac[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    // Cross product = 2 * area * unit normal: area weighting for free.
    double n[3] = {ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]};
    for (std::uint32_t v : t)
      for (int k = 0; k < 3; ++k) sum[v][k] += n[k];
  }
  std::vector<Vec3f> normals(sum.size());
  for (std::size_t i = 0; i < sum.size(); ++i) {
    double len = std::sqrt(sum[i][0] * sum[i][0] + sum[i][1] * sum[i][1] + sum[i][2] * sum[i][2]);
    if (len > 0 && std::isfinite(len)) {
      normals[i] = {float(sum[i][0] / len), float(sum[i][1] / len), float(sum[i][2] / len)};
    } else {
      normals[i] = {0, 0, 1};
    }
  }
  return normals;
}

namespace {

// A triangle of one level's mesh: input vertex ids and the node (temporary id) whose
// simplification produced it, or kSinkNode at the finest level.
struct LevelTriangle {
  std::array<std::uint32_t, 3> v;
  std::uint32_t source;
};

// One level's triangles: the input mesh's at level 0 (no copy; source = sink), the previous
// level's simplified outputs after that.
struct LevelView {
  const Mesh* mesh = nullptr;                 // level 0
  const std::vector<LevelTriangle>* stream = nullptr;
  std::size_t size() const { return stream ? stream->size() : mesh->triangles.size(); }
  LevelTriangle operator[](std::size_t i) const {
    return stream ? (*stream)[i] : LevelTriangle{mesh->triangles[i], kSinkNode};
  }
};

struct StageCancelled {};

struct Cell {
  std::size_t begin, end;  // range of the level's triangle order
};

double hash01(std::uint64_t x) {
  // splitmix64 finaliser: a deterministic per-(level, path) number in [0, 1).
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  return static_cast<double>(x >> 11) * (1.0 / 9007199254740992.0);
}

std::size_t distinctVertices(const LevelView& tris, const std::vector<std::uint32_t>& order,
                             std::size_t b, std::size_t e) {
  std::vector<std::uint32_t> ids;
  ids.reserve((e - b) * 3);
  for (std::size_t i = b; i < e; ++i)
    for (std::uint32_t v : tris[order[i]].v) ids.push_back(v);
  std::sort(ids.begin(), ids.end());
  return static_cast<std::size_t>(std::unique(ids.begin(), ids.end()) - ids.begin());
}

// KD-tree partition of the level's triangles (by centroid) into cells of <= max_triangles
// triangles and <= max_vertices distinct vertices. Even levels split at the median; odd levels
// at a per-node quantile in [0.3, 0.7], so a level's cell borders cross the previous level's
// cells instead of repeating its borders (which are locked and would never be simplified).
class Partitioner {
 public:
  Partitioner(const LevelView& tris, const std::vector<Vec3f>& centroids, int level,
              const HierarchyOptions& options)
      : tris_(tris), centroids_(centroids), level_(level), options_(options) {}

  std::vector<Cell> run(std::vector<std::uint32_t>& order) {
    std::vector<Cell> cells;
    split(order, 0, order.size(), 1, 0, cells);
    std::sort(cells.begin(), cells.end(), [](const Cell& a, const Cell& b) { return a.begin < b.begin; });
    return cells;
  }

 private:
  void split(std::vector<std::uint32_t>& order, std::size_t b, std::size_t e, std::uint64_t path, int depth,
             std::vector<Cell>& cells) {
    const std::size_t n = e - b;
    if (n <= 1 || (n <= options_.max_cell_triangles &&
                   (3 * n <= options_.max_node_vertices ||
                    distinctVertices(tris_, order, b, e) <= options_.max_node_vertices))) {
      std::lock_guard<std::mutex> lock(mutex_);
      cells.push_back({b, e});
      return;
    }
    float lo[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
    float hi[3] = {-lo[0], -lo[1], -lo[2]};
    for (std::size_t i = b; i < e; ++i) {
      const Vec3f& c = centroids_[order[i]];
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], c[k]);
        hi[k] = std::max(hi[k], c[k]);
      }
    }
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (hi[k] - lo[k] > hi[axis] - lo[axis]) axis = k;
    double q = 0.5;
    if (level_ % 2 == 1) q = 0.3 + 0.4 * hash01((static_cast<std::uint64_t>(level_) << 48) ^ path);
    std::size_t m = b + std::clamp<std::size_t>(static_cast<std::size_t>(std::llround(q * n)), 1, n - 1);
    std::nth_element(order.begin() + b, order.begin() + m, order.begin() + e,
                     [&](std::uint32_t x, std::uint32_t y) { return centroids_[x][axis] < centroids_[y][axis]; });
    if (n > 2'000'000 && depth < 3) {
      std::thread left([&, b, m, path, depth] { split(order, b, m, path * 2, depth + 1, cells); });
      split(order, m, e, path * 2 + 1, depth + 1, cells);
      left.join();
    } else {
      split(order, b, m, path * 2, depth + 1, cells);
      split(order, m, e, path * 2 + 1, depth + 1, cells);
    }
  }

  const LevelView& tris_;
  const std::vector<Vec3f>& centroids_;
  int level_;
  const HierarchyOptions& options_;
  std::mutex mutex_;
};

struct CellResult {
  PatchNode node;
  std::vector<LevelTriangle> output;  // simplified triangles, source = node id
  double simplify_error = 0;          // sampled Hausdorff(output, node triangles)
};

CellResult processCell(const Mesh& mesh, const std::vector<Vec3f>& normals, const LevelView& tris,
                       const std::vector<std::uint32_t>& order, const Cell& cell, std::uint32_t node_id, int level,
                       bool simplify, const HierarchyOptions& options) {
  CellResult result;
  PatchNode& node = result.node;
  node.id = node_id;
  node.level = level;
  std::vector<LevelTriangle> cell_tris;
  cell_tris.reserve(cell.end - cell.begin);
  for (std::size_t i = cell.begin; i < cell.end; ++i) cell_tris.push_back(tris[order[i]]);
  std::stable_sort(cell_tris.begin(), cell_tris.end(),
                   [](const LevelTriangle& a, const LevelTriangle& b) { return a.source < b.source; });

  std::vector<std::uint32_t>& ids = node.source_vertices;
  ids.reserve(cell_tris.size() * 3);
  for (const LevelTriangle& t : cell_tris)
    for (std::uint32_t v : t.v) ids.push_back(v);
  std::sort(ids.begin(), ids.end());
  ids.erase(std::unique(ids.begin(), ids.end()), ids.end());
  ids.shrink_to_fit();  // it lives as long as the DAG: ~6x over-allocated otherwise
  if (ids.size() > options.max_node_vertices)
    throw std::runtime_error("buildHierarchy: cell has " + std::to_string(ids.size()) + " vertices");
  auto local = [&](std::uint32_t v) {
    return static_cast<std::uint32_t>(std::lower_bound(ids.begin(), ids.end(), v) - ids.begin());
  };
  node.positions.reserve(ids.size());
  node.normals.reserve(ids.size());
  for (std::uint32_t v : ids) {
    node.positions.push_back(mesh.positions[v]);
    node.normals.push_back(normals[v]);
  }
  if (mesh.hasColors()) {
    node.colors.reserve(ids.size());
    for (std::uint32_t v : ids) node.colors.push_back(mesh.colors[v]);
  }
  std::vector<std::array<std::uint32_t, 3>> local_tris;
  local_tris.reserve(cell_tris.size());
  node.triangles.reserve(cell_tris.size());
  for (std::size_t i = 0; i < cell_tris.size(); ++i) {
    const LevelTriangle& t = cell_tris[i];
    std::array<std::uint32_t, 3> l{local(t.v[0]), local(t.v[1]), local(t.v[2])};
    local_tris.push_back(l);
    node.triangles.push_back({static_cast<std::uint16_t>(l[0]), static_cast<std::uint16_t>(l[1]),
                              static_cast<std::uint16_t>(l[2])});
    if (node.patches.empty() || node.patches.back().child != t.source) {
      node.patches.push_back({t.source, static_cast<std::uint32_t>(i), 0});
    }
    ++node.patches.back().triangle_count;
  }
  if (!simplify) return result;

  const std::size_t index_count = local_tris.size() * 3;
  std::vector<unsigned int> destination(index_count);
  std::size_t target = static_cast<std::size_t>(std::llround(options.simplify_ratio * local_tris.size())) * 3;
  target = std::max<std::size_t>(target, 3);
  float relative_error = 0;
  std::size_t out_count = meshopt_simplify(destination.data(), &local_tris[0][0], index_count, &node.positions[0][0],
                                           node.positions.size(), sizeof(Vec3f), target,
                                           std::numeric_limits<float>::max(), meshopt_SimplifyLockBorder,
                                           &relative_error);
  std::vector<std::array<std::uint32_t, 3>> out;
  if (out_count == 0) {
    out = local_tris;  // a node must hand at least one triangle to its parent; keep it as is
  } else {
    out.resize(out_count / 3);
    for (std::size_t i = 0; i < out.size(); ++i) out[i] = {destination[3 * i], destination[3 * i + 1], destination[3 * i + 2]};
    result.simplify_error = out.size() == local_tris.size() ? 0.0 : sampledHausdorff(node.positions, out, local_tris, options.error_samples);
  }
  result.output.reserve(out.size());
  for (const auto& t : out) result.output.push_back({{ids[t[0]], ids[t[1]], ids[t[2]]}, node_id});
  return result;
}

template <typename F>
void parallelFor(std::size_t count, int threads, F&& body) {
  std::atomic<std::size_t> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto worker = [&] {
    for (;;) {
      std::size_t i = next.fetch_add(1);
      if (i >= count) return;
      try {
        body(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next = count;
        return;
      }
    }
  };
  const int n = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), count));
  std::vector<std::thread> pool;
  for (int t = 1; t < n; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

int resolveThreads(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

}  // namespace

protocol::StatusOr<PatchDag> buildPatchDag(const Mesh& mesh, const HierarchyOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (mesh.triangles.empty()) return protocol::invalidArgument("buildHierarchy: the mesh has no triangles");
  if (options.max_node_vertices < 3 || options.max_node_vertices > 65535)
    return protocol::invalidArgument("buildHierarchy: max_node_vertices must be in [3, 65535]");
  if (options.max_cell_triangles < 1 || options.root_triangles < 1)
    return protocol::invalidArgument("buildHierarchy: cell sizes must be positive");
  const int threads = resolveThreads(options.threads);
  auto cancelled = [&] { return options.cancelled && options.cancelled(); };

  std::vector<Vec3f> computed_normals;
  if (!mesh.hasNormals()) computed_normals = computeVertexNormals(mesh);
  const std::vector<Vec3f>& normals = mesh.hasNormals() ? mesh.normals : computed_normals;

  PatchDag dag;
  dag.origin = mesh.origin;
  dag.has_colors = mesh.hasColors();
  dag.stats.input_triangles = mesh.triangles.size();

  std::vector<LevelTriangle> stream;  // empty at level 0

  std::vector<PatchNode> nodes;           // by temporary id: finest level first
  std::vector<double> simplify_error;     // by temporary id
  std::vector<int> level_start;           // temporary id of each level's first node
  const double work_total = 2.0 * static_cast<double>(mesh.triangles.size());
  double work_done = 0;

  for (int level = 0;; ++level) {
    if (cancelled()) return protocol::failedPrecondition("bake cancelled");
    const LevelView level_tris{&mesh, level == 0 ? nullptr : &stream};
    const bool last = level_tris.size() <= options.root_triangles;
    std::vector<std::uint32_t> order(level_tris.size());
    for (std::uint32_t i = 0; i < order.size(); ++i) order[i] = i;
    std::vector<Cell> cells;
    if (last) {
      cells.push_back({0, order.size()});
    } else {
      std::vector<Vec3f> centroids(level_tris.size());
      for (std::size_t i = 0; i < level_tris.size(); ++i) {
        const auto v = level_tris[i].v;
        for (int k = 0; k < 3; ++k)
          centroids[i][k] = (mesh.positions[v[0]][k] + mesh.positions[v[1]][k] + mesh.positions[v[2]][k]) / 3.0f;
      }
      Partitioner partitioner(level_tris, centroids, level, options);
      cells = partitioner.run(order);
    }
    const std::uint32_t base = static_cast<std::uint32_t>(nodes.size());
    std::vector<CellResult> results(cells.size());
    std::atomic<std::size_t> cells_done{0};
    std::mutex progress_mutex;
    try {
      parallelFor(cells.size(), threads, [&](std::size_t i) {
        if (cancelled()) throw StageCancelled{};
        results[i] = processCell(mesh, normals, level_tris, order, cells[i], base + static_cast<std::uint32_t>(i),
                                 level, !last, options);
        std::size_t done = ++cells_done;
        if (options.on_progress && (done % 8 == 0 || done == cells.size())) {
          std::lock_guard<std::mutex> lock(progress_mutex);
          double fraction = (work_done + static_cast<double>(level_tris.size()) * done / cells.size()) / work_total;
          options.on_progress(std::min(fraction, 0.99));
        }
      });
    } catch (const StageCancelled&) {
      return protocol::failedPrecondition("bake cancelled");
    }
    work_done += static_cast<double>(level_tris.size());
    dag.stats.triangles_per_level.push_back(level_tris.size());
    const std::size_t level_size = level_tris.size();
    // This level's triangles now live in its nodes: release them before the next level's
    // stream is assembled (the peak of the build).
    std::vector<LevelTriangle>().swap(stream);
    std::vector<std::uint32_t>().swap(order);
    std::size_t output_size = 0;
    for (const CellResult& r : results) output_size += r.output.size();
    level_start.push_back(static_cast<int>(base));
    // Stop when this level is the root, or when simplification stalls (locked borders only):
    // another level would store the same triangles again. This level's nodes are then roots.
    const bool stalled = !last && static_cast<double>(output_size) > 0.85 * static_cast<double>(level_size);
    std::vector<LevelTriangle> next;
    if (!last && !stalled) {
      next.reserve(output_size);
      for (CellResult& r : results) {
        next.insert(next.end(), r.output.begin(), r.output.end());
        std::vector<LevelTriangle>().swap(r.output);
      }
    }
    for (CellResult& r : results) {
      simplify_error.push_back(r.simplify_error);
      nodes.push_back(std::move(r.node));
    }
    results.clear();
    // Hand the freed level buffers back to the OS (glibc keeps them otherwise, and RSS is what
    // the out-of-core budget measures).
    malloc_trim(0);
    if (last || stalled) break;
    stream = std::move(next);
  }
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
    double lo[3] = {std::numeric_limits<double>::max(), std::numeric_limits<double>::max(), std::numeric_limits<double>::max()};
    double hi[3] = {-lo[0], -lo[1], -lo[2]};
    for (const Vec3f& p : node.positions)
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min<double>(lo[k], p[k]);
        hi[k] = std::max<double>(hi[k], p[k]);
      }
    double center[3] = {0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])};
    double r2 = 0;
    for (const Vec3f& p : node.positions) {
      double dx = p[0] - center[0], dy = p[1] - center[1], dz = p[2] - center[2];
      r2 = std::max(r2, dx * dx + dy * dy + dz * dz);
    }
    // Float positions are exact; the radius is widened by a few ulp so it really contains them.
    double r = std::sqrt(r2) * (1 + 1e-6);
    for (std::uint32_t c : node.children) {
      const auto& s = dag.nodes[c].sphere;
      double dx = s[0] - center[0], dy = s[1] - center[1], dz = s[2] - center[2];
      r = std::max(r, std::sqrt(dx * dx + dy * dy + dz * dz) + s[3]);
    }
    node.sphere = {center[0], center[1], center[2], r};
    dag.stats.stored_triangles += node.triangles.size();
    dag.stats.stored_vertices += node.positions.size();
  }
  for (const PatchNode& node : dag.nodes)
    if (node.parents.empty()) dag.roots.push_back(node.id);
  dag.stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (options.on_progress) options.on_progress(1.0);
  return dag;
}

void forEachNode(PatchDag& dag, const std::function<void(PatchNode&)>& visit, int threads) {
  parallelFor(dag.nodes.size(), resolveThreads(threads), [&](std::size_t i) { visit(dag.nodes[i]); });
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
