// Colour from the scan itself (issue 16, scene effects.color.source "scan"): a textured scan's
// texture turned into per-vertex colour at full resolution, and the loss that costs.
//
// Footprint-aware transfer: a vertex's colour is the average of the texture over the texels its
// neighbourhood covers: the inner third of its one-ring (where its barycentric coordinate b is
// above 2/3), weighted by a tent (b - 2/3) peaking at the vertex, each sample also weighted by
// its share of the triangle's 3D area; averaged in linear RGB. Each triangle is sampled on a
// regular barycentric grid at least one sample per texel along its longest UV edge (at least
// 6, at most 512 per side; bilinear fetch, wrapped addressing), so no texel under a footprint is
// skipped and texel noise finer than the mesh averages out instead of aliasing. A vertex on a
// UV seam has several wedges (corners with different UVs): their footprints are summed, so the
// seam's vertex takes the area-weighted mean of both sides.
// Why the inner third and not the whole hat function (the lumped L2 projection): on Spot
// (1024² texture, 2,930 vertices, sharp-edged patches) the whole one-ring blurs every edge into
// colours found nowhere in the texture: mean ΔE*ab against the texture at each vertex's UV 2.24
// and a re-interpolation loss of 3.71, against 0.61 and 2.73 for the inner third (the barycentric
// dual cell, uniform: 1.67 and 3.25).
//
// The loss (per texture, in the ingest report): the area-weighted ΔE*ab (CIE 1976) between the
// texture and the per-vertex colour re-interpolated over the same samples, as the viewer draws
// it (sRGB8 interpolated across the triangle): mean, 95th percentile, max.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "color/photo_image.h"
#include "hierarchy/hierarchy.h"
#include "ingest/parsed_mesh.h"
#include "mesh/mesh.h"

namespace patina::bake::color {

struct TextureLoss {
  std::string texture;  // as the scan named it
  int width = 0, height = 0;
  std::uint64_t triangles = 0;
  double mean_delta_e = 0;  // area-weighted over the textured surface
  double p95_delta_e = 0;
  double max_delta_e = 0;
};

struct ScanColors {
  std::vector<Rgba8> colors;              // one per vertex of the mesh
  std::uint64_t textured_vertices = 0;    // vertices some textured triangle uses
  std::uint64_t untextured_vertices = 0;  // kept their vertex colour, or mid grey without one
  std::vector<TextureLoss> textures;
  double seconds = 0;

  // {"source":"texture","texturedVertices","untexturedVertices","seconds",
  //  "textures":[{"file","width","height","triangles","deltaE":{"mean","p95","max"}}]}
  nlohmann::json toJson() const;
};

// One image per material of `texturing` (nullptr for an untextured material) and the names the
// scan gave them (texture_names[m], for the report). `mesh` must have the triangles the
// texturing describes (same count). A material's factor (ScanMaterial::factor, MTL Kd)
// multiplies its texture, or is its flat colour when it has no image (such triangles need no
// texture coordinates and add no loss entry). Untextured vertices keep mesh.colors when it has
// them.
ScanColors colorsFromTextures(const Mesh& mesh, const ScanTexturing& texturing,
                              const std::vector<const PhotoImage*>& images,
                              const std::vector<std::string>& texture_names, int threads = 0);

// The scan colour of every node of the DAG, coarse ones included, so every level shows the
// same colour: a finest node's vertices keep their full-resolution colour (PatchNode::colors);
// a coarser node's vertex takes the area-weighted mean (linear RGB) of the full-resolution
// surface the node replaces: the vertices of the finest nodes under it that are nearest to this
// vertex among the node's (a Voronoi footprint; each weighted by a third of its incident
// triangle area), within the longest edge of the coarse vertex, so a part of a finest node that
// another parent replaces does not bleed in. Straight from the finest level, not level by level,
// so the footprints do not drift as levels stack. A vertex no finest vertex falls to keeps its
// own colour. Result: per node (by id), per vertex, sRGB8 with alpha 255. Requires
// dag.has_colors (node colours).
std::vector<std::vector<Rgba8>> levelScanColors(const PatchDag& dag, int threads = 0);

// What levelScanColors weighs and reaches with, for a node of the DAG: a third of each vertex's
// incident triangle area, and its longest incident edge.
void vertexAreas(const PatchNode& node, std::vector<double>& area, std::vector<double>& longest);
// The finest-level nodes under `node` (through its children, each once), by id.
std::vector<std::uint32_t> finestBelow(const PatchDag& dag, const PatchNode& node);

// The texture's linear colour at OBJ-convention uv (v up), bilinear, wrapped: what the transfer
// samples and what the tests compare against.
Rgb sampleTexture(const PhotoImage& image, float u, float v);

}  // namespace patina::bake::color
