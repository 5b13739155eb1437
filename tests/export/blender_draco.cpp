// The Draco decoder Blender's glTF importer loads (io_scene_gltf2: libextern_draco.so, or the
// library BLENDER_EXTERN_DRACO_LIBRARY_PATH names), over Debian's libdraco. Debian's blender
// package ships the importer without that library, so Blender cannot read a Draco-compressed GLB
// there; the test of issue 16 (export_tools.test.js) points Blender at this one. The C functions
// are the ones the importer calls through ctypes (its gltf2_io_draco_compression_extension.py):
// decode a buffer, then copy indices and each attribute out converted to the accessor's glTF
// component type and element size.
#include <cstdint>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <draco/compression/decode.h>
#include <draco/mesh/mesh.h>

namespace {

struct Decoder {
  std::unique_ptr<draco::Mesh> mesh;
  std::vector<std::uint8_t> indices;
  std::map<std::uint32_t, std::vector<std::uint8_t>> attributes;
};

int componentsOf(const char* type) {
  const std::string t = type == nullptr ? "" : type;
  if (t == "SCALAR") return 1;
  if (t == "VEC2") return 2;
  if (t == "VEC3") return 3;
  if (t == "VEC4" || t == "MAT2") return 4;
  if (t == "MAT3") return 9;
  if (t == "MAT4") return 16;
  return 0;
}

template <typename T>
bool copyValues(const draco::PointAttribute& a, const draco::Mesh& mesh, int components,
                std::vector<std::uint8_t>& out) {
  out.resize(std::size_t(mesh.num_points()) * std::size_t(components) * sizeof(T));
  auto* values = reinterpret_cast<T*>(out.data());
  for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
    if (!a.ConvertValue<T>(a.mapped_index(i), std::int8_t(components),
                           values + std::size_t(i.value()) * std::size_t(components)))
      return false;
  }
  return true;
}

}  // namespace

extern "C" {

void* decoderCreate() { return new Decoder(); }

void decoderRelease(void* decoder) { delete static_cast<Decoder*>(decoder); }

bool decoderDecode(void* decoder, void* data, std::size_t size) {
  auto* d = static_cast<Decoder*>(decoder);
  draco::DecoderBuffer buffer;
  buffer.Init(static_cast<const char*>(data), size);
  draco::Decoder draco_decoder;
  auto decoded = draco_decoder.DecodeMeshFromBuffer(&buffer);
  if (!decoded.ok()) return false;
  d->mesh = std::move(decoded).value();
  return true;
}

std::uint32_t decoderGetVertexCount(void* decoder) { return static_cast<Decoder*>(decoder)->mesh->num_points(); }

std::uint32_t decoderGetIndexCount(void* decoder) { return static_cast<Decoder*>(decoder)->mesh->num_faces() * 3; }

bool decoderAttributeIsNormalized(void* decoder, std::uint32_t id) {
  const draco::PointAttribute* a = static_cast<Decoder*>(decoder)->mesh->GetAttributeByUniqueId(id);
  return a != nullptr && a->normalized();
}

bool decoderReadAttribute(void* decoder, std::uint32_t id, std::size_t component_type, const char* data_type) {
  auto* d = static_cast<Decoder*>(decoder);
  const draco::PointAttribute* a = d->mesh->GetAttributeByUniqueId(id);
  const int components = componentsOf(data_type);
  if (a == nullptr || components == 0) return false;
  std::vector<std::uint8_t>& out = d->attributes[id];
  switch (component_type) {
    case 5120: return copyValues<std::int8_t>(*a, *d->mesh, components, out);
    case 5121: return copyValues<std::uint8_t>(*a, *d->mesh, components, out);
    case 5122: return copyValues<std::int16_t>(*a, *d->mesh, components, out);
    case 5123: return copyValues<std::uint16_t>(*a, *d->mesh, components, out);
    case 5125: return copyValues<std::uint32_t>(*a, *d->mesh, components, out);
    case 5126: return copyValues<float>(*a, *d->mesh, components, out);
    default: return false;
  }
}

std::size_t decoderGetAttributeByteLength(void* decoder, std::uint32_t id) {
  auto* d = static_cast<Decoder*>(decoder);
  auto it = d->attributes.find(id);
  return it == d->attributes.end() ? 0 : it->second.size();
}

void decoderCopyAttribute(void* decoder, std::uint32_t id, void* out) {
  auto* d = static_cast<Decoder*>(decoder);
  auto it = d->attributes.find(id);
  if (it != d->attributes.end()) std::memcpy(out, it->second.data(), it->second.size());
}

bool decoderReadIndices(void* decoder, std::size_t component_type) {
  auto* d = static_cast<Decoder*>(decoder);
  const draco::Mesh& mesh = *d->mesh;
  const std::size_t size = component_type == 5121 ? 1 : component_type == 5123 ? 2 : component_type == 5125 ? 4 : 0;
  if (size == 0) return false;
  d->indices.resize(std::size_t(mesh.num_faces()) * 3 * size);
  for (draco::FaceIndex f(0); f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t v = mesh.face(f)[k].value();
      if (size < 4 && v >= (1u << (8 * size))) return false;
      std::memcpy(d->indices.data() + (std::size_t(f.value()) * 3 + std::size_t(k)) * size, &v, size);  // little-endian
    }
  }
  return true;
}

std::size_t decoderGetIndicesByteLength(void* decoder) { return static_cast<Decoder*>(decoder)->indices.size(); }

void decoderCopyIndices(void* decoder, void* out) {
  auto* d = static_cast<Decoder*>(decoder);
  std::memcpy(out, d->indices.data(), d->indices.size());
}

}  // extern "C"
