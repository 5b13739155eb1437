// Ingest: the first bake stage. Reads an untrusted mesh file (PLY, OBJ, STL or glTF/GLB, sniffed from its
// bytes, not its name), validates it and returns the in-memory Mesh every later stage works on,
// with a report of what was found and repaired. Safe for untrusted input: bad files give a
// Status whose message is "<file>: <element> <n>: <reason>" (element = vertex/face/triangle
// number, 0-based as the file's own indices count, or "line <n>", 1-based, for text formats),
// and never an assertion or a crash (glTF: "<file>: <JSON path>: <reason>", gltf_reader.h).
// Fuzzed by tests/fuzz/{ply,obj,stl,gltf}_fuzz.cpp.
//
// What is repaired (and counted, not fatal): faces with a repeated vertex index and faces of
// zero area are dropped; STL triangle soups are welded on exact positions. What is only
// counted: unreferenced vertices, non-manifold edges (shared by more than two triangles),
// boundary edges. What is fatal: NaN/Inf coordinates, indices out of range, OBJ index 0,
// truncated binary data, header counts that do not match the data, unknown formats, files
// without a single valid triangle, binary STL counts larger than the file.
//
// Coordinates: parsed in double, bounding box reported in double world units; positions are
// stored in float relative to Mesh::origin = the bounding-box centre rounded to whole units
// (or 0 when the model already sits around the origin), so 1e6-sized offsets keep sub-mm detail.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include <nlohmann/json.hpp>

#include "mesh/mesh.h"
#include "patina/protocol/status.h"

namespace patina::bake {

enum class WeldMode {
  kAuto,    // weld exact duplicate positions for STL (a triangle soup by definition) only
  kAlways,  // weld exact duplicate positions for every format
  kNever,
};

struct IngestOptions {
  WeldMode weld = WeldMode::kAuto;
  bool keep_normals = true;          // per-vertex normals from the file, when it has them
  bool keep_colors = true;           // per-vertex colours from the file, when it has them
  bool remove_unreferenced = false;  // compact away vertices no triangle uses (still counted)
  bool count_non_manifold = true;    // the edge pass (O(triangles), bounded extra memory)
  // Where the scan's other files are (OBJ mtllib files, their map_Kd textures, PLY TextureFile,
  // glTF buffers and images):
  // every reference must resolve inside this folder. Empty: ingestMesh uses the mesh file's
  // folder; ingestMeshBytes reads no texture (the report says so).
  std::filesystem::path asset_dir;
  bool read_textures = true;  // false: texture coordinates are read and dropped
  int threads = 0;            // for the texture transfer (0 = all cores)
};

struct IngestReport {
  std::string file;    // as given
  std::string format;  // "ply-binary-little-endian", "ply-ascii", "obj", "stl-binary", ...
  std::uint64_t file_bytes = 0;
  std::uint64_t vertices = 0;   // in the returned mesh
  std::uint64_t triangles = 0;  // in the returned mesh (after drops)
  std::uint64_t dropped_repeated_index = 0;
  std::uint64_t dropped_zero_area = 0;
  std::uint64_t welded_vertices = 0;  // vertices merged into an identical earlier one
  std::uint64_t unreferenced_vertices = 0;
  std::uint64_t non_manifold_edges = 0;  // edges used by more than two triangles
  std::uint64_t boundary_edges = 0;      // edges used by exactly one triangle
  bool has_normals = false;
  bool has_colors = false;
  // Where the colours came from: "" (none), "vertex" (the file's vertex colours) or "texture"
  // (color/scan_color.h: per-vertex from the scan's textures; `texture` then holds the loss).
  std::string color_source;
  nlohmann::json texture;   // ScanColors::toJson(), or null
  Vec3d bbox_min{0, 0, 0};  // world units, over the vertices of the returned mesh
  Vec3d bbox_max{0, 0, 0};
  Vec3d origin{0, 0, 0};     // Mesh::origin
  double parse_seconds = 0;  // reading + parsing
  double seconds = 0;        // everything

  // {"file","format","bytes","vertices","triangles","droppedFaces":{"repeatedIndex","zeroArea"},
  //  "weldedVertices","unreferencedVertices","nonManifoldEdges","boundaryEdges","normals",
  //  "colors","colorSource","texture","bounds":{"min":[x,y,z],"max":[x,y,z]},"origin":[x,y,z],"parseSeconds","seconds"}
  nlohmann::json toJson() const;
};

struct IngestResult {
  Mesh mesh;
  IngestReport report;
};

// Reads, validates and repairs `file`, and turns its texture (OBJ mtllib + usemtl + map_Kd, PLY
// comment TextureFile) into per-vertex colour. A texture or material library the scan names
// that is missing, unreadable or outside asset_dir is an error naming it (kNotFound /
// kInvalidArgument "<mtl>: line <n>: map_Kd <file>: ..."), never a silently grey model.
// Errors: kNotFound (no such file), kIoError (unreadable),
// kUnsupported (not PLY/OBJ/STL/glTF, a PLY property type or glTF feature Patina does not read), kInvalidArgument
// (everything malformed, see above), kResourceExhausted (more than 2^32-1 vertices).
protocol::StatusOr<IngestResult> ingestMesh(const std::filesystem::path& file, const IngestOptions& options = {});

// The same on bytes already in memory; `name` is used in messages and the report.
protocol::StatusOr<IngestResult> ingestMeshBytes(std::string_view bytes, const std::string& name,
                                                 const IngestOptions& options = {});

}  // namespace patina::bake
