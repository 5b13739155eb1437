// Decoding a version's finest cut for a print: see print_surface.h.
#include "print/print_surface.h"

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

#include "parallel_for.h"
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

StatusOr<PrintSurface> loadPrintSurface(const std::filesystem::path& model, int threads) {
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
  // The finest cut's patches, in index order (the surface's order), then decoded in parallel into
  // one fragment each and concatenated in that order: the same surface as a serial decode.
  struct PatchJob {
    std::shared_ptr<const std::string> bytes;
    std::size_t offset = 0, size = 0;
    std::string where;
  };
  std::vector<PatchJob> jobs;
  for (const protocol::IndexNode& node : index.nodes) {
    const bool finest = std::any_of(node.patches.begin(), node.patches.end(), [](const auto& p) { return !p.child; });
    if (!finest) continue;
    auto chunk = file->chunk(node.id);
    if (!chunk.isOk()) return protocol::Status(chunk.status().code(), model.string() + ": " + chunk.status().message());
    for (std::size_t p = 0; p < node.patches.size(); ++p) {
      const protocol::IndexPatch& patch = node.patches[p];
      if (patch.child) continue;  // drawn by a finer node
      std::string where = "node ";
      where.append(std::to_string(node.id)).append(" patch ").append(std::to_string(p));
      if (patch.offset + patch.size > chunk->bytes->size()) return fileError(model, where, "beyond the chunk");
      jobs.push_back({chunk->bytes, std::size_t(patch.offset), std::size_t(patch.size), std::move(where)});
    }
  }
  struct Fragment {
    Status status = Status::ok();
    std::vector<Vec3f> positions, normals;
    std::vector<Rgba8> colors;
    std::vector<float> ao;
    std::vector<Triangle> triangles;  // indices into this fragment's vertices
  };
  std::vector<Fragment> fragments(jobs.size());
  parallelForEach(jobs.size(), threads, [&](std::size_t j) {
    const PatchJob& job = jobs[j];
    Fragment& out = fragments[j];
    draco::DecoderBuffer buffer;
    buffer.Init(job.bytes->data() + job.offset, job.size);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) {
      out.status = fileError(model, job.where, decoded.status().error_msg_string());
      return;
    }
    const draco::Mesh& mesh = *decoded.value();
    const draco::PointAttribute* position = mesh.GetNamedAttribute(draco::GeometryAttribute::POSITION);
    if (position == nullptr) {
      out.status = fileError(model, job.where, "no positions");
      return;
    }
    const draco::PointAttribute* normal =
        normal_attribute != nullptr ? mesh.GetAttributeByUniqueId(normal_attribute->draco_id) : nullptr;
    const draco::PointAttribute* color =
        color_attribute != nullptr ? mesh.GetAttributeByUniqueId(color_attribute->draco_id) : nullptr;
    const draco::PointAttribute* ao =
        ao_attribute != nullptr ? mesh.GetAttributeByUniqueId(ao_attribute->draco_id) : nullptr;
    if (normal_attribute != nullptr && normal == nullptr) {
      out.status = fileError(model, job.where, "no normal attribute");
      return;
    }
    if (color_attribute != nullptr && (color == nullptr || color->num_components() != 4)) {
      out.status = fileError(model, job.where, "no 4-component color attribute");
      return;
    }
    if (ao_attribute != nullptr && (ao == nullptr || ao->num_components() != 1)) {
      out.status = fileError(model, job.where, "no 1-component ao attribute");
      return;
    }
    const std::size_t points = mesh.num_points();
    out.positions.resize(points);
    out.normals.resize(points, Vec3f{0.0f, 0.0f, 0.0f});
    if (color != nullptr) out.colors.resize(points);
    if (ao != nullptr) out.ao.resize(points);
    for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
      const std::size_t k = i.value();
      position->GetMappedValue(i, out.positions[k].data());
      if (normal != nullptr) normal->ConvertValue<float, 3>(normal->mapped_index(i), out.normals[k].data());
      if (color != nullptr) color->ConvertValue<std::uint8_t, 4>(color->mapped_index(i), out.colors[k].data());
      if (ao != nullptr) {
        double q = 0;
        ao->ConvertValue<double, 1>(ao->mapped_index(i), &q);
        out.ao[k] = float(std::clamp(q * ao_scale, 0.0, 1.0));
      }
    }
    out.triangles.resize(mesh.num_faces());
    for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f) {
      const auto& face = mesh.face(f);
      out.triangles[f.value()] = {face[0].value(), face[1].value(), face[2].value()};
    }
  });
  std::size_t vertex_count = 0, triangle_count = 0;
  for (const Fragment& f : fragments) {
    if (!f.status.isOk()) return f.status;
    vertex_count += f.positions.size();
    triangle_count += f.triangles.size();
  }
  surface.positions.reserve(vertex_count);
  surface.normals.reserve(vertex_count);
  if (color_attribute != nullptr) surface.colors.reserve(vertex_count);
  if (ao_attribute != nullptr) surface.ao.reserve(vertex_count);
  surface.triangles.reserve(triangle_count);
  for (Fragment& f : fragments) {
    const auto base = static_cast<std::uint32_t>(surface.positions.size());
    surface.positions.insert(surface.positions.end(), f.positions.begin(), f.positions.end());
    surface.normals.insert(surface.normals.end(), f.normals.begin(), f.normals.end());
    surface.colors.insert(surface.colors.end(), f.colors.begin(), f.colors.end());
    surface.ao.insert(surface.ao.end(), f.ao.begin(), f.ao.end());
    for (const Triangle& t : f.triangles) surface.triangles.push_back({base + t[0], base + t[1], base + t[2]});
    ++surface.patches;
    f = Fragment{};  // release it as it is copied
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
