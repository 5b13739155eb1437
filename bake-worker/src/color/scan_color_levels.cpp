// levelScanColors (color/scan_color.h): the scan's colour on the coarse nodes, each vertex the
// area-weighted mean of the finest vertices it stands for. Apart from the texture transfer so
// that the readers (and their fuzzers) do not link the hierarchy.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "color/color_space.h"
#include "color/scan_color.h"
#include "hierarchy/node_store.h"
#include "parallel_for.h"

namespace patina::bake::color {
namespace {

// Nearest-vertex search on a uniform grid of cell `cell`: its cells in one open-addressing table
// over the vertex ids sorted by cell. A search visits shells of cells outward from the query's
// cell and stops once no unsearched cell can hold a nearer vertex, so it costs what the distance
// to the nearest vertex costs, not what the radius allows.
class CellTable {
 public:
  CellTable(const std::vector<Vec3f>& points, double cell) : points_(points), cell_(cell) {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed(points.size());
    for (std::uint32_t i = 0; i < points.size(); ++i) keyed[i] = {key(cellOf(points[i])), i};
    std::sort(keyed.begin(), keyed.end());
    order_.resize(keyed.size());
    std::size_t runs = 0;
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      order_[i] = keyed[i].second;
      if (i == 0 || keyed[i].first != keyed[i - 1].first) ++runs;
    }
    std::size_t size = 16;
    while (size < 2 * runs) size *= 2;
    mask_ = size - 1;
    slots_.assign(size, Slot{});
    for (std::size_t begin = 0; begin < keyed.size();) {
      std::size_t end = begin + 1;
      while (end < keyed.size() && keyed[end].first == keyed[begin].first) ++end;
      std::size_t at = slotOf(keyed[begin].first);
      while (slots_[at].end != 0) at = (at + 1) & mask_;
      slots_[at] = {keyed[begin].first, std::uint32_t(begin), std::uint32_t(end)};
      begin = end;
    }
  }

  struct Found {
    std::uint32_t id = UINT32_MAX;  // the nearest within the radius (the lowest id among equally near ones)
    bool settled = false;           // false: the search stopped at max_shell before it could tell
  };
  // The nearest point within `radius` of p, searching at most `max_shell` shells.
  Found nearest(const Vec3f& p, double radius, std::int64_t max_shell) const {
    const auto c = cellOf(p);
    const auto reach = static_cast<std::int64_t>(std::ceil(radius / cell_));
    Found found;
    double best_d2 = radius * radius;
    const auto visit = [&](std::int64_t dx, std::int64_t dy, std::int64_t dz) {
      const Slot* slot = find(key({c[0] + dx, c[1] + dy, c[2] + dz}));
      if (slot == nullptr) return;
      for (std::uint32_t k = slot->begin; k < slot->end; ++k) {
        const std::uint32_t i = order_[k];
        const double x = double(points_[i][0]) - p[0], y = double(points_[i][1]) - p[1],
                     z = double(points_[i][2]) - p[2];
        const double d2 = x * x + y * y + z * z;
        if (d2 < best_d2 || (d2 == best_d2 && i < found.id)) {
          best_d2 = d2;
          found.id = i;
        }
      }
    };
    for (std::int64_t r = 0; r <= std::min(reach, max_shell); ++r) {
      // The shell of cells at Chebyshev distance r from p's cell.
      for (std::int64_t dx = -r; dx <= r; ++dx) {
        for (std::int64_t dy = -r; dy <= r; ++dy) {
          if (dx == -r || dx == r || dy == -r || dy == r) {
            for (std::int64_t dz = -r; dz <= r; ++dz) visit(dx, dy, dz);
          } else {
            visit(dx, dy, -r);
            if (r > 0) visit(dx, dy, r);
          }
        }
      }
      // Every unsearched cell is at least r cells from p (p lies inside its own cell).
      const double searched = double(r) * cell_;
      if ((found.id != UINT32_MAX && best_d2 < searched * searched) || r == reach) {
        found.settled = true;
        break;
      }
    }
    return found;
  }

 private:
  struct Slot {
    std::uint64_t key = 0;
    std::uint32_t begin = 0, end = 0;  // end 0: empty
  };
  std::array<std::int64_t, 3> cellOf(const Vec3f& p) const {
    return {static_cast<std::int64_t>(std::floor(p[0] / cell_)), static_cast<std::int64_t>(std::floor(p[1] / cell_)),
            static_cast<std::int64_t>(std::floor(p[2] / cell_))};
  }
  // Distinct cells may share a key: their vertices are then searched together, which costs a
  // few distance tests and changes no answer (every candidate's distance is measured).
  static std::uint64_t key(const std::array<std::int64_t, 3>& c) {
    return (static_cast<std::uint64_t>(c[0]) * 0x9E3779B185EBCA87ull) ^
           (static_cast<std::uint64_t>(c[1]) * 0xC2B2AE3D27D4EB4Full) ^
           (static_cast<std::uint64_t>(c[2]) * 0x165667B19E3779F9ull);
  }
  std::size_t slotOf(std::uint64_t k) const {
    return std::size_t((k ^ (k >> 31)) * 0xBF58476D1CE4E5B9ull >> 20) & mask_;
  }
  const Slot* find(std::uint64_t k) const {
    for (std::size_t at = slotOf(k);; at = (at + 1) & mask_) {
      const Slot& slot = slots_[at];
      if (slot.end == 0) return nullptr;
      if (slot.key == k) return &slot;
    }
  }
  const std::vector<Vec3f>& points_;
  double cell_;
  std::vector<std::uint32_t> order_;  // vertex ids sorted by cell key, then id
  std::vector<Slot> slots_;
  std::size_t mask_ = 0;
};

// Nearest-vertex queries on one node's vertices: a grid of cell `cell` (about an edge: most
// queries settle within its first shell) and one kCoarse times coarser for the queries it does
// not settle in kFineShells shells. A simplified node's vertices are sparse where its surface is
// flat, and there the nearest vertex lies several fine cells away: on a 10M-triangle relief 21 %
// of the queries searched 3-12 shells of fine cells, mostly empty, 86 % of the cells probed.
// Both grids answer the same nearest (the lowest id among equally near ones), so which one
// settles a query changes nothing. (1 fine shell and 3x: bakeColor 29.6 s on that relief at one
// thread; 1 and 4x 31.9 s, 2 and 4x 36.5 s, 2 and 6x 33.5 s, every one byte-identical.)
class VertexGrid {
 public:
  VertexGrid(const std::vector<Vec3f>& points, double cell)
      : fine_(points, cell > 0 ? cell : 1), coarse_(points, kCoarse * (cell > 0 ? cell : 1)) {}

  // The nearest point within `radius` of p (the lowest id among equally near ones), or UINT32_MAX.
  std::uint32_t nearest(const Vec3f& p, double radius) const {
    const CellTable::Found near = fine_.nearest(p, radius, kFineShells);
    if (near.settled) return near.id;
    return coarse_.nearest(p, radius, std::numeric_limits<std::int64_t>::max()).id;
  }

 private:
  static constexpr double kCoarse = 3;
  static constexpr std::int64_t kFineShells = 1;
  CellTable fine_, coarse_;
};

double distance(const Vec3f& a, const Vec3f& b) {
  const double x = double(a[0]) - b[0], y = double(a[1]) - b[1], z = double(a[2]) - b[2];
  return std::sqrt(x * x + y * y + z * z);
}

}  // namespace

void vertexAreas(const PatchNode& node, std::vector<double>& area, std::vector<double>& longest) {
  area.assign(node.vertexCount(), 0);
  longest.assign(node.vertexCount(), 0);
  for (const Triangle16& t : node.triangles) {
    const Vec3f& a = node.positions[t[0]];
    const Vec3f& b = node.positions[t[1]];
    const Vec3f& c = node.positions[t[2]];
    const double ux = double(b[0]) - a[0], uy = double(b[1]) - a[1], uz = double(b[2]) - a[2];
    const double vx = double(c[0]) - a[0], vy = double(c[1]) - a[1], vz = double(c[2]) - a[2];
    const double x = uy * vz - uz * vy, y = uz * vx - ux * vz, z = ux * vy - uy * vx;
    const double third = std::sqrt(x * x + y * y + z * z) / 6.0;
    const double ab = distance(a, b), bc = distance(b, c), ca = distance(c, a);
    for (int k = 0; k < 3; ++k) area[t[std::size_t(k)]] += third;
    longest[t[0]] = std::max({longest[t[0]], ab, ca});
    longest[t[1]] = std::max({longest[t[1]], ab, bc});
    longest[t[2]] = std::max({longest[t[2]], bc, ca});
  }
}

std::vector<std::uint32_t> finestBelow(const PatchDag& dag, const PatchNode& node) {
  std::vector<std::uint32_t> out, stack(node.children.begin(), node.children.end());
  std::vector<bool> seen(dag.nodes.size(), false);
  while (!stack.empty()) {
    const std::uint32_t id = stack.back();
    stack.pop_back();
    if (seen[id]) continue;
    seen[id] = true;
    const PatchNode& n = dag.nodes[id];
    if (n.children.empty()) {
      out.push_back(id);
    } else {
      stack.insert(stack.end(), n.children.begin(), n.children.end());
    }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::vector<Rgba8>> levelScanColors(const PatchDag& dag, int threads) {
  const std::size_t n = dag.nodes.size();
  std::vector<std::vector<Rgb>> linear(n);  // per node, per vertex
  int top = 0;
  for (const PatchNode& node : dag.nodes) top = std::max(top, node.level);
  for (int level = 0; level <= top; ++level) {
    std::vector<std::size_t> ids;
    for (const PatchNode& node : dag.nodes) {
      if (node.level == level) ids.push_back(node.id);
    }
    // Each node's geometry alone (loadNodeGeometry: from a streamed DAG's store one node at a
    // time per thread, or copied from an in-memory one); its children from the DAG.
    parallelForEach(ids.size(), threads, [&](std::size_t i) {
      const PatchNode& stored = dag.nodes[ids[i]];
      const PatchNode node = loadNodeGeometry(dag, stored.id);
      std::vector<Rgb>& out = linear[node.id];
      out.resize(node.vertexCount());
      for (std::size_t v = 0; v < node.vertexCount(); ++v) {
        const Rgba8& c = node.colors.at(v);
        out[v] = {srgb8ToLinear(c[0]), srgb8ToLinear(c[1]), srgb8ToLinear(c[2])};
      }
      if (stored.children.empty() || node.vertexCount() == 0) return;
      std::vector<double> area, longest;
      vertexAreas(node, area, longest);
      std::vector<double> sorted = longest;
      std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
      const double grid_cell = std::max(sorted[sorted.size() / 2], 1e-12);
      const VertexGrid grid(node.positions, grid_cell);
      // No vertex is taken farther than its longest edge, so none farther than the longest of all.
      const double reach = *std::max_element(longest.begin(), longest.end());
      // No vertex of the node is within `reach` of a finest vertex outside its bounds grown by
      // it: the parts of shared finest nodes that other parents replace are skipped unsearched.
      std::array<double, 3> low{}, high{};
      for (std::size_t a = 0; a < 3; ++a) low[a] = high[a] = node.positions[0][a];
      for (const Vec3f& q : node.positions) {
        for (std::size_t a = 0; a < 3; ++a) {
          low[a] = std::min(low[a], double(q[a]));
          high[a] = std::max(high[a], double(q[a]));
        }
      }
      for (std::size_t a = 0; a < 3; ++a) {
        low[a] -= reach;
        high[a] += reach;
      }
      const auto near_node = [&](const Vec3f& q) {
        for (std::size_t a = 0; a < 3; ++a) {
          if (double(q[a]) < low[a] || double(q[a]) > high[a]) return false;
        }
        return true;
      };
      std::vector<std::array<double, 4>> sum(node.vertexCount(), {0, 0, 0, 0});
      std::vector<double> child_area, child_longest;
      for (std::uint32_t c : finestBelow(dag, stored)) {
        const PatchNode child = loadNodeGeometry(dag, c);
        vertexAreas(child, child_area, child_longest);
        for (std::size_t u = 0; u < child.vertexCount(); ++u) {
          if (child_area[u] <= 0 || !near_node(child.positions[u])) continue;
          const std::uint32_t v = grid.nearest(child.positions[u], reach);
          if (v == UINT32_MAX || distance(node.positions[v], child.positions[u]) > longest[v]) continue;
          const Rgba8& col = child.colors[u];
          const Rgb lin{srgb8ToLinear(col[0]), srgb8ToLinear(col[1]), srgb8ToLinear(col[2])};
          for (int ch = 0; ch < 3; ++ch) sum[v][std::size_t(ch)] += child_area[u] * lin[std::size_t(ch)];
          sum[v][3] += child_area[u];
        }
      }
      for (std::size_t v = 0; v < node.vertexCount(); ++v) {
        if (sum[v][3] <= 0) continue;
        out[v] = {float(sum[v][0] / sum[v][3]), float(sum[v][1] / sum[v][3]), float(sum[v][2] / sum[v][3])};
      }
    });
  }
  std::vector<std::vector<Rgba8>> result(n);
  for (std::size_t id = 0; id < n; ++id) {
    result[id].reserve(linear[id].size());
    for (const Rgb& c : linear[id])
      result[id].push_back({linearToSrgb8(c[0]), linearToSrgb8(c[1]), linearToSrgb8(c[2]), 255});
  }
  return result;
}

}  // namespace patina::bake::color
