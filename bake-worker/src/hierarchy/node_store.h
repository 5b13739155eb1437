// Streamed output of the hierarchy (issue 20 item 1): the node geometry of a PatchDag and the
// encoded chunks live in anonymous spill files (cell_spill.h) instead of memory, one record per
// node, so no stage holds the whole model. buildPatchDag writes each node's record as soon as
// the node is simplified (HierarchyOptions::spill_nodes); the attribute stages and the encoder
// read the records back one node at a time (forEachNode, loadNodeGeometry); encodePatchDag
// writes each node's chunk to a RecordStore as soon as it is encoded, and publish copies the
// chunks into the model file in node order. A kill at any point leaves no file behind.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "hierarchy/cell_spill.h"

namespace patina::bake {

struct PatchNode;
struct PatchDag;

// Records (byte strings) by id in one anonymous spill file; thread-safe.
class RecordStore {
 public:
  // An anonymous file in `dir` (empty: $TMPDIR, else /tmp). Throws std::runtime_error "cannot
  // create a spill file in <dir>: <reason>".
  RecordStore(const std::filesystem::path& dir, const std::string& name);

  // Appends bytes without naming them yet (the hierarchy writes nodes before their final id).
  spill::Extent append(const void* data, std::size_t size) { return file_.append(data, size); }
  // Names an appended extent as record `id` (grows the id range as needed).
  void place(std::size_t id, const spill::Extent& extent);
  // append + place.
  void put(std::size_t id, std::span<const std::uint8_t> bytes) { place(id, append(bytes.data(), bytes.size())); }
  // Record `id`'s bytes (empty when it was never placed).
  void read(std::size_t id, std::vector<std::uint8_t>& out) const;
  std::vector<std::uint8_t> read(std::size_t id) const;
  std::uint64_t size(std::size_t id) const;
  std::size_t count() const;
  std::uint64_t fileBytes() const { return file_.size(); }

 private:
  spill::File file_;
  mutable std::mutex mutex_;
  std::vector<spill::Extent> extents_;
};

// A node's geometry (positions, normals, colors, source_vertices, triangles) as one record:
// u32 vertices, u32 triangles, u8 flags (1: normals, 2: colours), then the arrays raw.
std::vector<std::uint8_t> encodeNodeGeometry(const PatchNode& node);
// Fills those members of `node` from a record; false when the record is malformed.
bool decodeNodeGeometry(std::span<const std::uint8_t> record, PatchNode& node);

// Node `id`'s geometry and nothing else of it, for a reader that needs neither the attributes
// the bake stages attached nor the rest of the node: a PatchNode with id, level, the counts and
// the geometry members, read from the store for a streamed DAG (PatchDag::loadGeometry), copied
// from dag.nodes[id] for an in-memory one. Throws std::runtime_error "node <id>: malformed
// geometry record" on a bad record.
PatchNode loadNodeGeometry(const PatchDag& dag, std::uint32_t id);

}  // namespace patina::bake
