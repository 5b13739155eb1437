// Bucketed by the smaller endpoint: pass 1 counts each vertex's edges to higher-numbered
// vertices; then vertex ranges whose edges fit the bucket buffer are filled and each vertex's
// short bucket sorted, so equal edges are adjacent. OpenMesh's half-edge structure would answer
// the same question but costs ~100 bytes per vertex, several times the mesh (docs/benchmarks.md).
#include "mesh/mesh_edges.h"

#include <algorithm>
#include <array>
#include <vector>

namespace patina::bake {

EdgeCensus countEdges(const Mesh& mesh) {
  // Extra memory: 4 bytes per vertex for the counts plus a bucket buffer sized so both stay
  // within 25% of the mesh's own size (ingest's peak-memory target is 1.5x the mesh); each
  // extra pass re-reads the triangles, which is cheap next to parsing them.
  const std::size_t nv = mesh.positions.size();
  const std::size_t mesh_bytes = nv * sizeof(Vec3f) + mesh.normals.size() * sizeof(Vec3f) +
                                 mesh.colors.size() * sizeof(Rgba8) + mesh.triangles.size() * sizeof(Triangle);
  const std::size_t budget_bytes = mesh_bytes / 4 > nv * 4 ? mesh_bytes / 4 - nv * 4 : 0;
  const std::size_t bucket_entries = std::max<std::size_t>(budget_bytes / 4, std::size_t{1} << 16);
  EdgeCensus census;
  if (nv == 0 || mesh.triangles.empty()) return census;
  // Entries per vertex (as smaller endpoint), later turned into per-range offsets in place.
  // Alongside, the smallest and largest vertex of each block of triangles: scans number
  // vertices coherently, so a pass over a vertex range only has to visit a few blocks.
  constexpr std::size_t kBlock = 4096;
  const std::size_t nt = mesh.triangles.size();
  std::vector<std::array<std::uint32_t, 2>> block_range((nt + kBlock - 1) / kBlock);
  std::vector<std::uint32_t> slot(nv, 0);
  for (std::size_t b = 0; b < block_range.size(); ++b) {
    std::uint32_t lo_v = 0xffffffffu, hi_v = 0;
    const std::size_t end = std::min(nt, (b + 1) * kBlock);
    for (std::size_t i = b * kBlock; i < end; ++i) {
      const Triangle& t = mesh.triangles[i];
      ++slot[std::min(t[0], t[1])];
      ++slot[std::min(t[1], t[2])];
      ++slot[std::min(t[2], t[0])];
      lo_v = std::min({lo_v, t[0], t[1], t[2]});
      hi_v = std::max({hi_v, t[0], t[1], t[2]});
    }
    block_range[b] = {lo_v, hi_v};
  }
  std::vector<std::uint32_t> bucket;
  std::size_t lo = 0;
  while (lo < nv) {
    // The range [lo, hi) whose entries fit the buffer (at least one vertex).
    std::size_t hi = lo;
    std::size_t total = 0;
    while (hi < nv && (hi == lo || total + slot[hi] <= bucket_entries)) total += slot[hi++];
    // Counts -> start offsets within the range, in place; filling advances each vertex's
    // offset to its end, which is the next vertex's start.
    std::uint32_t running = 0;
    for (std::size_t v = lo; v < hi; ++v) {
      const std::uint32_t c = slot[v];
      slot[v] = running;
      running += c;
    }
    bucket.resize(total);
    for (std::size_t blk = 0; blk < block_range.size(); ++blk) {
      // An edge's smaller end lies in [lo, hi) only if the block touches that range.
      if (block_range[blk][1] < lo || block_range[blk][0] >= hi) continue;
      const std::size_t end = std::min(nt, (blk + 1) * kBlock);
      for (std::size_t i = blk * kBlock; i < end; ++i) {
        const Triangle& t = mesh.triangles[i];
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t a = t[k], b = t[(k + 1) % 3];
          const std::uint32_t small = std::min(a, b);
          if (small < lo || small >= hi) continue;
          bucket[slot[small]++] = std::max(a, b);
        }
      }
    }
    std::uint32_t start = 0;
    for (std::size_t v = lo; v < hi; ++v) {
      auto first = bucket.begin() + start;
      auto last = bucket.begin() + slot[v];
      start = slot[v];
      if (last - first > 16) {
        std::sort(first, last);
      } else {
        for (auto i = first + 1; i < last; ++i) {  // buckets are short: insertion sort
          const std::uint32_t x = *i;
          auto j = i;
          for (; j > first && *(j - 1) > x; --j) *j = *(j - 1);
          *j = x;
        }
      }
      for (auto it = first; it != last;) {
        auto run_end = it + 1;
        while (run_end != last && *run_end == *it) ++run_end;
        const auto uses = run_end - it;
        ++census.edges;
        if (uses == 1) ++census.boundary_edges;
        else if (uses > 2) ++census.non_manifold_edges;
        it = run_end;
      }
    }
    lo = hi;
  }
  return census;
}

}  // namespace patina::bake
