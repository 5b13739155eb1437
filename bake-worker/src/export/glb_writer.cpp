// Binary glTF with Draco: see glb_writer.h.
#include "export/glb_writer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>

#include <draco/compression/decode.h>
#include <draco/compression/encode.h>
#include <draco/mesh/mesh.h>

#include "patina/protocol/print_request.h"

namespace patina::bake {

using nlohmann::json;
using protocol::StatusOr;

namespace {

// glTF accessor component types.
constexpr int kUnsignedByte = 5121;
constexpr int kUnsignedShort = 5123;
constexpr int kUnsignedInt = 5125;
constexpr int kFloat = 5126;

double srgbToLinear(double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); }

// The neutral colour of a vertex no photo saw (coverage 0: "no data"), sRGB 128 as linear.
constexpr std::uint16_t kNoDataLinear = 14004;  // round(srgbToLinear(128/255) * 65535)

int addAttribute(draco::Mesh& mesh, draco::GeometryAttribute::Type type, int components, draco::DataType data_type,
                 bool normalized, std::size_t component_size, std::uint32_t points) {
  draco::GeometryAttribute ga;
  ga.Init(type, nullptr, static_cast<std::uint8_t>(components), data_type, normalized,
          static_cast<std::int64_t>(component_size * std::size_t(components)), 0);
  return mesh.AddAttribute(ga, true, points);
}

void pad(std::string& bytes, char with) {
  while (bytes.size() % 4 != 0) bytes.push_back(with);
}

void putU32(std::string& out, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) out.push_back(char((v >> (8 * k)) & 0xff));
}

struct Semantic {
  std::string name;  // glTF attribute
  int draco_id;
  int component_type;
  bool normalized;
  const char* type;  // SCALAR, VEC3
};

}  // namespace

StatusOr<GlbFrame> exportFrame(const protocol::ModelIndex& index) {
  GlbFrame frame;
  const std::optional<double> mm = protocol::millimetresPerUnit(index.units);
  if (!mm) return protocol::invalidArgument("index.units: '" + index.units + "' is not a known unit");
  frame.metres_per_unit = *mm / 1000.0;
  frame.grid = index.grid;
  if (const protocol::IndexAttribute* normal = index.attribute("normal")) {
    auto it = normal->encoding.find("bits");
    if (it != normal->encoding.end() && it->is_number_integer()) frame.normal_bits = it->get<int>();
  }
  // The shortest rotation taking the model's up to +Y (glTF's up).
  std::array<double, 3> up{0, 1, 0};
  if (auto it = index.extensions.find("up"); it != index.extensions.end() && it->is_object()) {
    const json& v = it->value("vector", json());
    if (v.is_array() && v.size() == 3 && v[0].is_number() && v[1].is_number() && v[2].is_number())
      up = {v[0].get<double>(), v[1].get<double>(), v[2].get<double>()};
  }
  const double length = std::sqrt(up[0] * up[0] + up[1] * up[1] + up[2] * up[2]);
  if (length > 0) {
    for (double& c : up) c /= length;
    // q = (u x Y, 1 + u.Y), normalised; u = -Y: half a turn about +X.
    const double w = 1.0 + up[1];
    if (w < 1e-9) {
      frame.rotation = {1, 0, 0, 0};
    } else {
      // u x Y = (-u_z, 0, u_x)
      std::array<double, 4> q{-up[2], 0.0, up[0], w};
      const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
      for (double& c : q) c /= n;
      frame.rotation = q;
    }
  }
  // The origin, in metres, turned like the mesh: world = R (origin + p) = R origin + R p.
  const auto& q = frame.rotation;
  const std::array<double, 3> o{index.origin[0] * frame.metres_per_unit, index.origin[1] * frame.metres_per_unit,
                                index.origin[2] * frame.metres_per_unit};
  // v' = v + 2w (q x v) + 2 q x (q x v)
  const std::array<double, 3> qv{q[0], q[1], q[2]};
  auto cross = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  const auto t = cross(qv, o);
  const auto tt = cross(qv, t);
  for (int k = 0; k < 3; ++k) frame.translation[k] = o[k] + 2 * q[3] * t[k] + 2 * tt[k];
  return frame;
}

json glbAttributeNotes(const CutMesh& mesh) {
  json notes = {{"POSITION", "metres, relative to the node's translation (the model's origin)"},
                {"NORMAL", "unit, from the baked `normal`"}};
  if (!mesh.colors.empty()) {
    notes["COLOR_0"] = "linear RGB of the baked sRGB `color`; vertices without data (_COVERAGE 0) are neutral grey";
    notes["_COVERAGE"] = "uint8: 0 no data, 1..254 photos that contributed, 255 the scan's own colour";
  }
  if (!mesh.ao.empty()) notes["_AO"] = "ambient occlusion in [0, 1] (normalised integer), 1 = open";
  for (int j = 0; j < mesh.sh_components; ++j)
    notes["_SH" + std::to_string(j)] = "irradiance transfer coefficient t_" + std::to_string(j) +
                                       " (real orthonormal SH, index l(l+1)+m, model frame)";
  if (!mesh.deviation.empty()) notes["_DEVIATION"] = "signed distance to the reference, metres; NaN: no match";
  return notes;
}

StatusOr<GlbResult> encodeGlb(const CutMesh& mesh, const GlbFrame& frame, const json& extras) {
  const auto points = static_cast<std::uint32_t>(mesh.positions.size());
  const double m = frame.metres_per_unit;
  draco::Mesh dm;
  dm.SetNumFaces(mesh.triangles.size());
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Triangle& t = mesh.triangles[f];
    dm.SetFace(draco::FaceIndex(std::uint32_t(f)),
               {draco::PointIndex(t[0]), draco::PointIndex(t[1]), draco::PointIndex(t[2])});
  }
  dm.set_num_points(points);
  std::vector<Semantic> semantics;
  const int position = addAttribute(dm, draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32, false, 4, points);
  semantics.push_back({"POSITION", position, kFloat, false, "VEC3"});
  const int normal = addAttribute(dm, draco::GeometryAttribute::NORMAL, 3, draco::DT_FLOAT32, false, 4, points);
  semantics.push_back({"NORMAL", normal, kFloat, false, "VEC3"});
  for (std::uint32_t i = 0; i < points; ++i) {
    const Vec3f& p = mesh.positions[i];
    const float metres[3] = {float(p[0] * m), float(p[1] * m), float(p[2] * m)};
    dm.attribute(position)->SetAttributeValue(draco::AttributeValueIndex(i), metres);
    dm.attribute(normal)->SetAttributeValue(draco::AttributeValueIndex(i), mesh.normals[i].data());
  }
  if (!mesh.colors.empty()) {
    const int color = addAttribute(dm, draco::GeometryAttribute::COLOR, 3, draco::DT_UINT16, true, 2, points);
    const int coverage = addAttribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT8, false, 1, points);
    semantics.push_back({"COLOR_0", color, kUnsignedShort, true, "VEC3"});
    semantics.push_back({"_COVERAGE", coverage, kUnsignedByte, false, "SCALAR"});
    std::array<std::uint16_t, 256> linear{};
    for (int c = 0; c < 256; ++c) linear[c] = std::uint16_t(std::lround(srgbToLinear(c / 255.0) * 65535.0));
    for (std::uint32_t i = 0; i < points; ++i) {
      const Rgba8& c = mesh.colors[i];
      std::uint16_t rgb[3] = {linear[c[0]], linear[c[1]], linear[c[2]]};
      if (c[3] == 0) rgb[0] = rgb[1] = rgb[2] = kNoDataLinear;
      dm.attribute(color)->SetAttributeValue(draco::AttributeValueIndex(i), rgb);
      dm.attribute(coverage)->SetAttributeValue(draco::AttributeValueIndex(i), &c[3]);
    }
  }
  if (!mesh.ao.empty()) {
    const int ao = addAttribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_UINT16, true, 2, points);
    semantics.push_back({"_AO", ao, kUnsignedShort, true, "SCALAR"});
    for (std::uint32_t i = 0; i < points; ++i) {
      const auto q = std::uint16_t(std::lround(std::clamp(double(mesh.ao[i]), 0.0, 1.0) * 65535.0));
      dm.attribute(ao)->SetAttributeValue(draco::AttributeValueIndex(i), &q);
    }
  }
  for (int j = 0; j < mesh.sh_components; ++j) {
    const int sh = addAttribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_FLOAT32, false, 4, points);
    semantics.push_back({"_SH" + std::to_string(j), sh, kFloat, false, "SCALAR"});
    for (std::uint32_t i = 0; i < points; ++i)
      dm.attribute(sh)->SetAttributeValue(draco::AttributeValueIndex(i),
                                          &mesh.sh[std::size_t(i) * std::size_t(mesh.sh_components) + std::size_t(j)]);
  }
  if (!mesh.deviation.empty()) {
    const int deviation = addAttribute(dm, draco::GeometryAttribute::GENERIC, 1, draco::DT_FLOAT32, false, 4, points);
    semantics.push_back({"_DEVIATION", deviation, kFloat, false, "SCALAR"});
    for (std::uint32_t i = 0; i < points; ++i) {
      const float d = std::isnan(mesh.deviation[i]) ? mesh.deviation[i] : float(mesh.deviation[i] * m);
      dm.attribute(deviation)->SetAttributeValue(draco::AttributeValueIndex(i), &d);
    }
  }

  draco::Encoder encoder;
  encoder.SetSpeedOptions(frame.draco_speed, frame.draco_speed);
  encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
  // The model's own grid, in metres: the patches' positions come back as stored.
  const float grid_origin[3] = {float(frame.grid.origin[0] * m), float(frame.grid.origin[1] * m),
                                float(frame.grid.origin[2] * m)};
  encoder.SetAttributeExplicitQuantization(draco::GeometryAttribute::POSITION, frame.grid.bits, 3, grid_origin,
                                           float(frame.grid.range * m));
  encoder.SetAttributeQuantization(draco::GeometryAttribute::NORMAL, frame.normal_bits);
  draco::EncoderBuffer buffer;
  const draco::Status encoded = encoder.EncodeMeshToBuffer(dm, &buffer);
  if (!encoded.ok()) return protocol::internalError("glb: Draco: " + encoded.error_msg_string());

  // The accessors describe what a decoder gets back (Draco may split non-manifold vertices and
  // quantises positions), so read it back.
  draco::DecoderBuffer in;
  in.Init(buffer.data(), buffer.size());
  draco::Decoder decoder;
  auto decoded = decoder.DecodeMeshFromBuffer(&in);
  if (!decoded.ok())
    return protocol::internalError("glb: Draco cannot decode its own mesh: " + decoded.status().error_msg_string());
  const draco::Mesh& back = *decoded.value();
  if (back.num_faces() != mesh.triangles.size())
    return protocol::internalError("glb: Draco kept " + std::to_string(back.num_faces()) + " of " +
                                   std::to_string(mesh.triangles.size()) + " triangles");
  GlbResult result;
  result.triangles = back.num_faces();
  result.vertices = back.num_points();
  const draco::PointAttribute* back_position = back.GetAttributeByUniqueId(std::uint32_t(position));
  if (back_position == nullptr) return protocol::internalError("glb: Draco lost the positions");
  std::array<float, 3> lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (draco::PointIndex i(0); i < back.num_points(); ++i) {
    float p[3];
    back_position->GetMappedValue(i, p);
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], p[k]);
      hi[k] = std::max(hi[k], p[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    result.min[k] = lo[k];
    result.max[k] = hi[k];
  }

  json accessors = json::array();
  json attributes = json::object(), draco_attributes = json::object();
  for (const Semantic& s : semantics) {
    json accessor = {{"componentType", s.component_type}, {"count", back.num_points()}, {"type", s.type}};
    if (s.normalized) accessor["normalized"] = true;
    if (s.name == "POSITION") {
      accessor["min"] = {lo[0], lo[1], lo[2]};
      accessor["max"] = {hi[0], hi[1], hi[2]};
    }
    attributes[s.name] = accessors.size();
    draco_attributes[s.name] = s.draco_id;
    accessors.push_back(accessor);
  }
  const std::size_t indices = accessors.size();
  accessors.push_back({{"componentType", back.num_points() > 65535 ? kUnsignedInt : kUnsignedShort},
                       {"count", std::uint64_t(back.num_faces()) * 3},
                       {"type", "SCALAR"}});
  std::string bin(buffer.data(), buffer.size());
  const std::size_t draco_bytes = bin.size();
  pad(bin, '\0');
  json node = {{"mesh", 0}, {"name", "patina"}};
  const auto& q = frame.rotation;
  if (q[0] != 0 || q[1] != 0 || q[2] != 0) node["rotation"] = {q[0], q[1], q[2], q[3]};
  if (frame.translation != std::array<double, 3>{0, 0, 0}) node["translation"] = frame.translation;
  const json gltf = {
      {"asset", {{"version", "2.0"}, {"generator", "Patina (patina-bake export)"}, {"extras", extras}}},
      {"extensionsUsed", {"KHR_draco_mesh_compression"}},
      {"extensionsRequired", {"KHR_draco_mesh_compression"}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {node}},
      {"materials",
       {{{"name", "patina"},
         {"pbrMetallicRoughness",
          {{"baseColorFactor", {1, 1, 1, 1}}, {"metallicFactor", 0}, {"roughnessFactor", 1}}}}}},
      {"meshes",
       {{{"primitives",
          {{{"attributes", attributes},
            {"indices", indices},
            {"material", 0},
            {"mode", 4},
            {"extensions",
             {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", draco_attributes}}}}}}}}}}},
      {"accessors", accessors},
      {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", draco_bytes}}}},
      {"buffers", {{{"byteLength", bin.size()}}}},
  };
  std::string text = gltf.dump();
  pad(text, ' ');
  std::string& out = result.bytes;
  out.reserve(12 + 8 + text.size() + 8 + bin.size());
  out.append("glTF");
  putU32(out, 2);
  putU32(out, std::uint32_t(12 + 8 + text.size() + 8 + bin.size()));
  putU32(out, std::uint32_t(text.size()));
  out.append("JSON");
  out.append(text);
  putU32(out, std::uint32_t(bin.size()));
  out.append("BIN", 3);
  out.push_back('\0');
  out.append(bin);
  return result;
}

}  // namespace patina::bake
