// Section profiles: see section_profile.h.
#include "print/section_profile.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <unordered_map>

namespace patina::bake {
namespace {

using V3 = std::array<double, 3>;

double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 normalized(V3 v) {
  const double n = std::sqrt(dot(v, v));
  for (double& c : v) c /= n;
  return v;
}

// A position's bit pattern: border vertices repeat bit-identically across patches.
using Bits = std::array<std::uint32_t, 3>;
Bits bitsOf(const Vec3f& p) {
  return {std::bit_cast<std::uint32_t>(p[0]), std::bit_cast<std::uint32_t>(p[1]), std::bit_cast<std::uint32_t>(p[2])};
}

// An edge by its two end positions, smaller bit pattern first.
struct EdgeKey {
  std::array<std::uint32_t, 6> ends;
  bool operator==(const EdgeKey& o) const = default;
};
struct EdgeKeyHash {
  std::size_t operator()(const EdgeKey& k) const {
    std::uint64_t h = 1469598103934665603ULL;
    for (std::uint32_t b : k.ends) h = (h ^ b) * 1099511628211ULL;
    return std::size_t(h);
  }
};

EdgeKey edgeKey(const Vec3f& a, const Vec3f& b) {
  const Bits ba = bitsOf(a), bb = bitsOf(b);
  const bool swap = bb < ba;
  const Bits& first = swap ? bb : ba;
  const Bits& second = swap ? ba : bb;
  EdgeKey k{};
  std::copy(first.begin(), first.end(), k.ends.begin());
  std::copy(second.begin(), second.end(), k.ends.begin() + 3);
  return k;
}

std::string number(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.9g", v);
  return buffer;
}

}  // namespace

PlaneBasis sectionBasis(const protocol::SectionPlane& plane, const std::array<double, 3>& up) {
  const V3 n = plane.normal;
  V3 y_axis{0, 0, 0};
  for (const V3& candidate : {up, V3{0, 1, 0}, V3{0, 0, 1}}) {
    const double along = dot(candidate, n);
    if (std::fabs(along) < 0.99) {
      y_axis = normalized({candidate[0] - along * n[0], candidate[1] - along * n[1], candidate[2] - along * n[2]});
      break;
    }
  }
  PlaneBasis basis;
  basis.point = plane.point;
  basis.axis_y = y_axis;
  // Looking along -n: right = (-n) x y.
  basis.axis_x = cross({-n[0], -n[1], -n[2]}, y_axis);
  return basis;
}

std::vector<Polyline> sectionProfile(const PrintSurface& surface, const PlaneBasis& basis,
                                     const std::array<double, 3>& normal) {
  const std::size_t vertex_count = surface.positions.size();
  std::vector<double> side(vertex_count);
  for (std::size_t i = 0; i < vertex_count; ++i) {
    const Vec3f& p = surface.positions[i];
    side[i] =
        (p[0] - basis.point[0]) * normal[0] + (p[1] - basis.point[1]) * normal[1] + (p[2] - basis.point[2]) * normal[2];
  }
  auto positive = [&](std::uint32_t v) { return side[v] >= 0.0; };
  // Crossing points, one per crossed edge (shared by the two triangles of the edge).
  std::unordered_map<EdgeKey, std::uint32_t, EdgeKeyHash> point_of;
  std::vector<std::array<double, 2>> points;
  std::vector<std::array<std::uint32_t, 2>> segments;
  auto crossing = [&](std::uint32_t a, std::uint32_t b) {
    const Vec3f& pa = surface.positions[a];
    const Vec3f& pb = surface.positions[b];
    const EdgeKey key = edgeKey(pa, pb);
    auto [it, inserted] = point_of.try_emplace(key, std::uint32_t(points.size()));
    if (inserted) {
      // From the edge's canonical first end, so both triangles compute the same point.
      const bool swap = bitsOf(pb) < bitsOf(pa);
      const std::uint32_t from = swap ? b : a, to = swap ? a : b;
      const Vec3f& p0 = surface.positions[from];
      const Vec3f& p1 = surface.positions[to];
      const double t = side[from] / (side[from] - side[to]);
      V3 p{};
      for (std::size_t k = 0; k < 3; ++k) p[k] = p0[k] + t * (double(p1[k]) - p0[k]) - basis.point[k];
      points.push_back({dot(p, basis.axis_x), dot(p, basis.axis_y)});
    }
    return it->second;
  };
  for (const Triangle& tri : surface.triangles) {
    const bool s0 = positive(tri[0]), s1 = positive(tri[1]), s2 = positive(tri[2]);
    if (s0 == s1 && s1 == s2) continue;
    std::array<std::uint32_t, 2> segment{};
    int found = 0;
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = tri[std::size_t(e)], b = tri[std::size_t((e + 1) % 3)];
      if (positive(a) != positive(b)) segment[std::size_t(found++)] = crossing(a, b);
    }
    if (found == 2 && segment[0] != segment[1]) segments.push_back(segment);
  }
  // Chain: adjacency of crossing points through segments.
  std::vector<std::vector<std::uint32_t>> touching(points.size());
  for (std::uint32_t s = 0; s < segments.size(); ++s) {
    touching[segments[s][0]].push_back(s);
    touching[segments[s][1]].push_back(s);
  }
  std::vector<bool> used(segments.size(), false);
  auto walk = [&](std::uint32_t start_point, std::uint32_t first_segment) {
    std::vector<std::uint32_t> chain = {start_point};
    std::uint32_t at = start_point, segment = first_segment;
    while (true) {
      used[segment] = true;
      const std::uint32_t next = segments[segment][0] == at ? segments[segment][1] : segments[segment][0];
      chain.push_back(next);
      at = next;
      std::uint32_t following = UINT32_MAX;
      for (std::uint32_t s : touching[at]) {
        if (!used[s]) {
          following = s;
          break;
        }
      }
      if (following == UINT32_MAX) break;
      segment = following;
    }
    return chain;
  };
  std::vector<Polyline> loops, open;
  auto emit = [&](const std::vector<std::uint32_t>& chain, bool closed) {
    Polyline line;
    line.closed = closed;
    const std::size_t n = closed ? chain.size() - 1 : chain.size();
    for (std::size_t i = 0; i < n; ++i) line.points.push_back(points[chain[i]]);
    if (line.points.size() >= 2) (closed ? loops : open).push_back(std::move(line));
  };
  // Open pieces start at points with one segment (the scan's boundary), then the loops.
  for (std::uint32_t p = 0; p < points.size(); ++p) {
    if (touching[p].size() != 1 || used[touching[p][0]]) continue;
    emit(walk(p, touching[p][0]), false);
  }
  for (std::uint32_t s = 0; s < segments.size(); ++s) {
    if (used[s]) continue;
    const std::vector<std::uint32_t> chain = walk(segments[s][0], s);
    emit(chain, chain.size() > 2 && chain.front() == chain.back());
  }
  for (Polyline& line : open) loops.push_back(std::move(line));
  return loops;
}

std::string profileSvg(const std::vector<Polyline>& profile, const PlaneBasis& basis,
                       const std::array<double, 3>& normal, const std::string& units, double mm_per_unit) {
  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Polyline& line : profile) {
    for (const auto& p : line.points) {
      x0 = std::min(x0, p[0]);
      x1 = std::max(x1, p[0]);
      y0 = std::min(y0, -p[1]);
      y1 = std::max(y1, -p[1]);
    }
  }
  if (profile.empty()) x0 = y0 = x1 = y1 = 0;
  const double margin = std::max(1e-9, 0.01 * std::max(x1 - x0, y1 - y0));
  x0 -= margin;
  y0 -= margin;
  x1 += margin;
  y1 += margin;
  const double stroke = 0.002 * std::max(x1 - x0, y1 - y0);
  auto vec = [](const V3& v) { return number(v[0]) + "," + number(v[1]) + "," + number(v[2]); };
  std::string svg = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  svg.append("<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"")
      .append(number(x0) + " " + number(y0) + " " + number(x1 - x0) + " " + number(y1 - y0))
      .append("\" width=\"")
      .append(number((x1 - x0) * mm_per_unit))
      .append("mm\" height=\"")
      .append(number((y1 - y0) * mm_per_unit))
      .append("mm\">\n");
  svg.append("<!-- patina section profile; units ")
      .append(units)
      .append("; plane point ")
      .append(vec(basis.point))
      .append(" normal ")
      .append(vec(normal))
      .append("; svg x = axis ")
      .append(vec(basis.axis_x))
      .append(", svg -y = axis ")
      .append(vec(basis.axis_y))
      .append(" (model frame, relative to the index origin) -->\n");
  svg.append("<g fill=\"none\" stroke=\"black\" stroke-width=\"").append(number(stroke)).append("\">\n");
  for (const Polyline& line : profile) {
    svg.append(line.closed ? "<polygon points=\"" : "<polyline points=\"");
    for (std::size_t i = 0; i < line.points.size(); ++i) {
      if (i > 0) svg.append(" ");
      svg.append(number(line.points[i][0])).append(",").append(number(-line.points[i][1]));
    }
    svg.append("\"/>\n");
  }
  svg.append("</g>\n</svg>\n");
  return svg;
}

}  // namespace patina::bake
