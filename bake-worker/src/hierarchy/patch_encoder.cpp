#include "hierarchy/patch_encoder.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>

#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>
#include <draco/metadata/geometry_metadata.h>

#include "failpoint.h"
#include "parallel_for.h"
#include "patina/protocol/model_index.h"

namespace patina::bake {
namespace {

draco::DataType dracoType(AttributeType type) {
  switch (type) {
    case AttributeType::kInt8: return draco::DT_INT8;
    case AttributeType::kUint8: return draco::DT_UINT8;
    case AttributeType::kInt16: return draco::DT_INT16;
    case AttributeType::kUint16: return draco::DT_UINT16;
    case AttributeType::kInt32: return draco::DT_INT32;
    case AttributeType::kUint32: return draco::DT_UINT32;
    case AttributeType::kFloat32: return draco::DT_FLOAT32;
  }
  return draco::DT_UINT8;
}

bool hasAttribute(const PatchNode& node, const std::string& name) {
  return std::any_of(node.attributes.begin(), node.attributes.end(),
                     [&](const VertexAttribute& a) { return a.name == name; });
}

int addAttribute(draco::Mesh& mesh, draco::GeometryAttribute::Type type, int components, draco::DataType data_type,
                 bool normalized, std::size_t component_size, std::uint32_t points, const std::string& name) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<std::uint8_t>(components), data_type, normalized,
          static_cast<std::int64_t>(component_size * components), 0);
  int id = mesh.AddAttribute(ga, true, points);
  auto metadata = std::make_unique<draco::AttributeMetadata>();
  metadata->AddEntryString("name", name);
  mesh.AddAttributeMetadata(id, std::move(metadata));
  return id;
}

struct NodeEncoder {
  const PatchDag& dag;
  const PatchEncoding& encoding;
  const PositionGrid& grid;

  // Encodes one patch of `node` (its triangles [begin, begin + count)).
  protocol::StatusOr<std::vector<std::uint8_t>> encodePatch(const PatchNode& node, const Patch& patch,
                                                            std::vector<std::int32_t>& remap) const {
    // Vertices in first-use order.
    std::vector<std::uint32_t> used;
    draco::Mesh mesh;
    mesh.SetNumFaces(patch.triangle_count);
    for (std::uint32_t f = 0; f < patch.triangle_count; ++f) {
      const Triangle16& t = node.triangles[patch.triangle_begin + f];
      draco::Mesh::Face face;
      for (int k = 0; k < 3; ++k) {
        if (remap[t[k]] < 0) {
          remap[t[k]] = static_cast<std::int32_t>(used.size());
          used.push_back(t[k]);
        }
        face[k] = draco::PointIndex(static_cast<std::uint32_t>(remap[t[k]]));
      }
      mesh.SetFace(draco::FaceIndex(f), face);
    }
    const auto points = static_cast<std::uint32_t>(used.size());
    mesh.set_num_points(points);
    int position =
        addAttribute(mesh, draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32, false, 4, points, "position");
    int normal = addAttribute(mesh, draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32, false, 4, points, "normal");
    for (std::uint32_t i = 0; i < points; ++i) {
      // Pre-quantized: the value handed to Draco is a grid point, so Draco's own quantization
      // (same origin and range) reproduces q exactly, never a neighbour at a rounding tie.
      const Vec3f snapped = snapToGrid(grid, node.positions[used[i]]);
      mesh.attribute(position)->SetAttributeValue(draco::AttributeValueIndex(i), snapped.data());
      mesh.attribute(normal)->SetAttributeValue(draco::AttributeValueIndex(i), node.normals[used[i]].data());
    }
    if (dag.has_colors && !hasAttribute(node, "color")) {
      int color = addAttribute(mesh, draco::GeometryAttribute::COLOR, 4, draco::DT_UINT8, true, 1, points, "color");
      for (std::uint32_t i = 0; i < points; ++i)
        mesh.attribute(color)->SetAttributeValue(draco::AttributeValueIndex(i), node.colors[used[i]].data());
    }
    for (const VertexAttribute& a : node.attributes) {
      const std::size_t stride = attributeTypeSize(a.type) * static_cast<std::size_t>(a.components);
      // The Draco attribute says what the index says (issue 17): a baked `color` is a COLOR
      // attribute, normalised as its encoding declares, so outside decoders (Google's
      // draco_decoder) keep it; the web client finds attributes by unique id either way.
      const draco::GeometryAttribute::Type semantic =
          a.name == "color" ? draco::GeometryAttribute::COLOR : draco::GeometryAttribute::GENERIC;
      const bool normalized = a.encoding.is_object() && a.encoding.value("normalized", false);
      int id = addAttribute(mesh, semantic, a.components, dracoType(a.type), normalized, attributeTypeSize(a.type),
                            points, a.name);
      for (std::uint32_t i = 0; i < points; ++i)
        mesh.attribute(id)->SetAttributeValue(draco::AttributeValueIndex(i), a.data.data() + used[i] * stride);
    }
    for (std::uint32_t v : used) remap[v] = -1;

    draco::Encoder encoder;
    const int speed = 10 - encoding.draco_level;
    encoder.SetSpeedOptions(speed, speed);
    encoder.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, grid.bits, 3, grid.origin.data(),
                                             grid.range);
    encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, encoding.normal_bits);
    draco::EncoderBuffer buffer;
    draco::Status status = encoder.EncodeMeshToBuffer(mesh, &buffer);
    if (!status.ok())
      return protocol::internalError("encodePatches: node " + std::to_string(node.id) +
                                     ": Draco: " + status.error_msg_string());
    return std::vector<std::uint8_t>(buffer.data(), buffer.data() + buffer.size());
  }
};

}  // namespace

std::array<std::int32_t, 3> quantizePosition(const PositionGrid& grid, const Vec3f& p) {
  const double step = grid.step();
  const auto max_q = static_cast<std::int64_t>((1u << grid.bits) - 1u);
  std::array<std::int32_t, 3> q;
  for (int k = 0; k < 3; ++k) {
    const std::int64_t v = std::llround((static_cast<double>(p[k]) - grid.origin[k]) / step);
    q[k] = static_cast<std::int32_t>(std::clamp<std::int64_t>(v, 0, max_q));
  }
  return q;
}

Vec3f snapToGrid(const PositionGrid& grid, const Vec3f& p) {
  // Draco's dequantization: origin + float(q) * (range / max_q), in float.
  const float delta = grid.range / static_cast<float>((1u << grid.bits) - 1u);
  const auto q = quantizePosition(grid, p);
  return {grid.origin[0] + static_cast<float>(q[0]) * delta, grid.origin[1] + static_cast<float>(q[1]) * delta,
          grid.origin[2] + static_cast<float>(q[2]) * delta};
}

namespace {

// Bounds of the finest level's vertices: the builder's, else computed from the nodes (a DAG made
// by hand). Empty (lo > hi) when there are none.
std::array<Vec3f, 2> finestBounds(const PatchDag& dag) {
  if (dag.finest_bounds) return *dag.finest_bounds;
  Vec3f lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  Vec3f hi{-lo[0], -lo[1], -lo[2]};
  for (const PatchNode& node : dag.nodes)
    if (node.level == 0)
      for (const Vec3f& p : node.positions)
        for (int k = 0; k < 3; ++k) {
          lo[k] = std::min(lo[k], p[k]);
          hi[k] = std::max(hi[k], p[k]);
        }
  return {lo, hi};
}

}  // namespace

PositionGrid positionGridFor(const PatchDag& dag, int bits) {
  const auto [lo, hi] = finestBounds(dag);
  PositionGrid grid;
  grid.bits = bits;
  if (lo[0] > hi[0]) return grid;
  grid.origin = {lo[0], lo[1], lo[2]};
  grid.range = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  if (!(grid.range > 0)) grid.range = 1;
  return grid;
}

protocol::StatusOr<EncodedModel> encodePatchDag(const PatchDag& dag, const PatchEncoding& encoding,
                                                const std::string& units) {
  const auto start = std::chrono::steady_clock::now();
  if (encoding.position_bits < 10 || encoding.position_bits > 30)
    return protocol::invalidArgument("encodePatches: position bits must be in [10, 30], got " +
                                     std::to_string(encoding.position_bits));
  if (encoding.normal_bits < 4 || encoding.normal_bits > 30)
    return protocol::invalidArgument("encodePatches: normal bits must be in [4, 30], got " +
                                     std::to_string(encoding.normal_bits));
  if (encoding.draco_level < 0 || encoding.draco_level > 10)
    return protocol::invalidArgument("encodePatches: Draco level must be in [0, 10], got " +
                                     std::to_string(encoding.draco_level));
  if (dag.nodes.empty()) return protocol::invalidArgument("encodePatches: the hierarchy has no nodes");
  // Every node carries the same attributes (the index declares them once).
  const PatchNode& first = dag.nodes.front();
  for (const PatchNode& node : dag.nodes) {
    if (node.attributes.size() != first.attributes.size())
      return protocol::invalidArgument("encodePatches: node " + std::to_string(node.id) + ": has " +
                                       std::to_string(node.attributes.size()) + " attributes, node 0 has " +
                                       std::to_string(first.attributes.size()));
    for (std::size_t i = 0; i < node.attributes.size(); ++i) {
      const VertexAttribute& a = node.attributes[i];
      const VertexAttribute& b = first.attributes[i];
      if (a.name != b.name || a.type != b.type || a.components != b.components || a.encoding != b.encoding)
        return protocol::invalidArgument("encodePatches: node " + std::to_string(node.id) + ": attribute \"" + a.name +
                                         "\" differs from node 0's attribute " + std::to_string(i) + " \"" + b.name +
                                         "\"");
      if (a.name == "position" || a.name == "normal" || a.name.empty())
        return protocol::invalidArgument("encodePatches: node " + std::to_string(node.id) + ": attribute name \"" +
                                         a.name + "\" is reserved");
      if (a.components < 1 || a.components > 16)
        return protocol::invalidArgument("encodePatches: attribute \"" + a.name + "\": components must be in [1, 16]");
      const std::size_t expected =
          node.vertexCount() * attributeTypeSize(a.type) * static_cast<std::size_t>(a.components);
      if (a.data.size() != expected)
        return protocol::invalidArgument("encodePatches: node " + std::to_string(node.id) + ": attribute \"" + a.name +
                                         "\" has " + std::to_string(a.data.size()) + " bytes, expected " +
                                         std::to_string(expected));
    }
  }
  const PositionGrid grid = positionGridFor(dag, encoding.position_bits);
  NodeEncoder encoder{dag, encoding, grid};

  EncodedModel model;
  if (encoding.spill_chunks) {
    try {
      model.chunk_store = std::make_shared<RecordStore>(encoding.chunk_dir, "chunks");
    } catch (const std::runtime_error& e) {
      return protocol::ioError(std::string("encodePatches: ") + e.what());
    }
  } else {
    model.chunks.resize(dag.nodes.size());
  }
  std::vector<std::uint64_t> chunk_bytes(dag.nodes.size(), 0);
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> ranges(dag.nodes.size());  // offset, size
  // One node per chunk (bake::parallelFor); an encoder failure stops the loop as an exception.
  struct EncodeFailure {
    protocol::Status status;
  };
  ParallelOptions options;
  options.threads = encoding.threads;
  options.cancelled = encoding.cancelled;
  options.progress_every = 16;
  if (encoding.on_progress)
    options.progress = [&](double f) {
      encoding.on_progress(f);
      return true;
    };
  std::vector<std::vector<std::int32_t>> remaps(parallelWorkers(dag.nodes.size(), options));
  bool finished = false;
  try {
    finished = parallelFor(dag.nodes.size(), options, [&](const ParallelChunk& c) {
      std::vector<std::int32_t>& remap = remaps[c.worker];
      if (remap.empty()) remap.assign(65536, -1);
      const PatchNode* stored = &dag.nodes[c.begin];
      PatchNode loaded;
      if (dag.streamed()) {
        // The node's geometry from the store, for this call only.
        loaded.id = stored->id;
        loaded.vertex_count = stored->vertex_count;
        loaded.triangle_count = stored->triangle_count;
        loaded.patches = stored->patches;
        loaded.attributes = stored->attributes;
        dag.loadGeometry(loaded);
        stored = &loaded;
      }
      const PatchNode& node = *stored;
      std::vector<std::uint8_t> spilled;
      std::vector<std::uint8_t>& chunk = model.chunk_store ? spilled : model.chunks[c.begin];
      for (const Patch& patch : node.patches) {
        auto bytes = encoder.encodePatch(node, patch, remap);
        if (!bytes.isOk()) throw EncodeFailure{bytes.status()};
        ranges[c.begin].push_back(
            {static_cast<std::uint32_t>(chunk.size()), static_cast<std::uint32_t>(bytes->size())});
        chunk.insert(chunk.end(), bytes->begin(), bytes->end());
      }
      chunk_bytes[c.begin] = chunk.size();
      if (model.chunk_store) {
        model.chunk_store->put(c.begin, chunk);
        static std::atomic<int> spilled{0};
        if (++spilled == 8) failpoint("encodePatches.chunkSpilled");
      }
    });
  } catch (const EncodeFailure& failure) {
    return failure.status;
  }
  if (!finished) return protocol::failedPrecondition("bake cancelled");
  if (encoding.on_progress) encoding.on_progress(1.0);

  // The index (protocol/model_index.h).
  protocol::ModelIndex index;
  index.units = units;
  index.origin = dag.origin;
  index.grid = {grid.bits, {grid.origin[0], grid.origin[1], grid.origin[2]}, grid.range, grid.step()};
  index.attributes.push_back({"position",
                              0,
                              "float32",
                              3,
                              {{"quantization",
                                {{"bits", grid.bits},
                                 {"origin", {grid.origin[0], grid.origin[1], grid.origin[2]}},
                                 {"range", grid.range},
                                 {"step", grid.step()}}}}});
  index.attributes.push_back({"normal", 1, "float32", 3, {{"encoding", "octahedral"}, {"bits", encoding.normal_bits}}});
  std::uint32_t draco_id = 2;
  if (dag.has_colors && !hasAttribute(first, "color"))
    index.attributes.push_back({"color", draco_id++, "uint8", 4, {{"normalized", true}, {"encoding", "srgb+alpha"}}});
  for (const VertexAttribute& a : first.attributes) {
    index.attributes.push_back({a.name, draco_id++, attributeTypeName(a.type), a.components,
                                a.encoding.is_object() ? a.encoding : nlohmann::json::object()});
  }
  std::array<double, 3> lo{std::numeric_limits<double>::max(), std::numeric_limits<double>::max(),
                           std::numeric_limits<double>::max()};
  std::array<double, 3> hi{-lo[0], -lo[1], -lo[2]};
  if (const auto [flo, fhi] = finestBounds(dag); flo[0] <= fhi[0])
    for (int k = 0; k < 3; ++k) {
      lo[k] = flo[k];
      hi[k] = fhi[k];
    }
  for (const PatchNode& node : dag.nodes) {
    protocol::IndexNode entry;
    entry.id = node.id;
    entry.level = node.level;
    entry.error = node.error;
    entry.sphere = node.sphere;
    entry.triangles = node.triangleCount();
    entry.vertices = static_cast<std::uint32_t>(node.vertexCount());
    entry.bytes = chunk_bytes[node.id];
    entry.url = "nodes/" + std::to_string(node.id);
    entry.children = node.children;
    for (std::size_t k = 0; k < node.patches.size(); ++k) {
      const Patch& p = node.patches[k];
      protocol::IndexPatch patch;
      if (p.child != kSinkNode) patch.child = p.child;
      patch.triangles = p.triangle_count;
      patch.offset = ranges[node.id][k].first;
      patch.size = ranges[node.id][k].second;
      entry.patches.push_back(patch);
    }
    index.nodes.push_back(std::move(entry));
    model.bytes += chunk_bytes[node.id];
  }
  index.bounds_min = lo;
  index.bounds_max = hi;
  index.roots = dag.roots;
  index.triangles = dag.stats.input_triangles;
  model.index = index.toJson();
  model.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return model;
}

}  // namespace patina::bake
