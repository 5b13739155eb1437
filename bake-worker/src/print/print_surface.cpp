// Decoding a version's finest cut for a print: see print_surface.h.
#include "print/print_surface.h"

#include <algorithm>
#include <cstring>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include "patina/catalog/model_file.h"
#include "patina/protocol/model_index.h"

namespace patina::bake {

using protocol::Status;
using protocol::StatusOr;

bool PrintSurface::hasAttribute(const std::string& name) const {
  return std::find(attributes.begin(), attributes.end(), name) != attributes.end();
}

namespace {

Status fileError(const std::filesystem::path& file, const std::string& where, const std::string& why) {
  std::string message = file.string();
  message.append(": ").append(where).append(": ").append(why);
  return protocol::invalidArgument(message);
}

}  // namespace

StatusOr<PrintSurface> loadPrintSurface(const std::filesystem::path& model) {
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<catalog::ModelFile> file, catalog::ModelFile::open(model));
  auto parsed = protocol::ModelIndex::parse(file->indexJson());
  if (!parsed.isOk())
    return protocol::Status(parsed.status().code(), model.string() + ": " + parsed.status().message());
  const protocol::ModelIndex& index = *parsed;
  PrintSurface surface;
  surface.units = index.units;
  surface.origin = index.origin;
  for (const protocol::IndexAttribute& a : index.attributes) surface.attributes.push_back(a.name);
  const protocol::IndexAttribute* normal_attribute = index.attribute("normal");
  const protocol::IndexAttribute* color_attribute = index.attribute("color");
  const protocol::IndexAttribute* ao_attribute = index.attribute("ao");
  double ao_scale = 1.0 / 255.0;
  if (ao_attribute != nullptr) {
    ao_scale = ao_attribute->type == "uint16" ? 1.0 / 65535.0 : 1.0 / 255.0;
    if (auto it = ao_attribute->encoding.find("scale"); it != ao_attribute->encoding.end() && it->is_number()) {
      ao_scale = it->get<double>();
    }
  }
  for (const protocol::IndexNode& node : index.nodes) {
    const bool finest = std::any_of(node.patches.begin(), node.patches.end(), [](const auto& p) { return !p.child; });
    if (!finest) continue;
    auto chunk = file->chunk(node.id);
    if (!chunk.isOk()) return protocol::Status(chunk.status().code(), model.string() + ": " + chunk.status().message());
    const std::string& bytes = *chunk->bytes;
    for (std::size_t p = 0; p < node.patches.size(); ++p) {
      const protocol::IndexPatch& patch = node.patches[p];
      if (patch.child) continue;  // drawn by a finer node
      std::string where = "node ";
      where.append(std::to_string(node.id)).append(" patch ").append(std::to_string(p));
      if (patch.offset + patch.size > bytes.size()) return fileError(model, where, "beyond the chunk");
      draco::DecoderBuffer buffer;
      buffer.Init(bytes.data() + patch.offset, patch.size);
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      if (!decoded.ok()) return fileError(model, where, decoded.status().error_msg_string());
      const draco::Mesh& mesh = *decoded.value();
      const draco::PointAttribute* position = mesh.GetNamedAttribute(draco::GeometryAttribute::POSITION);
      if (position == nullptr) return fileError(model, where, "no positions");
      const draco::PointAttribute* normal =
          normal_attribute != nullptr ? mesh.GetAttributeByUniqueId(normal_attribute->draco_id) : nullptr;
      const draco::PointAttribute* color =
          color_attribute != nullptr ? mesh.GetAttributeByUniqueId(color_attribute->draco_id) : nullptr;
      const draco::PointAttribute* ao =
          ao_attribute != nullptr ? mesh.GetAttributeByUniqueId(ao_attribute->draco_id) : nullptr;
      if (normal_attribute != nullptr && normal == nullptr) return fileError(model, where, "no normal attribute");
      if (color_attribute != nullptr && (color == nullptr || color->num_components() != 4)) {
        return fileError(model, where, "no 4-component color attribute");
      }
      if (ao_attribute != nullptr && (ao == nullptr || ao->num_components() != 1)) {
        return fileError(model, where, "no 1-component ao attribute");
      }
      const auto base = static_cast<std::uint32_t>(surface.positions.size());
      for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
        std::array<float, 3> v{};
        position->GetMappedValue(i, v.data());
        surface.positions.push_back(v);
        std::array<float, 3> n{0.0f, 0.0f, 0.0f};
        if (normal != nullptr) normal->ConvertValue<float, 3>(normal->mapped_index(i), n.data());
        surface.normals.push_back(n);
        if (color != nullptr) {
          Rgba8 c{};
          color->ConvertValue<std::uint8_t, 4>(color->mapped_index(i), c.data());
          surface.colors.push_back(c);
        }
        if (ao != nullptr) {
          double q = 0;
          ao->ConvertValue<double, 1>(ao->mapped_index(i), &q);
          surface.ao.push_back(float(std::clamp(q * ao_scale, 0.0, 1.0)));
        }
      }
      for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f) {
        const auto& face = mesh.face(f);
        surface.triangles.push_back({base + face[0].value(), base + face[1].value(), base + face[2].value()});
      }
      ++surface.patches;
    }
  }
  if (surface.triangles.empty()) return fileError(model, "finest cut", "no triangles");
  surface.lo = {surface.positions[0][0], surface.positions[0][1], surface.positions[0][2]};
  surface.hi = surface.lo;
  for (const Vec3f& v : surface.positions) {
    for (std::size_t k = 0; k < 3; ++k) {
      surface.lo[k] = std::min(surface.lo[k], double(v[k]));
      surface.hi[k] = std::max(surface.hi[k], double(v[k]));
    }
  }
  return surface;
}

}  // namespace patina::bake
