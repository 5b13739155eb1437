// The surface a technical print is rendered from (issue 14): the finest cut of one published
// version — every patch that points to the sink, i.e. the full-resolution scan — decoded from its
// model file (patina-model/1 or /2) with the baked attributes a print shades with. Positions are
// float, relative to the index's `origin` (the frame of every index coordinate and of a
// PrintRequest). Patches keep their own vertices: a vertex on a patch border appears once per
// patch, bit-identical (the global quantization grid), so code that chains across patches keys
// on positions.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mesh/mesh.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct PrintSurface {
  std::string units = "mm";
  std::array<double, 3> origin{0, 0, 0};  // the index's world offset
  std::vector<Vec3f> positions;
  std::vector<Triangle> triangles;
  std::vector<Vec3f> normals;                      // per vertex, unit (the index's `normal`)
  std::vector<Rgba8> colors;                       // per vertex (the `color` attribute), empty when the model has none
  std::vector<float> ao;                           // per vertex in [0, 1] (the `ao` attribute), empty when none
  std::vector<std::string> attributes;             // the index's attribute names, in index order
  std::array<double, 3> lo{0, 0, 0}, hi{0, 0, 0};  // bounds of `positions`
  std::uint64_t patches = 0;

  bool hasAttribute(const std::string& name) const;
};

// Decodes `model` (a patina-model/1 file or /2 folder), its patches on up to `threads` threads
// (0: every core; the surface is the same on any count). Errors carry the file and the
// node/patch ("<file>: node 3 patch 0: ...", the first in index order; the Status of
// ModelFile::open for a missing or foreign file).
protocol::StatusOr<PrintSurface> loadPrintSurface(const std::filesystem::path& model, int threads = 0);

}  // namespace patina::bake
