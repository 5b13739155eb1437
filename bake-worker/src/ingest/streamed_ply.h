// Streamed ingest of binary PLY (issue 20 item 4): the mesh goes from the memory-mapped file
// into anonymous files (positions, normals, colours, triangles), never into a whole in-memory
// Mesh, and buildHierarchy routes the finest level from their mappings (hierarchy.h MeshView).
// Resident memory stays bounded whatever the size: the input's pages are dropped behind the
// reader, the arrays' pages are dropped while they are written and read (MeshView::release_pages),
// and the out-of-core passes hold one block of vertices at a time.
//
// Same result as ingestMesh + computeVertexNormals, bit for bit: the same positions (provisional
// origin, then the same float move to the final origin), the same drops (repeated index, zero
// area, tested on the same floats), the same report (counts, bounds, origin, edge census) and the
// same area-weighted normals when the file has none; every message of a malformed file is the
// one the in-memory reader gives ("<file>: face 7: vertex index 9 out of range (8 vertices)").
//
// What it takes: "binary_little_endian" PLY with exactly a `vertex` element (scalar properties;
// x, y, z float or double; nx, ny, nz float; red, green, blue[, alpha] uchar; others skipped)
// followed by a `face` element whose only property is `list uchar int|uint vertex_indices`, and
// no texture coordinates. Anything else (ASCII, big-endian, strips, other elements, texture
// coordinates, other property types, options that weld or compact) is not streamed: the call
// says so and the caller takes the in-memory path, whose reader handles every PLY and gives
// every header error.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "patina/protocol/status.h"

namespace patina::bake {

// The mesh in anonymous files (O_TMPFILE in the spill folder: nothing is left on disk on any way
// out, a kill included), memory-mapped read-only.
class StreamedMesh {
 public:
  StreamedMesh() = default;
  ~StreamedMesh();
  StreamedMesh(const StreamedMesh&) = delete;
  StreamedMesh& operator=(const StreamedMesh&) = delete;

  // Positions (relative to origin), unit normals (the file's, or the area-weighted ones), the
  // colours when the file has them, the triangles; release_pages drops the mapped pages.
  MeshView view() const;
  // Drops every resident page of the mappings (they fault back in from the page cache).
  void releasePages() const;

  // One array: an anonymous file and its shared mapping (both released by the destructor).
  struct Array {
    int fd = -1;
    void* map = nullptr;
    std::size_t bytes = 0;  // mapped
  };
  // Filled by ingestStreamedPly.
  Vec3d origin{0, 0, 0};
  std::size_t vertices = 0;
  std::size_t triangles = 0;
  Array positions, normals, colors, triangle_array;  // colors.map == nullptr: no colours
};

struct StreamedIngest {
  std::unique_ptr<StreamedMesh> mesh;  // nullptr: the file is not streamable (see above)
  IngestReport report;
};

// Ingests `file` streamed, its arrays in anonymous files in `spill_dir` ("" = $TMPDIR, else /tmp).
// Returns mesh == nullptr (and an ok status) when the file or the options are outside what this
// path takes: call ingestMesh then. Errors: those of ingestMesh for the same file (kNotFound,
// kIoError, kInvalidArgument with the same messages), and kIoError "<file>: cannot write the
// spill file ...: <reason>" when the spill folder cannot hold the arrays.
protocol::StatusOr<StreamedIngest> ingestStreamedPly(const std::filesystem::path& file,
                                                     const std::filesystem::path& spill_dir,
                                                     const IngestOptions& options = {});

}  // namespace patina::bake
