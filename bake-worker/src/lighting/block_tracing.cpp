#include "lighting/block_tracing.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "lighting/occlusion_transfer.h"
#include "lighting/spherical_harmonics.h"
#include "raycast/shared_ray_scene.h"

namespace patina::bake::lighting {
namespace {

using Clock = std::chrono::steady_clock;

// Calls fn(node) with the node's geometry loaded (a copy for a streamed DAG, freed after).
template <typename Fn>
void withGeometry(const PatchDag& dag, std::uint32_t id, Fn&& fn) {
  const PatchNode& stored = dag.nodes[id];
  if (!dag.streamed()) {
    fn(stored);
    return;
  }
  PatchNode loaded;
  loaded.id = stored.id;
  loaded.level = stored.level;
  loaded.vertex_count = stored.vertex_count;
  loaded.triangle_count = stored.triangle_count;
  dag.loadGeometry(loaded);
  fn(static_cast<const PatchNode&>(loaded));
}

// Appends the node's triangles (and vertices, named by their full-resolution index) to `mesh`.
void appendNode(const PatchNode& node, Mesh& mesh, std::vector<std::uint32_t>& ids) {
  const std::uint32_t base = std::uint32_t(mesh.positions.size());
  mesh.positions.insert(mesh.positions.end(), node.positions.begin(), node.positions.end());
  ids.insert(ids.end(), node.source_vertices.begin(), node.source_vertices.end());
  for (const Triangle16& t : node.triangles) {
    mesh.triangles.push_back({base + t[0], base + t[1], base + t[2]});
  }
}

using Box = std::array<Vec3f, 2>;

Box emptyBox() { return {Vec3f{3e38f, 3e38f, 3e38f}, Vec3f{-3e38f, -3e38f, -3e38f}}; }

void grow(Box& box, const Vec3f& p) {
  for (int a = 0; a < 3; ++a) {
    box[0][a] = std::min(box[0][a], p[a]);
    box[1][a] = std::max(box[1][a], p[a]);
  }
}

bool overlaps(const Box& a, const Box& b) {
  for (int k = 0; k < 3; ++k) {
    if (a[1][k] < b[0][k] || b[1][k] < a[0][k]) return false;
  }
  return true;
}

// Appends the node's triangles whose bounding box meets `reach` (and the vertices they use,
// named by their full-resolution index) to `mesh`.
void appendNear(const PatchNode& node, const Box& reach, Mesh& mesh, std::vector<std::uint32_t>& ids,
                std::vector<std::uint32_t>& remap) {
  remap.assign(node.positions.size(), 0xffffffffu);
  for (const Triangle16& t : node.triangles) {
    Box box = emptyBox();
    for (const std::uint16_t v : t) grow(box, node.positions[v]);
    if (!overlaps(box, reach)) continue;
    Triangle out;
    for (int k = 0; k < 3; ++k) {
      std::uint32_t& r = remap[t[k]];
      if (r == 0xffffffffu) {
        r = std::uint32_t(mesh.positions.size());
        mesh.positions.push_back(node.positions[t[k]]);
        ids.push_back(node.source_vertices[t[k]]);
      }
      out[k] = r;
    }
    mesh.triangles.push_back(out);
  }
}

}  // namespace

std::string BlockSettings::cacheKey() const {
  std::ostringstream out;
  out << "blocks " << block_triangles << " halo " << halo_factor << " far " << far_triangles;
  return out.str();
}

BlockTracer::BlockTracer(const PatchDag& dag, const BlockSettings& settings, std::optional<float> max_distance,
                         int threads)
    : dag_(dag), settings_(settings), threads_(threads) {
  if (settings.block_triangles == 0) throw std::invalid_argument("BlockTracer: block_triangles must be > 0");
  if (!(settings.halo_factor > 0)) throw std::invalid_argument("BlockTracer: halo_factor must be > 0");
  int levels = 0;
  for (const PatchNode& n : dag.nodes) {
    levels = std::max(levels, n.level + 1);
    if (n.level == 0) finest_.push_back(n.id);
  }
  if (finest_.empty()) throw std::invalid_argument("BlockTracer: the DAG has no finest-level nodes");
  std::vector<std::uint64_t> level_triangles(std::size_t(levels), 0);
  std::vector<double> level_error(std::size_t(levels), 0.0);
  for (const PatchNode& n : dag.nodes) {
    level_triangles[std::size_t(n.level)] += n.triangleCount();
    level_error[std::size_t(n.level)] = std::max(level_error[std::size_t(n.level)], n.error);
  }

  // The model frame, as RayScene computes it over the whole mesh: bounding-box centre and
  // diagonal of the vertices, mean length of the non-degenerate edges.
  Vec3d lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  double edge_sum = 0;
  std::size_t edge_count = 0;
  for (const std::uint32_t id : finest_) {
    withGeometry(dag, id, [&](const PatchNode& node) {
      Box box = emptyBox();
      for (const Vec3f& p : node.positions) {
        grow(box, p);
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], double(p[a]));
          hi[a] = std::max(hi[a], double(p[a]));
        }
      }
      node_boxes_.push_back(box);
      for (const std::uint32_t s : node.source_vertices) {
        vertex_count_ = std::max<std::size_t>(vertex_count_, s + 1u);
        if (s / 64 >= used_bits_.size()) used_bits_.resize(s / 64 + 1, 0);
        used_bits_[s / 64] |= std::uint64_t{1} << (s % 64);
      }
      for (const Triangle16& t : node.triangles) {
        for (int e = 0; e < 3; ++e) {
          const Vec3f& a = node.positions[t[e]];
          const Vec3f& b = node.positions[t[(e + 1) % 3]];
          const double dx = double(a[0]) - b[0], dy = double(a[1]) - b[1], dz = double(a[2]) - b[2];
          const double len = std::sqrt(dx * dx + dy * dy + dz * dz);
          if (len > 0.0 && std::isfinite(len)) {
            edge_sum += len;
            ++edge_count;
          }
        }
      }
    });
  }
  rank_base_.resize(used_bits_.size());
  for (std::size_t w = 0; w < used_bits_.size(); ++w) {
    rank_base_[w] = point_count_;
    point_count_ += std::size_t(std::popcount(used_bits_[w]));
  }
  double d2 = 0;
  for (int a = 0; a < 3; ++a) {
    frame_.centre[a] = 0.5 * (lo[a] + hi[a]);
    d2 += (hi[a] - lo[a]) * (hi[a] - lo[a]);
  }
  frame_.diagonal = float(std::sqrt(d2));
  frame_.mean_edge = edge_count > 0 ? float(edge_sum / double(edge_count)) : 0.0f;

  // Halo and far field.
  if (max_distance) {
    halo_ = *max_distance;
  } else if (levels > 1) {
    far_level_ = levels - 1;
    const std::uint64_t cap = std::min<std::uint64_t>(settings.far_triangles, level_triangles[0] / 16);
    for (int l = 1; l < levels; ++l) {
      if (level_triangles[std::size_t(l)] <= cap) {
        far_level_ = l;
        break;
      }
    }
    far_error_ = level_error[std::size_t(far_level_)];
    far_triangle_count_ = level_triangles[std::size_t(far_level_)];
    halo_ = float(std::max(settings.halo_factor * far_error_, 4.0 * double(frame_.mean_edge)));
  }

  // Blocks: a kd split of the finest nodes' sphere centres (longest axis, at the triangle-weighted
  // median) until a part has at most block_triangles, so each block's box is compact.
  std::vector<std::uint32_t> order = finest_;
  const std::function<void(std::size_t, std::size_t)> split = [&](std::size_t begin, std::size_t end) {
    std::uint64_t triangles = 0;
    Box box = emptyBox();
    for (std::size_t i = begin; i < end; ++i) {
      triangles += dag.nodes[order[i]].triangleCount();
      const auto& c = dag.nodes[order[i]].sphere;
      grow(box, Vec3f{float(c[0]), float(c[1]), float(c[2])});
    }
    if (end - begin == 1 || triangles <= settings.block_triangles) {
      blocks_.emplace_back(order.begin() + std::ptrdiff_t(begin), order.begin() + std::ptrdiff_t(end));
      return;
    }
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (box[1][a] - box[0][a] > box[1][axis] - box[0][axis]) axis = a;
    std::sort(order.begin() + std::ptrdiff_t(begin), order.begin() + std::ptrdiff_t(end),
              [&](std::uint32_t x, std::uint32_t y) {
                const double cx = dag.nodes[x].sphere[axis], cy = dag.nodes[y].sphere[axis];
                return cx != cy ? cx < cy : x < y;
              });
    std::uint64_t half = 0;
    std::size_t mid = begin;
    while (mid < end - 1 && half + dag.nodes[order[mid]].triangleCount() <= triangles / 2) {
      half += dag.nodes[order[mid]].triangleCount();
      ++mid;
    }
    if (mid == begin) ++mid;
    split(begin, mid);
    split(mid, end);
  };
  split(0, order.size());
  std::vector<std::uint32_t> index_of(dag.nodes.size(), 0);
  for (std::size_t i = 0; i < finest_.size(); ++i) index_of[finest_[i]] = std::uint32_t(i);
  for (const auto& block : blocks_) {
    Box box = emptyBox();
    for (const std::uint32_t id : block) {
      grow(box, node_boxes_[index_of[id]][0]);
      grow(box, node_boxes_[index_of[id]][1]);
    }
    block_boxes_.push_back(box);
  }
}

BlockTracer::~BlockTracer() = default;

std::shared_ptr<const RayScene> BlockTracer::farField() {
  if (far_level_ < 0 || far_) return far_;
  const auto t0 = Clock::now();
  Mesh mesh;
  std::vector<std::uint32_t> ids;
  for (const PatchNode& n : dag_.nodes) {
    if (n.level != far_level_) continue;
    withGeometry(dag_, n.id, [&](const PatchNode& node) { appendNode(node, mesh, ids); });
  }
  RaySceneOptions options;
  options.frame = frame_;
  options.vertex_ids = std::move(ids);
  options.build_threads = threads_;
  options.compact = mesh.triangleCount() > kCompactTriangles;
  far_ = std::make_shared<const RayScene>(mesh, options);
  build_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
  return far_;
}

std::uint64_t BlockTracer::pointRank(std::uint64_t id) const {
  const std::size_t w = std::size_t(id / 64);
  if (w >= used_bits_.size()) return point_count_;
  const std::uint64_t below = used_bits_[w] & ((std::uint64_t{1} << (id % 64)) - 1);
  return rank_base_[w] + std::uint64_t(std::popcount(below));
}

BlockPoints BlockTracer::blockPoints(std::size_t b, std::vector<std::uint8_t>& shaded) const {
  BlockPoints points;
  points.block = b;
  points.box = block_boxes_[b];
  for (const std::uint32_t id : blocks_[b]) {
    withGeometry(dag_, id, [&](const PatchNode& node) {
      for (std::size_t i = 0; i < node.source_vertices.size(); ++i) {
        const std::uint32_t s = node.source_vertices[i];
        if (shaded[s]) continue;
        shaded[s] = 1;
        points.positions.push_back(node.positions[i]);
        points.normals.push_back(i < node.normals.size() ? node.normals[i] : Vec3f{0, 0, 0});
        points.ids.push_back(s);
      }
    });
  }
  return points;
}

bool BlockTracer::forEachBlockPoints(const std::function<bool(const BlockPoints&)>& visit) {
  std::vector<std::uint8_t> shaded(vertex_count_, 0);
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    if (!visit(blockPoints(b, shaded))) return false;
  }
  return true;
}

bool BlockTracer::forEachBlock(const Visit& visit, const std::function<bool(double)>& progress, bool empty_blocks) {
  std::vector<std::uint8_t> shaded(vertex_count_, 0);
  std::uint64_t total = 0, done = 0;
  for (const auto& block : blocks_)
    for (const std::uint32_t id : block) total += dag_.nodes[id].triangleCount();
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    const auto t0 = Clock::now();
    std::uint64_t own = 0;
    for (const std::uint32_t id : blocks_[b]) own += dag_.nodes[id].triangleCount();
    // The block's own points first (its nodes in block order), then the near field.
    const BlockPoints points = blockPoints(b, shaded);
    std::optional<RayScene> scene;
    {
      Mesh mesh;
      std::vector<std::uint32_t> ids;
      // The block's box grown by the halo: every full-resolution triangle a ray of the block can
      // meet within the halo overlaps it (a little more, per axis, is harmless).
      Box reach = block_boxes_[b];
      float magnitude = 0;
      for (int a = 0; a < 3; ++a) magnitude = std::max({magnitude, std::fabs(reach[0][a]), std::fabs(reach[1][a])});
      const float ulp = std::nextafter(magnitude, 3e38f) - magnitude;  // ray origins move by <= 16 ulp
      const float pad = std::isfinite(halo_) ? halo_ * 1.0001f + frame_.mean_edge * 1e-3f + 64 * ulp : 3e38f;
      for (int a = 0; a < 3; ++a) {
        reach[0][a] = std::max(-3e38f, reach[0][a] - pad);
        reach[1][a] = std::min(3e38f, reach[1][a] + pad);
      }
      std::vector<std::uint32_t> remap;
      std::uint64_t all = 0;
      for (std::size_t i = 0; i < finest_.size(); ++i) {
        all += dag_.nodes[finest_[i]].triangleCount();
        if (!overlaps(node_boxes_[i], reach)) continue;
        withGeometry(dag_, finest_[i], [&](const PatchNode& node) { appendNear(node, reach, mesh, ids, remap); });
      }
      // A near field of the whole model needs no far field: the block traces exactly.
      const std::shared_ptr<const RayScene> far = mesh.triangleCount() < all ? farField() : nullptr;
      largest_near_triangles_ = std::max<std::uint64_t>(largest_near_triangles_, mesh.triangleCount());
      near_triangles_total_ += mesh.triangleCount();
      RaySceneOptions options;
      options.frame = frame_;
      options.vertex_ids = std::move(ids);
      options.build_threads = threads_;
      options.compact = mesh.triangleCount() > kCompactTriangles;
      if (far) {
        options.far_field = far;
        options.far_field_from = halo_;
      }
      scene.emplace(mesh, options);
    }
    build_seconds_ += std::chrono::duration<double>(Clock::now() - t0).count();
    const double lo = total > 0 ? double(done) / double(total) : 0.0;
    const double hi = total > 0 ? double(done + own) / double(total) : 1.0;
    const std::function<bool(double)> block_progress = [&](double f) {
      return !progress || progress(lo + (hi - lo) * f);
    };
    if ((empty_blocks || !points.positions.empty()) && !visit(*scene, points, block_progress)) return false;
    done += own;
    if (progress && !progress(hi)) return false;
  }
  return true;
}

nlohmann::json BlockTracer::metrics() const {
  nlohmann::json m = {{"blocks", blocks_.size()},
                      {"blockTriangles", settings_.block_triangles},
                      {"halo", std::isfinite(halo_) ? double(halo_) : -1.0},
                      {"haloFactor", settings_.halo_factor},
                      {"largestNearTriangles", largest_near_triangles_},
                      {"nearTrianglesTotal", near_triangles_total_}};
  if (far_level_ >= 0) {
    m["farLevel"] = far_level_;
    m["farError"] = far_error_;
    m["farTriangles"] = far_triangle_count_;
  } else {
    m["farLevel"] = nullptr;
  }
  return m;
}

std::vector<float> nodeValuesById(const PatchNode& node, std::span<const float> values, int components) {
  std::vector<float> out(node.source_vertices.size() * std::size_t(components));
  for (std::size_t i = 0; i < node.source_vertices.size(); ++i) {
    const std::size_t s = node.source_vertices[i];
    if ((s + 1) * std::size_t(components) > values.size() || std::isnan(values[s * components])) {
      throw std::runtime_error("node " + std::to_string(node.id) + ": vertex " + std::to_string(s) +
                               " was not shaded by any block");
    }
    for (int c = 0; c < components; ++c) out[i * components + c] = values[s * components + c];
  }
  return out;
}

std::vector<float> blockedTransfer(BlockTracer& tracer, const TransferOptions& options,
                                   const std::function<bool(double)>& progress, std::uint64_t& rays_traced) {
  const int components = options.sh_order < 0 ? 1 : shCoefficientCount(options.sh_order);
  const int sweeps = 1 + (options.obscurance ? 0 : options.bounces);
  const std::size_t size = tracer.vertexCount() * std::size_t(components);
  std::vector<float> previous;
  rays_traced = 0;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    std::vector<float> current(size, std::numeric_limits<float>::quiet_NaN());
    const bool finished = tracer.forEachBlock(
        [&](const RayScene& scene, const BlockPoints& points, const std::function<bool(double)>& block_progress) {
          const std::vector<float> values =
              shadePass(scene, {points.positions, points.normals, points.ids}, options, previous, block_progress);
          if (values.size() != points.positions.size() * std::size_t(components)) return false;
          for (std::size_t i = 0; i < points.ids.size(); ++i) {
            std::copy_n(values.data() + i * components, components, current.data() + points.ids[i] * components);
          }
          rays_traced += std::uint64_t(points.positions.size()) * std::uint64_t(options.rays);
          return true;
        },
        [&](double f) { return !progress || progress((double(sweep) + f) / double(sweeps)); });
    if (!finished) return {};
    previous = std::move(current);
  }
  return previous;
}

}  // namespace patina::bake::lighting
