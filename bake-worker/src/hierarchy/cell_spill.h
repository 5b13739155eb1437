// Out-of-core storage of the hierarchy build (issue 3 "out-of-core"): the triangles of one
// level, partitioned into cells, live in a temporary spill file instead of memory, as blocks of
// self-contained geometry (the vertices a block uses, then its triangles by block-local index).
// A cell is the list of its blocks; reading it back gives the cell's distinct vertices and its
// triangles. The simplified output of a node is one more block, in the next spill.
//
// Files are anonymous from the start (O_TMPFILE in the spill folder; where the file system has
// none, a unique name unlinked right after it is opened), so nothing is left on disk when the
// build returns, fails or is cancelled, or when the process is killed at any point.
//
// Based on: Cignoni et al. 2005, "Batched Multi Triangulation" §4 (out-of-core construction:
// cells streamed to disk, loaded one at a time); Ponchio's nxsbuild (temporary cell files).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "mesh/mesh.h"

namespace patina::bake::spill {

// One vertex as the build carries it: its input id and the data a node stores.
struct Vertex {
  std::uint32_t id;
  Vec3f position;
  Vec3f normal;
  Rgba8 color;
};
static_assert(sizeof(Vertex) == 32);

// A triangle by block-local (or, once read, cell-local) vertex index, and the node (temporary
// id) whose simplification produced it (kSinkNode at the finest level).
struct Triangle {
  std::array<std::uint32_t, 3> v;
  std::uint32_t source;
};
static_assert(sizeof(Triangle) == 16);

// A byte range of a spill file.
struct Extent {
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
};

// The folder spill files go to: `dir`, or when empty $TMPDIR, else /tmp.
std::filesystem::path spillFolder(const std::filesystem::path& dir);

// Opens a read-write file in `dir` that has no name on disk at any time: O_TMPFILE, or on a file
// system without it a unique `.<name>-XXXXXX` unlinked at once (so a kill at any point leaves
// nothing behind). Returns the descriptor, or -1 with errno set.
int openAnonymousFile(const std::filesystem::path& dir, const std::string& name);

// An anonymous file in `folder` (spillFolder(folder)), appended to by many threads at once; it
// has no name on disk at any time it holds data. It starts as `reserved` zero bytes, the extent
// {0, reserved}: a hole that takes no disk space until written, for a caller that lays out its
// records in advance and fills them with write() (the colour mapping's depth maps). Throws
// std::runtime_error "cannot create a spill file in <folder>: <reason>", "cannot size the spill
// file <folder>/<name>: <reason>", and on an I/O error (with the errno text).
class File {
 public:
  File(const std::filesystem::path& folder, const std::string& name, std::uint64_t reserved = 0);
  ~File();
  File(const File&) = delete;
  File& operator=(const File&) = delete;

  Extent append(const void* data, std::size_t size);   // thread-safe
  void write(const Extent& extent, const void* data);  // thread-safe; within [0, size()) only
  void read(const Extent& extent, void* out) const;    // thread-safe
  std::uint64_t size() const { return end_.load(); }

 private:
  void writeAt(std::uint64_t offset, const void* data, std::size_t size);

  int fd_ = -1;
  std::string name_;
  std::atomic<std::uint64_t> end_{0};
};

// Serialises one block: header {vertex count, triangle count}, vertices, triangles.
Extent writeBlock(File& file, const std::vector<Vertex>& vertices, const std::vector<Triangle>& triangles);

// The geometry of one cell read back: its distinct vertices sorted by id, and the triangles of
// all its blocks in block order with indices into `vertices`.
struct CellGeometry {
  std::vector<Vertex> vertices;
  std::vector<Triangle> triangles;
};
CellGeometry readCell(const File& file, const std::vector<Extent>& blocks);

// Collects triangles given by their three vertices into per-cell buffers and writes a buffer
// as one block when it is full (its vertices deduplicated). Buffers hold `buffer_triangles`
// triangles each, so memory is cells x buffer_triangles x 100 bytes. Not thread-safe: one
// router per thread.
class Router {
 public:
  Router(File& file, std::size_t cells, std::size_t buffer_triangles);
  void add(std::uint32_t cell, const Vertex& a, const Vertex& b, const Vertex& c, std::uint32_t source);
  void finish();                                                  // writes every non-empty buffer
  std::vector<std::vector<Extent>>& blocks() { return blocks_; }  // per cell, in write order
  std::uint64_t triangles(std::uint32_t cell) const { return counts_[cell]; }

 private:
  struct Corner {
    std::array<Vertex, 3> v;
    std::uint32_t source;
  };
  void flush(std::uint32_t cell);

  File& file_;
  std::size_t capacity_;
  std::vector<std::vector<Corner>> buffers_;
  std::vector<std::vector<Extent>> blocks_;
  std::vector<std::uint64_t> counts_;
  std::vector<std::uint64_t> scratch_keys_;
  std::vector<Vertex> scratch_vertices_;
  std::vector<Triangle> scratch_triangles_;
};

}  // namespace patina::bake::spill
