#include "hierarchy/node_store.h"

#include <cstring>

#include "hierarchy/hierarchy.h"

namespace patina::bake {

RecordStore::RecordStore(const std::filesystem::path& dir, const std::string& name) : file_(dir, name) {}

void RecordStore::place(std::size_t id, const spill::Extent& extent) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (id >= extents_.size()) extents_.resize(id + 1);
  extents_[id] = extent;
}

void RecordStore::read(std::size_t id, std::vector<std::uint8_t>& out) const {
  spill::Extent extent;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (id < extents_.size()) extent = extents_[id];
  }
  out.resize(extent.size);
  if (extent.size > 0) file_.read(extent, out.data());
}

std::vector<std::uint8_t> RecordStore::read(std::size_t id) const {
  std::vector<std::uint8_t> out;
  read(id, out);
  return out;
}

std::uint64_t RecordStore::size(std::size_t id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return id < extents_.size() ? extents_[id].size : 0;
}

std::size_t RecordStore::count() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return extents_.size();
}

namespace {

template <typename T>
void put(std::vector<std::uint8_t>& out, const std::vector<T>& v) {
  const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
  out.insert(out.end(), p, p + v.size() * sizeof(T));
}

template <typename T>
bool take(std::span<const std::uint8_t> record, std::size_t& at, std::size_t n, std::vector<T>& v) {
  if ((record.size() - at) / sizeof(T) < n) return false;
  v.resize(n);
  std::memcpy(v.data(), record.data() + at, n * sizeof(T));
  at += n * sizeof(T);
  return true;
}

}  // namespace

std::vector<std::uint8_t> encodeNodeGeometry(const PatchNode& node) {
  const std::uint32_t header[2] = {static_cast<std::uint32_t>(node.positions.size()),
                                   static_cast<std::uint32_t>(node.triangles.size())};
  const std::uint8_t flags = (node.normals.empty() ? 0 : 1) | (node.colors.empty() ? 0 : 2);
  std::vector<std::uint8_t> out;
  out.reserve(sizeof header + 1 + header[0] * (sizeof(Vec3f) * 2 + sizeof(Rgba8) + 4) + header[1] * 6);
  const auto* h = reinterpret_cast<const std::uint8_t*>(header);
  out.insert(out.end(), h, h + sizeof header);
  out.push_back(flags);
  put(out, node.positions);
  put(out, node.normals);
  put(out, node.colors);
  put(out, node.source_vertices);
  put(out, node.triangles);
  return out;
}

bool decodeNodeGeometry(std::span<const std::uint8_t> record, PatchNode& node) {
  std::uint32_t header[2];
  if (record.size() < sizeof header + 1) return false;
  std::memcpy(header, record.data(), sizeof header);
  const std::uint8_t flags = record[sizeof header];
  std::size_t at = sizeof header + 1;
  const std::size_t v = header[0];
  if (!take(record, at, v, node.positions) || !take(record, at, (flags & 1) ? v : 0, node.normals) ||
      !take(record, at, (flags & 2) ? v : 0, node.colors) || !take(record, at, v, node.source_vertices) ||
      !take(record, at, header[1], node.triangles))
    return false;
  return at == record.size();
}

PatchNode loadNodeGeometry(const PatchDag& dag, std::uint32_t id) {
  const PatchNode& stored = dag.nodes.at(id);
  PatchNode node;
  node.id = stored.id;
  node.level = stored.level;
  node.vertex_count = stored.vertex_count;
  node.triangle_count = stored.triangle_count;
  if (dag.streamed()) {
    dag.loadGeometry(node);
  } else {
    node.positions = stored.positions;
    node.normals = stored.normals;
    node.colors = stored.colors;
    node.source_vertices = stored.source_vertices;
    node.triangles = stored.triangles;
  }
  return node;
}

}  // namespace patina::bake
