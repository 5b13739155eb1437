// 3D Tiles 1.1 from the patch DAG: see tileset_writer.h.
#include "export/tileset_writer.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <fstream>
#include <mutex>
#include <numbers>
#include <vector>

#include "export/cut_mesh.h"
#include "export/glb_writer.h"
#include "parallel_for.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/model_index.h"
#include "patina/protocol/scene.h"

namespace patina::bake {

using nlohmann::json;
using protocol::Status;
using protocol::StatusOr;
namespace fs = std::filesystem;

namespace {

using V3 = std::array<double, 3>;
using M4 = std::array<double, 16>;  // column-major

V3 rotate(const std::array<double, 4>& q, const V3& v) {
  const V3 u{q[0], q[1], q[2]};
  auto cross = [](const V3& a, const V3& b) {
    return V3{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  const V3 t = cross(u, v);
  const V3 tt = cross(u, t);
  return {v[0] + 2 * q[3] * t[0] + 2 * tt[0], v[1] + 2 * q[3] * t[1] + 2 * tt[1], v[2] + 2 * q[3] * t[2] + 2 * tt[2]};
}

M4 multiply(const M4& a, const M4& b) {
  M4 c{};
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 4; ++row) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[col * 4 + k];
      c[col * 4 + row] = s;
    }
  return c;
}

M4 translation(const V3& t) { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, t[0], t[1], t[2], 1}; }

Status writeFile(const fs::path& file, const std::string& bytes) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), std::streamsize(bytes.size()));
  if (!out.flush()) return protocol::ioError("cannot write " + file.string());
  return Status::ok();
}

}  // namespace

std::string tileContentName(std::uint32_t node_id) { return "n" + std::to_string(node_id) + ".glb"; }

M4 eastNorthUpToEcef(double latitude_deg, double longitude_deg) {
  constexpr double kSemiMajorAxis = 6378137.0;         // WGS84 semi-major axis, metres
  constexpr double kEccentricity2 = 6.69437999014e-3;  // first eccentricity squared
  const double phi = latitude_deg * std::numbers::pi / 180.0;
  const double lambda = longitude_deg * std::numbers::pi / 180.0;
  const double sp = std::sin(phi), cp = std::cos(phi), sl = std::sin(lambda), cl = std::cos(lambda);
  const double n = kSemiMajorAxis / std::sqrt(1.0 - kEccentricity2 * sp * sp);
  const V3 east{-sl, cl, 0}, north{-sp * cl, -sp * sl, cp}, up{cp * cl, cp * sl, sp};
  const V3 at{n * cp * cl, n * cp * sl, n * (1.0 - kEccentricity2) * sp};
  return {east[0], east[1], east[2], 0, north[0], north[1], north[2], 0,
          up[0],   up[1],   up[2],   0, at[0],    at[1],    at[2],    1};
}

StatusOr<TilesetResult> writeTileset(const fs::path& model, const fs::path& out_dir, const TilesetOptions& options) {
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<catalog::ModelFile> file, catalog::ModelFile::open(model));
  auto parsed = protocol::ModelIndex::parse(file->indexJson());
  if (!parsed.isOk()) return Status(parsed.status().code(), model.string() + ": " + parsed.status().message());
  const protocol::ModelIndex& index = *parsed;
  if (index.nodes.empty() || index.roots.empty()) return protocol::invalidArgument(model.string() + ": no nodes");
  auto frame = exportFrame(index);
  if (!frame.isOk()) return Status(frame.status().code(), model.string() + ": " + frame.status().message());
  GlbFrame tile_frame = *frame;
  tile_frame.translation = {0, 0, 0};
  tile_frame.draco_speed = options.draco_speed;
  const double m = frame->metres_per_unit;
  // A model vector in the tileset frame: turned up -> +Y (the GLB), then glTF's y-up -> z-up.
  auto toTiles = [&](const V3& v) {
    const V3 g = rotate(frame->rotation, v);
    return V3{g[0] * m, -g[2] * m, g[1] * m};
  };

  // The root transform.
  TilesetResult result;
  const V3 origin = toTiles(index.origin);
  M4 root_transform = translation(origin);
  auto scene = protocol::parseScene(file->sceneJson());
  if (scene.isOk() && scene->kind == protocol::SceneKind::kSite && scene->sun) {
    result.georeferenced = true;
    // The bounding box's horizontal centre at the site's point, z = 0 at height 0.
    V3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (int corner = 0; corner < 8; ++corner) {
      const V3 c{corner & 1 ? index.bounds_max[0] : index.bounds_min[0],
                 corner & 2 ? index.bounds_max[1] : index.bounds_min[1],
                 corner & 4 ? index.bounds_max[2] : index.bounds_min[2]};
      const V3 t = toTiles(c);
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], t[k] + origin[k]);
        hi[k] = std::max(hi[k], t[k] + origin[k]);
      }
    }
    const double n = scene->sun->north_azimuth_deg * std::numbers::pi / 180.0;
    // Model +y is northAzimuthDeg anticlockwise (seen from above) from north: east = x cos N -
    // y sin N, north = x sin N + y cos N (protocol/README.md sunmask "Frame").
    const M4 turn{std::cos(n), std::sin(n), 0, 0, -std::sin(n), std::cos(n), 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    const V3 centre{-(lo[0] + hi[0]) / 2 + origin[0], -(lo[1] + hi[1]) / 2 + origin[1], origin[2]};
    root_transform =
        multiply(eastNorthUpToEcef(scene->sun->latitude, scene->sun->longitude), multiply(turn, translation(centre)));
  }

  // The tree: each node under its primary parent (the one whose patch towards it is largest).
  const std::size_t n = index.nodes.size();
  std::vector<std::int64_t> primary(n, -1);
  std::vector<std::uint64_t> primary_triangles(n, 0);
  for (const protocol::IndexNode& node : index.nodes) {
    for (const protocol::IndexPatch& patch : node.patches) {
      if (!patch.child) continue;
      const std::uint32_t c = *patch.child;
      if (primary[c] < 0 || patch.triangles > primary_triangles[c]) {
        primary[c] = node.id;
        primary_triangles[c] = patch.triangles;
      }
    }
    // A child with no patch (possible in a DAG that spilt cells) still needs a place.
    for (std::uint32_t c : node.children)
      if (primary[c] < 0) primary[c] = node.id;
  }
  std::vector<std::vector<std::uint32_t>> tree_children(n);
  for (std::uint32_t c = 0; c < n; ++c)
    if (primary[c] >= 0) tree_children[std::size_t(primary[c])].push_back(c);

  // The contents, several nodes at a time (each GLB is one Draco encode).
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return protocol::ioError("cannot create " + out_dir.string() + ": " + ec.message());
  std::vector<Status> statuses(n, Status::ok());
  std::vector<std::uint64_t> sizes(n, 0);
  std::atomic<std::size_t> done{0};
  std::mutex progress_mutex;
  parallelForEach(n, options.threads, [&](std::size_t i) {
    if (options.cancelled && options.cancelled()) {
      statuses[i] = protocol::failedPrecondition("cancelled");
      return;
    }
    const protocol::IndexNode& node = index.nodes[i];
    std::vector<protocol::CutPatch> patches;
    for (std::size_t p = 0; p < node.patches.size(); ++p) patches.push_back({node.id, std::uint32_t(p)});
    auto mesh = decodeCut(*file, index, patches, model.string(), 1);
    if (!mesh.isOk()) {
      statuses[i] = mesh.status();
      return;
    }
    json extras = {{"patina", options.provenance}};
    extras["patina"]["node"] = node.id;
    extras["patina"]["level"] = node.level;
    extras["patina"]["errorMetres"] = node.error * m;
    extras["patina"]["attributes"] = glbAttributeNotes(*mesh);
    auto glb = encodeGlb(*mesh, tile_frame, extras);
    if (!glb.isOk()) {
      statuses[i] = Status(glb.status().code(), "node " + std::to_string(node.id) + ": " + glb.status().message());
      return;
    }
    statuses[i] = writeFile(out_dir / tileContentName(node.id), glb->bytes);
    sizes[i] = glb->bytes.size();
    const std::size_t finished = ++done;
    if (options.progress) {
      std::lock_guard lock(progress_mutex);
      options.progress(double(finished) / double(n));
    }
  });
  for (const Status& s : statuses)
    if (!s.isOk()) return s;

  auto tileOf = [&](auto&& self, std::uint32_t id) -> json {
    const protocol::IndexNode& node = index.nodes[id];
    const V3 c = toTiles({node.sphere[0], node.sphere[1], node.sphere[2]});
    json tile = {{"boundingVolume", {{"sphere", {c[0], c[1], c[2], node.sphere[3] * m}}}},
                 {"geometricError", node.error * m},
                 {"refine", "REPLACE"},
                 {"content", {{"uri", tileContentName(id)}}}};
    json children = json::array();
    for (std::uint32_t c2 : tree_children[id]) children.push_back(self(self, c2));
    if (!children.empty()) tile["children"] = std::move(children);
    ++result.tiles;
    return tile;
  };
  json root;
  double root_error = 0;
  for (std::uint32_t r : index.roots) root_error = std::max(root_error, index.nodes[r].error * m);
  if (index.roots.size() == 1) {
    root = tileOf(tileOf, index.roots[0]);
  } else {
    // One tile over the roots: their spheres' union, no content.
    json children = json::array();
    V3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
    for (std::uint32_t r : index.roots) {
      children.push_back(tileOf(tileOf, r));
      const auto& s = index.nodes[r].sphere;
      const V3 c = toTiles({s[0], s[1], s[2]});
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min(lo[k], c[k] - s[3] * m);
        hi[k] = std::max(hi[k], c[k] + s[3] * m);
      }
    }
    const V3 c{(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
    const double r = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) +
                               (hi[2] - lo[2]) * (hi[2] - lo[2])) /
                     2;
    root = {{"boundingVolume", {{"sphere", {c[0], c[1], c[2], r}}}},
            {"geometricError", root_error},
            {"refine", "REPLACE"},
            {"children", children}};
    ++result.tiles;
  }
  root["transform"] = root_transform;
  // The error of showing nothing at all: the roots' error doubled (at least their radius, so a
  // model whose roots are exact still appears from afar).
  double nothing = 2 * root_error;
  for (std::uint32_t r : index.roots) nothing = std::max(nothing, index.nodes[r].sphere[3] * m);
  json provenance = options.provenance;
  provenance["georeferenced"] = result.georeferenced;
  provenance["tree"] = "each node under its primary parent (the parent with the largest patch towards it)";
  const json tileset = {{"asset",
                         {{"version", "1.1"},
                          {"generator", "Patina (patina-bake export --tiles)"},
                          {"extras", {{"patina", provenance}}}}},
                        {"geometricError", nothing},
                        {"root", root}};
  const std::string text = tileset.dump(1);
  PATINA_RETURN_IF_ERROR(writeFile(out_dir / "tileset.json", text));
  result.contents = n;
  result.bytes = text.size();
  for (std::uint64_t s : sizes) result.bytes += s;
  return result;
}

}  // namespace patina::bake
