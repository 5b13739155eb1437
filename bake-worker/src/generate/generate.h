// Synthetic scan-like meshes of any size, for tests and benchmarks sizes no real file here has.
// Deterministic: the same options give the same mesh, byte for byte (own hash noise and IEEE
// arithmetic, no <random> distributions; blob also uses libm sin/cos).
//   relief: a carved bas-relief slab (height field with terraces, grooves and fine noise),
//   blob:   a closed genus-0 surface (a lat-long sphere with low-frequency radial noise),
//   grid:   a regular height field (gentle multi-octave displacement), colour by height.
//   temple: a temple front (platform, columns, cella, entablature, pediment; temple.h), +z up,
//           closed solids: the site for the sun and sky tests.
//   calibration: the calibration solid of known dimensions (calibration.h); ignores `triangles`.
// Every kind has per-vertex RGBA colour; triangle counts are the nearest the kind's topology
// allows to the request (within 1% for requests of 1000 and more; temple: 2%, at least 324).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct GenerateOptions {
  std::string kind;             // relief | blob | grid | temple | calibration
  std::uint64_t triangles = 0;  // requested count, 2 .. 2^31
  std::uint64_t seed = 1;
  Vec3d origin{0.0, 0.0, 0.0};  // world offset of the model (e.g. 1e6 for a UTM-like site)
};

// Errors: kInvalidArgument for an unknown kind or an out-of-range triangle count.
protocol::StatusOr<Mesh> generateMesh(const GenerateOptions& options);

// Binary little-endian PLY: vertex x,y,z (float, or double when mesh.origin is not zero, so
// world coordinates stay exact), nx,ny,nz when the mesh has normals, red,green,blue,alpha
// uchar when it has colours; face "list uchar int vertex_indices"; each of `comments` as a header
// "comment" line (no newlines in them). Errors: kIoError.
protocol::Status writePly(const Mesh& mesh, const std::filesystem::path& file,
                          const std::vector<std::string>& comments = {});

// Wavefront OBJ: "v x y z" (world coordinates, shortest round-trip decimal of the float
// position plus origin) and "f a b c" lines. For the OBJ ingest benchmark. Errors: kIoError.
protocol::Status writeObj(const Mesh& mesh, const std::filesystem::path& file);

}  // namespace patina::bake
