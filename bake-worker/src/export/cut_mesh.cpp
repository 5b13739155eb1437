// Decoding a cut of a published version: see cut_mesh.h.
#include "export/cut_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <unordered_map>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include "parallel_for.h"

namespace patina::bake {

using protocol::Status;
using protocol::StatusOr;

namespace {

double encodingNumber(const protocol::IndexAttribute& a, const char* member, double fallback) {
  auto it = a.encoding.find(member);
  return it != a.encoding.end() && it->is_number() ? it->get<double>() : fallback;
}

struct Fragment {
  Status status = Status::ok();
  CutMesh mesh;  // the patch's own vertices and triangles
};

// The merge key of a vertex: every decoded value, bit for bit.
struct VertexRecord {
  const CutMesh* mesh;
  std::uint32_t v;
  bool operator==(const VertexRecord& o) const {
    const CutMesh& a = *mesh;
    const CutMesh& b = *o.mesh;
    const auto same = [](const void* x, const void* y, std::size_t n) { return std::memcmp(x, y, n) == 0; };
    if (!same(&a.positions[v], &b.positions[o.v], sizeof(Vec3f))) return false;
    if (!same(&a.normals[v], &b.normals[o.v], sizeof(Vec3f))) return false;
    if (!a.colors.empty() && !same(&a.colors[v], &b.colors[o.v], sizeof(Rgba8))) return false;
    if (!a.ao.empty() && !same(&a.ao[v], &b.ao[o.v], sizeof(float))) return false;
    if (a.sh_components > 0 && !same(&a.sh[std::size_t(v) * a.sh_components], &b.sh[std::size_t(o.v) * b.sh_components],
                                     sizeof(float) * std::size_t(a.sh_components)))
      return false;
    if (!a.deviation.empty() && !same(&a.deviation[v], &b.deviation[o.v], sizeof(float))) return false;
    return true;
  }
};
struct VertexHash {
  std::size_t operator()(const VertexRecord& r) const {
    std::uint32_t bits[3];
    std::memcpy(bits, r.mesh->positions[r.v].data(), sizeof(bits));
    std::size_t h = 1469598103934665603ull;
    for (std::uint32_t b : bits) h = (h ^ b) * 1099511628211ull;
    return h;
  }
};

}  // namespace

StatusOr<CutMesh> decodeCut(catalog::ModelFile& file, const protocol::ModelIndex& index,
                            const std::vector<protocol::CutPatch>& patches, const std::string& where, int threads) {
  const protocol::IndexAttribute* normal_attribute = index.attribute("normal");
  const protocol::IndexAttribute* color_attribute = index.attribute("color");
  const protocol::IndexAttribute* ao_attribute = index.attribute("ao");
  const protocol::IndexAttribute* sh_attribute = index.attribute("sh");
  const protocol::IndexAttribute* deviation_attribute = index.attribute("deviation");
  const double ao_scale =
      ao_attribute == nullptr
          ? 0.0
          : encodingNumber(*ao_attribute, "scale", ao_attribute->type == "uint16" ? 1.0 / 65535 : 1.0 / 255);
  const double sh_scale = sh_attribute == nullptr ? 0.0 : encodingNumber(*sh_attribute, "scale", 1.0);
  const int sh_components = sh_attribute == nullptr ? 0 : sh_attribute->components;
  const double deviation_scale =
      deviation_attribute == nullptr ? 0.0 : encodingNumber(*deviation_attribute, "scale", 1.0);
  const double no_match =
      deviation_attribute == nullptr ? 0.0 : encodingNumber(*deviation_attribute, "noMatch", -32768);

  // Each node's chunk once, then the patches decoded in parallel into one fragment each.
  std::unordered_map<std::uint32_t, std::shared_ptr<const std::string>> chunks;
  for (const protocol::CutPatch& p : patches) {
    if (p.node >= index.nodes.size() || p.patch >= index.nodes[p.node].patches.size())
      return protocol::invalidArgument(where + ": the cut names node " + std::to_string(p.node) + " patch " +
                                       std::to_string(p.patch) + ", which the index lacks");
    if (chunks.count(p.node)) continue;
    auto chunk = file.chunk(p.node);
    if (!chunk.isOk()) return Status(chunk.status().code(), where + ": " + chunk.status().message());
    chunks[p.node] = chunk->bytes;
  }
  std::vector<Fragment> fragments(patches.size());
  parallelForEach(patches.size(), threads, [&](std::size_t j) {
    const protocol::CutPatch& cp = patches[j];
    const protocol::IndexPatch& patch = index.nodes[cp.node].patches[cp.patch];
    const std::string& bytes = *chunks.at(cp.node);
    Fragment& out = fragments[j];
    auto fail = [&](const std::string& why) {
      out.status = protocol::invalidArgument(where + ": node " + std::to_string(cp.node) + " patch " +
                                             std::to_string(cp.patch) + ": " + why);
    };
    if (patch.offset + patch.size > bytes.size()) return fail("beyond the chunk");
    draco::DecoderBuffer buffer;
    buffer.Init(bytes.data() + patch.offset, patch.size);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) return fail(decoded.status().error_msg_string());
    const draco::Mesh& mesh = *decoded.value();
    const draco::PointAttribute* position = mesh.GetNamedAttribute(draco::GeometryAttribute::POSITION);
    if (position == nullptr || position->num_components() != 3) return fail("no 3-component positions");
    auto find = [&](const protocol::IndexAttribute* a, const char* name, int components,
                    const draco::PointAttribute*& found) -> bool {
      found = nullptr;
      if (a == nullptr) return true;
      found = mesh.GetAttributeByUniqueId(a->draco_id);
      if (found == nullptr || found->num_components() != components) {
        fail(std::string("no ") + std::to_string(components) + "-component " + name + " attribute");
        return false;
      }
      return true;
    };
    const draco::PointAttribute *normal, *color, *ao, *sh, *deviation;
    if (!find(normal_attribute, "normal", 3, normal) || !find(color_attribute, "color", 4, color) ||
        !find(ao_attribute, "ao", 1, ao) || !find(sh_attribute, "sh", sh_components, sh) ||
        !find(deviation_attribute, "deviation", 1, deviation))
      return;
    CutMesh& m = out.mesh;
    const std::size_t points = mesh.num_points();
    m.positions.resize(points);
    m.normals.assign(points, Vec3f{0.0f, 0.0f, 0.0f});
    if (color != nullptr) m.colors.resize(points);
    if (ao != nullptr) m.ao.resize(points);
    m.sh_components = sh_components;
    if (sh != nullptr) m.sh.resize(points * std::size_t(sh_components));
    if (deviation != nullptr) m.deviation.resize(points);
    for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
      const std::size_t k = i.value();
      position->GetMappedValue(i, m.positions[k].data());
      if (normal != nullptr) normal->ConvertValue<float, 3>(normal->mapped_index(i), m.normals[k].data());
      if (color != nullptr) color->ConvertValue<std::uint8_t, 4>(color->mapped_index(i), m.colors[k].data());
      if (ao != nullptr) {
        double q = 0;
        ao->ConvertValue<double, 1>(ao->mapped_index(i), &q);
        m.ao[k] = float(std::clamp(q * ao_scale, 0.0, 1.0));
      }
      if (sh != nullptr) {
        double q[16] = {};
        sh->ConvertValue<double>(sh->mapped_index(i), sh_components, q);
        for (int c = 0; c < sh_components; ++c)
          m.sh[k * std::size_t(sh_components) + std::size_t(c)] = float(q[c] * sh_scale);
      }
      if (deviation != nullptr) {
        double q = 0;
        deviation->ConvertValue<double, 1>(deviation->mapped_index(i), &q);
        m.deviation[k] = q == no_match ? std::numeric_limits<float>::quiet_NaN() : float(q * deviation_scale);
      }
    }
    m.triangles.resize(mesh.num_faces());
    for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f) {
      const auto& face = mesh.face(f);
      m.triangles[f.value()] = {face[0].value(), face[1].value(), face[2].value()};
    }
  });

  CutMesh out;
  out.sh_components = sh_components;
  std::size_t triangle_count = 0;
  for (const Fragment& f : fragments) {
    if (!f.status.isOk()) return f.status;
    triangle_count += f.mesh.triangles.size();
  }
  out.triangles.reserve(triangle_count);
  // Merge: a vertex equal in every value to one already kept is that vertex.
  std::unordered_map<VertexRecord, std::uint32_t, VertexHash> kept;
  kept.reserve(triangle_count);
  std::vector<std::uint32_t> remap;
  for (Fragment& f : fragments) {
    const CutMesh& m = f.mesh;
    remap.assign(m.positions.size(), 0);
    for (std::uint32_t v = 0; v < m.positions.size(); ++v) {
      // Appended, then dropped again when an equal vertex is already kept.
      const auto candidate = std::uint32_t(out.positions.size());
      out.positions.push_back(m.positions[v]);
      out.normals.push_back(m.normals[v]);
      if (!m.colors.empty()) out.colors.push_back(m.colors[v]);
      if (!m.ao.empty()) out.ao.push_back(m.ao[v]);
      if (m.sh_components > 0 && !m.sh.empty())
        out.sh.insert(out.sh.end(), m.sh.begin() + std::ptrdiff_t(v) * m.sh_components,
                      m.sh.begin() + std::ptrdiff_t(v + 1) * m.sh_components);
      if (!m.deviation.empty()) out.deviation.push_back(m.deviation[v]);
      auto [it, inserted] = kept.try_emplace(VertexRecord{&out, candidate}, candidate);
      if (!inserted) {
        out.positions.pop_back();
        out.normals.pop_back();
        if (!m.colors.empty()) out.colors.pop_back();
        if (!m.ao.empty()) out.ao.pop_back();
        if (m.sh_components > 0 && !m.sh.empty()) out.sh.resize(out.sh.size() - std::size_t(m.sh_components));
        if (!m.deviation.empty()) out.deviation.pop_back();
      }
      remap[v] = it->second;
    }
    for (const Triangle& t : m.triangles) out.triangles.push_back({remap[t[0]], remap[t[1]], remap[t[2]]});
    ++out.patches;
    f = Fragment{};
  }
  if (out.triangles.empty()) return protocol::invalidArgument(where + ": the cut has no triangles");
  out.lo = {out.positions[0][0], out.positions[0][1], out.positions[0][2]};
  out.hi = out.lo;
  for (const Vec3f& v : out.positions) {
    for (std::size_t k = 0; k < 3; ++k) {
      out.lo[k] = std::min(out.lo[k], double(v[k]));
      out.hi[k] = std::max(out.hi[k], double(v[k]));
    }
  }
  return out;
}

}  // namespace patina::bake
