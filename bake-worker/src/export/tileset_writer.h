// A published version as a 3D Tiles 1.1 tileset (issue 16: exports; docs/export.md): one tile per
// node of the patch DAG, its content the node's patches as a GLB (glb_writer.h, the same
// attributes as the GLB export), REPLACE refinement, `geometricError` the node's error in metres,
// `boundingVolume.sphere` the node's saturated sphere. 3D Tiles needs a tree and the DAG is not
// one: each node hangs under the parent whose patch towards it is largest (its "primary parent");
// the other parents refine into it only through their own tiles (docs/export.md "What a tree
// loses"). Several roots sit under one root tile without content.
//
// Frames: tile GLBs are glTF (y-up, metres, the model's up turned to +Y, no translation); 3D Tiles
// turns them z-up, so the tileset frame is the model's frame in metres with its up along +Z. The
// root tile's transform places it: for a georeferenced site (scene kind "site" with `sun`: its
// latitude and longitude) east-north-up at that point on the WGS84 ellipsoid (height 0), turned by
// `sun.northAzimuthDeg`, the bounding box's horizontal centre at the point and the model's z = 0 at
// height 0; otherwise just the model's origin in metres (a local frame; viewers place it).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "patina/catalog/model_file.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct TilesetOptions {
  int threads = 0;
  int draco_speed = 3;
  nlohmann::json provenance = nlohmann::json::object();  // asset.extras.patina of tileset and tiles
  std::function<void(double)> progress;                  // fraction of tiles written
  std::function<bool()> cancelled;                       // polled between tiles
};

struct TilesetResult {
  std::uint64_t tiles = 0;     // entries of the tree, the content-less root included
  std::uint64_t contents = 0;  // GLB files
  std::uint64_t bytes = 0;     // of every file written
  bool georeferenced = false;
};

// The file name of node `id`'s tile content: "n<id>.glb".
std::string tileContentName(std::uint32_t node_id);

// Writes tileset.json and one n<id>.glb per node of `model` into `out_dir` (created; must not
// hold other files). Errors name the model file and the node.
protocol::StatusOr<TilesetResult> writeTileset(const std::filesystem::path& model, const std::filesystem::path& out_dir,
                                               const TilesetOptions& options);

// The 4x4 column-major transform (3D Tiles `transform`) from east-north-up at (latitude,
// longitude, height 0) on the WGS84 ellipsoid to Earth-centred Earth-fixed metres.
std::array<double, 16> eastNorthUpToEcef(double latitude_deg, double longitude_deg);

}  // namespace patina::bake
