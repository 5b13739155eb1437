// Test helpers shared by the hierarchy unit tests and the hierarchy hard cases: small in-memory
// meshes and the crack-freeness checks (cuts of the patch DAG against the input's boundary).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>
#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "hierarchy/patch_encoder.h"
#include "mesh/mesh.h"

namespace patina::bake::testing {

using Tri = std::array<std::uint32_t, 3>;
using Edge = std::pair<std::uint32_t, std::uint32_t>;

// A displaced nx-by-ny height field over [0, nx] x [0, ny] (2 nx ny triangles), coloured by
// height; `offset` is the world origin.
inline Mesh makeHeightField(int nx, int ny, double amplitude = 0.3, Vec3d origin = {0, 0, 0}) {
  Mesh mesh;
  mesh.origin = origin;
  const int half_x = nx / 2, half_y = ny / 2;  // the grid is centred on whole cells
  for (int y = 0; y <= ny; ++y)
    for (int x = 0; x <= nx; ++x) {
      double z = amplitude * (std::sin(x * 0.21) * std::cos(y * 0.17) + 0.3 * std::sin(x * 1.3 + y * 0.7));
      mesh.positions.push_back({float(x - half_x), float(y - half_y), float(z)});
      auto c = static_cast<std::uint8_t>(std::clamp(128 + 100 * z / std::max(amplitude, 1e-9), 0.0, 255.0));
      mesh.colors.push_back({c, std::uint8_t(255 - c), 64, 255});
    }
  auto id = [&](int x, int y) { return static_cast<std::uint32_t>(y * (nx + 1) + x); };
  for (int y = 0; y < ny; ++y)
    for (int x = 0; x < nx; ++x) {
      mesh.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      mesh.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  return mesh;
}

// Undirected edges with their use counts, sorted (a sorted vector: fast for 1M triangles).
inline std::vector<std::pair<Edge, int>> edgeCounts(const std::vector<Tri>& tris) {
  std::vector<std::uint64_t> keys;
  keys.reserve(tris.size() * 3);
  for (const Tri& t : tris)
    for (int k = 0; k < 3; ++k) {
      std::uint32_t a = t[k], b = t[(k + 1) % 3];
      if (a == b) continue;
      keys.push_back((std::uint64_t(std::min(a, b)) << 32) | std::max(a, b));
    }
  std::sort(keys.begin(), keys.end());
  std::vector<std::pair<Edge, int>> out;
  for (std::size_t i = 0; i < keys.size();) {
    std::size_t j = i;
    while (j < keys.size() && keys[j] == keys[i]) ++j;
    out.push_back(
        {{static_cast<std::uint32_t>(keys[i] >> 32), static_cast<std::uint32_t>(keys[i])}, static_cast<int>(j - i)});
    i = j;
  }
  return out;
}

// Undirected edges used by exactly one triangle (the boundary), sorted.
inline std::vector<Edge> boundaryEdges(const std::vector<Tri>& tris) {
  std::vector<Edge> out;
  for (const auto& [e, n] : edgeCounts(tris))
    if (n == 1) out.push_back(e);
  return out;
}

inline std::vector<Tri> inputTriangles(const Mesh& mesh) {
  return std::vector<Tri>(mesh.triangles.begin(), mesh.triangles.end());
}

// The triangles a cut draws, as input vertex ids.
inline std::vector<Tri> cutTriangles(const PatchDag& dag, const std::vector<bool>& selected) {
  std::vector<Tri> out;
  for (const PatchNode& node : dag.nodes) {
    if (!selected[node.id]) continue;
    for (const Patch& p : node.patches) {
      if (p.child != kSinkNode && selected[p.child]) continue;
      for (std::uint32_t i = p.triangle_begin; i < p.triangle_begin + p.triangle_count; ++i) {
        const auto& t = node.triangles[i];
        out.push_back({node.source_vertices[t[0]], node.source_vertices[t[1]], node.source_vertices[t[2]]});
      }
    }
  }
  return out;
}

inline std::vector<bool> finestCut(const PatchDag& dag) { return std::vector<bool>(dag.nodes.size(), true); }

inline std::vector<bool> coarsestCut(const PatchDag& dag) {
  std::vector<bool> s(dag.nodes.size(), false);
  for (std::uint32_t r : dag.roots) s[r] = true;
  return s;
}

// A random valid cut: each node with probability p, then closed upward (parents of selected
// nodes selected; nodes have larger ids than their parents).
inline std::vector<bool> randomCut(const PatchDag& dag, std::uint32_t seed, double p = 0.5) {
  std::mt19937 rng(seed);
  std::bernoulli_distribution pick(p);
  std::vector<bool> s(dag.nodes.size(), false);
  for (std::size_t i = 0; i < s.size(); ++i) s[i] = pick(rng);
  for (std::uint32_t r : dag.roots) s[r] = true;
  for (std::size_t i = s.size(); i-- > 0;)
    if (s[i])
      for (std::uint32_t parent : dag.nodes[i].parents) s[parent] = true;
  return s;
}

// Undirected edges used an odd number of times (the boundary modulo 2: an edge used 3 times is a
// hidden crack). For a crack-free cut these are exactly the input's boundary edges. (Edges used 4
// times do occur: two cells' simplifications may both add a chord between the same two locked
// border vertices; that folds no surface open.)
inline std::vector<Edge> oddEdges(const std::vector<Tri>& tris);

}  // namespace patina::bake::testing

// --- decoded chunks (Draco) ---

namespace patina::bake::testing {

struct DecodedPatch {
  std::vector<std::array<float, 3>> positions;  // per decoded point
  std::vector<Tri> triangles;                   // decoded point indices
  std::unique_ptr<draco::Mesh> mesh;
};

// Decodes one standalone Draco bitstream; empty mesh pointer on failure (message in `error`).
inline DecodedPatch decodePatch(const std::uint8_t* data, std::size_t size, std::string* error = nullptr) {
  DecodedPatch out;
  draco::DecoderBuffer buffer;
  buffer.Init(reinterpret_cast<const char*>(data), size);
  draco::Decoder decoder;
  auto result = decoder.DecodeMeshFromBuffer(&buffer);
  if (!result.ok()) {
    if (error) *error = result.status().error_msg_string();
    return out;
  }
  out.mesh = std::move(result).value();
  const draco::PointAttribute* pos = out.mesh->GetAttributeByUniqueId(0);
  if (!pos) {
    if (error) *error = "no attribute with unique id 0";
    out.mesh.reset();
    return out;
  }
  out.positions.resize(out.mesh->num_points());
  for (draco::PointIndex i(0); i < out.mesh->num_points(); ++i) pos->GetMappedValue(i, out.positions[i.value()].data());
  for (draco::FaceIndex f(0); f < out.mesh->num_faces(); ++f) {
    const auto& face = out.mesh->face(f);
    out.triangles.push_back({face[0].value(), face[1].value(), face[2].value()});
  }
  return out;
}

using GridKey = std::array<std::int32_t, 3>;

// The grid cell of a decoded position (Draco dequantizes to origin + q * step in float, within an
// ulp of the grid point, far below step / 2).
inline GridKey gridKey(const nlohmann::json& grid, const std::array<float, 3>& p) {
  const double step = static_cast<double>(grid["range"].get<float>()) / ((1u << grid["bits"].get<int>()) - 1u);
  GridKey q;
  for (int k = 0; k < 3; ++k)
    q[k] = static_cast<std::int32_t>(std::llround((p[k] - grid["origin"][k].get<double>()) / step));
  return q;
}

// The triangles a cut draws, decoded from the chunks and welded by quantized position: vertex
// ids are the values of `weld` (grid cell -> id), which callers may pre-fill with the input's.
struct WeldedCut {  // NOLINT
  std::vector<Tri> triangles;
  std::size_t degenerate = 0;  // triangles whose corners weld together (dropped)
};

inline WeldedCut decodeCut(const nlohmann::json& index, const std::vector<std::vector<std::uint8_t>>& chunks,
                           const std::vector<bool>& selected, std::map<GridKey, std::uint32_t>& weld) {
  WeldedCut cut;
  for (const auto& node : index["nodes"]) {
    const std::uint32_t id = node["id"];
    if (!selected[id]) continue;
    for (const auto& patch : node["patches"]) {
      if (!patch["child"].is_null() && selected[patch["child"].get<std::uint32_t>()]) continue;
      const std::size_t offset = patch["offset"], size = patch["size"];
      DecodedPatch decoded = decodePatch(chunks[id].data() + offset, size);
      if (!decoded.mesh) throw std::runtime_error("patch of node " + std::to_string(id) + " does not decode");
      if (decoded.triangles.size() != patch["triangles"].get<std::size_t>())
        throw std::runtime_error("patch of node " + std::to_string(id) + " has the wrong triangle count");
      std::vector<std::uint32_t> ids(decoded.positions.size());
      for (std::size_t i = 0; i < ids.size(); ++i) {
        auto [it, inserted] =
            weld.emplace(gridKey(index["grid"], decoded.positions[i]), static_cast<std::uint32_t>(weld.size()));
        ids[i] = it->second;
      }
      for (const Tri& t : decoded.triangles) {
        Tri w{ids[t[0]], ids[t[1]], ids[t[2]]};
        if (w[0] == w[1] || w[1] == w[2] || w[0] == w[2]) {
          ++cut.degenerate;
          continue;
        }
        cut.triangles.push_back(w);
      }
    }
  }
  return cut;
}

// The input's triangles welded by quantized position on the model's grid (Draco's arithmetic),
// with ids from `weld`; degenerate triangles after welding are dropped.
inline std::vector<Tri> weldedInput(const Mesh& mesh, const nlohmann::json& grid_json,
                                    std::map<GridKey, std::uint32_t>& weld) {
  PositionGrid grid;
  grid.bits = grid_json["bits"];
  grid.range = grid_json["range"];
  for (int k = 0; k < 3; ++k) grid.origin[k] = grid_json["origin"][k];
  std::vector<std::uint32_t> ids(mesh.positions.size());
  for (std::size_t i = 0; i < ids.size(); ++i)
    ids[i] =
        weld.emplace(quantizePosition(grid, mesh.positions[i]), static_cast<std::uint32_t>(weld.size())).first->second;
  std::vector<Tri> out;
  for (const auto& t : mesh.triangles) {
    Tri w{ids[t[0]], ids[t[1]], ids[t[2]]};
    if (w[0] != w[1] && w[1] != w[2] && w[0] != w[2]) out.push_back(w);
  }
  return out;
}

inline std::vector<Edge> oddEdges(const std::vector<Tri>& tris) {
  std::vector<Edge> out;
  for (const auto& [e, n] : edgeCounts(tris))
    if (n % 2 == 1) out.push_back(e);
  return out;
}

}  // namespace patina::bake::testing
