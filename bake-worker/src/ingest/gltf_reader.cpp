// glTF 2.0 / GLB reader (gltf_reader.h). tinygltf parses the document and decodes buffers; a
// first pass over the same JSON with nlohmann-json checks what tinygltf does not, before it
// touches any byte (URIs, bufferView ranges, required extensions), and every accessor is
// bounds-checked here as it is read.
#include "ingest/gltf_reader.h"

#include <draco/compression/decode.h>
#include <draco/core/decoder_buffer.h>
#include <draco/mesh/mesh.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <vector>

#include <nlohmann/json.hpp>

// tinygltf 2.7 (Debian libtinygltf-dev): the implementation is compiled here only. It uses the
// project's nlohmann-json; no stb_image (images are ingest's), no file system (buffers come
// through ReadOptions::read_file) and no external images (their URIs stay in Image::uri).
#define TINYGLTF_IMPLEMENTATION
#define TINYGLTF_NO_STB_IMAGE
#define TINYGLTF_NO_STB_IMAGE_WRITE
#define TINYGLTF_NO_EXTERNAL_IMAGE
#define TINYGLTF_NO_FS
#include <tiny_gltf.h>

namespace patina::bake {
namespace {

using protocol::Status;
using protocol::StatusOr;
using Json = nlohmann::json;

constexpr std::uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr std::uint32_t kChunkJson = 0x4E4F534A;
constexpr std::uint32_t kChunkBin = 0x004E4942;

std::uint32_t le32(const char* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// The JSON chunk of a GLB, checked: header, version, length, chunk layout.
StatusOr<std::string_view> glbJson(std::string_view bytes, const std::string& name) {
  const std::string n = name + ": ";
  if (bytes.size() < 12) {
    return protocol::invalidArgument(n + "truncated GLB: " + std::to_string(bytes.size()) +
                                     " bytes, shorter than the 12-byte header");
  }
  if (le32(bytes.data()) != kGlbMagic) return protocol::invalidArgument(n + "not a GLB (the magic is not 'glTF')");
  const std::uint32_t version = le32(bytes.data() + 4);
  if (version != 2) {
    return protocol::unsupported(n + "GLB version " + std::to_string(version) + " (only glTF 2.0 is read)");
  }
  const std::uint64_t length = le32(bytes.data() + 8);
  if (length > bytes.size()) {
    return protocol::invalidArgument(n + "truncated GLB: the header says " + std::to_string(length) +
                                     " bytes, the file has " + std::to_string(bytes.size()));
  }
  if (length < bytes.size()) {
    return protocol::invalidArgument(n + "GLB header says " + std::to_string(length) + " bytes, the file has " +
                                     std::to_string(bytes.size()) + " (trailing bytes)");
  }
  if (length < 20) return protocol::invalidArgument(n + "truncated GLB: no JSON chunk");
  const std::uint64_t json_length = le32(bytes.data() + 12);
  if (le32(bytes.data() + 16) != kChunkJson) {
    return protocol::invalidArgument(n + "GLB: the first chunk is not JSON");
  }
  if (20 + json_length > length) {
    return protocol::invalidArgument(n + "truncated GLB: the JSON chunk says " + std::to_string(json_length) +
                                     " bytes, " + std::to_string(length - 20) + " follow its header");
  }
  const std::uint64_t next = 20 + json_length;
  if (next < length) {
    if (next + 8 > length) return protocol::invalidArgument(n + "truncated GLB: a chunk header after the JSON chunk");
    const std::uint64_t bin_length = le32(bytes.data() + next);
    if (le32(bytes.data() + next + 4) != kChunkBin) {
      return protocol::invalidArgument(n + "GLB: the second chunk is not BIN");
    }
    if (next + 8 + bin_length > length) {
      return protocol::invalidArgument(n + "truncated GLB: the BIN chunk says " + std::to_string(bin_length) +
                                       " bytes, " + std::to_string(length - next - 8) + " follow its header");
    }
  }
  return bytes.substr(20, json_length);
}

// Percent-decoding of a glTF URI (RFC 3986), as tinygltf does before naming a file.
std::string percentDecode(const std::string& uri) {
  std::string out;
  for (std::size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

bool isDataUri(const std::string& uri) { return uri.rfind("data:", 0) == 0; }

// A URI that is not a relative file name inside the upload: why, or "".
std::string badUri(const std::string& decoded) {
  std::size_t colon = decoded.find(':');
  if (colon != std::string::npos && colon > 1) {
    bool scheme = std::isalpha(static_cast<unsigned char>(decoded[0])) != 0;
    for (std::size_t i = 1; i < colon && scheme; ++i) {
      const unsigned char c = static_cast<unsigned char>(decoded[i]);
      scheme = std::isalnum(c) || c == '+' || c == '-' || c == '.';
    }
    if (scheme) return "a URL (only files inside the upload are read)";
  }
  std::string ref = decoded;
  std::replace(ref.begin(), ref.end(), '\\', '/');
  if (ref.empty()) return "an empty file name";
  if (ref[0] == '/' || (ref.size() > 1 && ref[1] == ':'))
    return "an absolute path (the scan's files must be relative to it)";
  const std::filesystem::path rel = std::filesystem::path(ref).lexically_normal();
  if (rel.empty() || *rel.begin() == "..") return "outside the upload (names may not climb out of its folder)";
  return "";
}

bool isUint(const Json& j) { return j.is_number_unsigned() || (j.is_number_integer() && j.get<std::int64_t>() >= 0); }

// What tinygltf cannot be trusted with, checked on the raw JSON: the version, required
// extensions, buffer and image URIs (external buffers are read here, through read_file) and
// bufferView ranges against their buffers' declared lengths.
Status precheck(const Json& doc, const std::string& name, bool glb, std::uint64_t bin_bytes, const ReadOptions& options,
                std::map<std::string, std::string>& files) {
  const std::string n = name + ": ";
  if (!doc.is_object()) return protocol::invalidArgument(n + "not glTF (the JSON is not an object)");
  const auto asset = doc.find("asset");
  if (asset == doc.end() || !asset->is_object() || !asset->contains("version") || !(*asset)["version"].is_string()) {
    return protocol::invalidArgument(n + "asset.version: missing (not a glTF 2.0 file)");
  }
  const std::string version = (*asset)["version"].get<std::string>();
  if (version.rfind("2.", 0) != 0) {
    return protocol::unsupported(n + "asset.version: " + quoteToken(version) + " (only glTF 2.0 is read)");
  }
  if (auto req = doc.find("extensionsRequired"); req != doc.end() && req->is_array()) {
    for (std::size_t i = 0; i < req->size(); ++i) {
      const Json& e = (*req)[i];
      const std::string ext = e.is_string() ? e.get<std::string>() : e.dump();
      if (ext == "KHR_draco_mesh_compression" || ext == "KHR_mesh_quantization" || ext == "KHR_materials_unlit")
        continue;
      return protocol::unsupported(n + "extensionsRequired[" + std::to_string(i) + "]: " + quoteToken(ext) +
                                   " is not supported (Patina reads KHR_draco_mesh_compression, "
                                   "KHR_mesh_quantization and KHR_materials_unlit)");
    }
  }
  std::vector<std::uint64_t> buffer_bytes;
  if (auto buffers = doc.find("buffers"); buffers != doc.end() && buffers->is_array()) {
    for (std::size_t i = 0; i < buffers->size(); ++i) {
      const Json& b = (*buffers)[i];
      const std::string where = "buffers[" + std::to_string(i) + "]";
      if (!b.is_object() || !b.contains("byteLength") || !isUint(b["byteLength"]) ||
          b["byteLength"].get<std::uint64_t>() == 0) {
        return protocol::invalidArgument(n + where + ".byteLength: missing or not a positive integer");
      }
      const std::uint64_t length = b["byteLength"].get<std::uint64_t>();
      buffer_bytes.push_back(length);
      if (!b.contains("uri")) {
        if (!glb || i != 0)
          return protocol::invalidArgument(n + where + ".uri: missing (only a GLB's first buffer may omit it)");
        if (length > bin_bytes) {
          return protocol::invalidArgument(n + where + ".byteLength: " + std::to_string(length) +
                                           " bytes, the GLB's BIN chunk has " + std::to_string(bin_bytes));
        }
        continue;
      }
      if (!b["uri"].is_string()) return protocol::invalidArgument(n + where + ".uri: not a string");
      const std::string uri = b["uri"].get<std::string>();
      if (isDataUri(uri)) continue;
      const std::string decoded = percentDecode(uri);
      if (const std::string why = badUri(decoded); !why.empty()) {
        std::string message = n + where;
        message.append(".uri: ").append(quoteToken(decoded)).append(": ").append(why);
        return protocol::invalidArgument(message);
      }
      if (!options.read_file) {
        return protocol::invalidArgument(n + where + ".uri: " + quoteToken(decoded) +
                                         ": an external buffer, and no upload folder to read it from");
      }
      if (files.count(decoded) != 0) continue;
      auto read = options.read_file(decoded, n + where + ".uri");
      if (!read.isOk()) return read.status();
      if (read->size() != length) {
        return protocol::invalidArgument(n + where + ".uri: " + quoteToken(decoded) + " has " +
                                         std::to_string(read->size()) + " bytes, byteLength says " +
                                         std::to_string(length));
      }
      files[decoded] = std::move(read).value();
    }
  }
  if (auto views = doc.find("bufferViews"); views != doc.end() && views->is_array()) {
    for (std::size_t i = 0; i < views->size(); ++i) {
      const Json& v = (*views)[i];
      const std::string where = n + "bufferViews[" + std::to_string(i) + "]";
      if (!v.is_object() || !v.contains("buffer") || !isUint(v["buffer"])) {
        return protocol::invalidArgument(where + ".buffer: missing or not an index");
      }
      const std::uint64_t buffer = v["buffer"].get<std::uint64_t>();
      if (buffer >= buffer_bytes.size()) {
        return protocol::invalidArgument(where + ".buffer: " + std::to_string(buffer) + ", the file has " +
                                         std::to_string(buffer_bytes.size()) + " buffers");
      }
      if (!v.contains("byteLength") || !isUint(v["byteLength"]) || v["byteLength"].get<std::uint64_t>() == 0) {
        return protocol::invalidArgument(where + ".byteLength: missing or not a positive integer");
      }
      const std::uint64_t length = v["byteLength"].get<std::uint64_t>();
      std::uint64_t offset = 0;
      if (v.contains("byteOffset")) {
        if (!isUint(v["byteOffset"]))
          return protocol::invalidArgument(where + ".byteOffset: not a non-negative integer");
        offset = v["byteOffset"].get<std::uint64_t>();
      }
      if (offset > buffer_bytes[buffer] || length > buffer_bytes[buffer] - offset) {
        return protocol::invalidArgument(where + ": bytes " + std::to_string(offset) + ".." +
                                         std::to_string(offset + length) + " of buffer " + std::to_string(buffer) +
                                         " (" + std::to_string(buffer_bytes[buffer]) + " bytes)");
      }
    }
  }
  if (auto images = doc.find("images"); images != doc.end() && images->is_array()) {
    for (std::size_t i = 0; i < images->size(); ++i) {
      const Json& im = (*images)[i];
      if (!im.is_object() || !im.contains("uri") || !im["uri"].is_string()) continue;
      const std::string uri = im["uri"].get<std::string>();
      if (isDataUri(uri)) continue;
      const std::string decoded = percentDecode(uri);
      if (const std::string why = badUri(decoded); !why.empty()) {
        std::string message = n;
        message.append("images[").append(std::to_string(i)).append("].uri: ").append(quoteToken(decoded));
        message.append(": ").append(why);
        return protocol::invalidArgument(message);
      }
    }
  }
  return Status::ok();
}

// tinygltf's file system: only the buffers precheck read (no file is opened by tinygltf).
struct Files {
  std::map<std::string, std::string>* files;
};
bool fileExists(const std::string& path, void* user) { return static_cast<Files*>(user)->files->count(path) != 0; }
std::string expandPath(const std::string& path, void*) { return path; }
bool readWholeFile(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  auto& files = *static_cast<Files*>(user)->files;
  auto it = files.find(path);
  if (it == files.end()) {
    *err = "not read";
    return false;
  }
  out->assign(it->second.begin(), it->second.end());
  return true;
}
bool writeWholeFile(std::string* err, const std::string&, const std::vector<unsigned char>&, void*) {
  *err = "writing is not allowed";
  return false;
}
// Images: kept encoded (ingest decodes the one a material uses). Data URIs arrive here; images
// in a bufferView are copied by the reader after its own bounds check, not here.
bool keepImage(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes,
               int size, void*) {
  if (image->bufferView < 0 && bytes != nullptr && size > 0) image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

std::string firstLine(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  if (line.size() > 200) line = line.substr(0, 200) + "...";
  return line;
}

using Mat4 = std::array<double, 16>;  // column-major, as glTF writes matrices

Mat4 identity() { return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}; }

Mat4 multiply(const Mat4& a, const Mat4& b) {
  Mat4 r{};
  for (int c = 0; c < 4; ++c) {
    for (int row = 0; row < 4; ++row) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += a[k * 4 + row] * b[c * 4 + k];
      r[c * 4 + row] = s;
    }
  }
  return r;
}

double determinant3(const Mat4& m) {
  return m[0] * (m[5] * m[10] - m[9] * m[6]) - m[4] * (m[1] * m[10] - m[9] * m[2]) + m[8] * (m[1] * m[6] - m[5] * m[2]);
}

StatusOr<Mat4> localTransform(const tinygltf::Node& node, const std::string& where) {
  for (const std::vector<double>* v : {&node.matrix, &node.translation, &node.rotation, &node.scale}) {
    for (double x : *v) {
      if (!std::isfinite(x)) return protocol::invalidArgument(where + ": a transform value is not finite");
    }
  }
  if (!node.matrix.empty()) {
    if (node.matrix.size() != 16) return protocol::invalidArgument(where + ".matrix: not 16 numbers");
    Mat4 m;
    std::copy(node.matrix.begin(), node.matrix.end(), m.begin());
    return m;
  }
  if (!node.translation.empty() && node.translation.size() != 3)
    return protocol::invalidArgument(where + ".translation: not 3 numbers");
  if (!node.rotation.empty() && node.rotation.size() != 4)
    return protocol::invalidArgument(where + ".rotation: not 4 numbers");
  if (!node.scale.empty() && node.scale.size() != 3) return protocol::invalidArgument(where + ".scale: not 3 numbers");
  double x = 0, y = 0, z = 0, w = 1;
  if (!node.rotation.empty()) {
    x = node.rotation[0], y = node.rotation[1], z = node.rotation[2], w = node.rotation[3];
    const double len = std::sqrt(x * x + y * y + z * z + w * w);
    if (!(len > 0)) return protocol::invalidArgument(where + ".rotation: a zero quaternion");
    x /= len, y /= len, z /= len, w /= len;
  }
  const double sx = node.scale.empty() ? 1 : node.scale[0];
  const double sy = node.scale.empty() ? 1 : node.scale[1];
  const double sz = node.scale.empty() ? 1 : node.scale[2];
  Mat4 m{1 - 2 * (y * y + z * z),
         2 * (x * y + z * w),
         2 * (x * z - y * w),
         0,
         2 * (x * y - z * w),
         1 - 2 * (x * x + z * z),
         2 * (y * z + x * w),
         0,
         2 * (x * z + y * w),
         2 * (y * z - x * w),
         1 - 2 * (x * x + y * y),
         0,
         0,
         0,
         0,
         1};
  for (int r = 0; r < 3; ++r) {
    m[0 + r] *= sx;
    m[4 + r] *= sy;
    m[8 + r] *= sz;
  }
  if (!node.translation.empty()) {
    m[12] = node.translation[0];
    m[13] = node.translation[1];
    m[14] = node.translation[2];
  }
  return m;
}

// One drawn primitive: which, where (JSON path) and its world transform.
struct Instance {
  int mesh, primitive;
  Mat4 world;
};

std::size_t componentBytes(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    default: return 0;
  }
}

const char* componentName(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: return "BYTE";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return "UNSIGNED_BYTE";
    case TINYGLTF_COMPONENT_TYPE_SHORT: return "SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return "UNSIGNED_SHORT";
    case TINYGLTF_COMPONENT_TYPE_INT: return "INT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: return "UNSIGNED_INT";
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return "FLOAT";
    default: return "an unknown component type";
  }
}

int typeComponents(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    default: return 0;
  }
}

double componentValue(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      std::int8_t v;
      std::memcpy(&v, p, 1);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      std::int16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

// An accessor's elements, bounds-checked: the bytes each element reads and the stride between
// them. Callers read element i at data + i * stride.
struct AccessorView {
  const unsigned char* data = nullptr;  // nullptr: no bufferView, every element is zero
  std::size_t stride = 0;
  std::size_t count = 0;
  int components = 0;
  int component_type = 0;
  bool normalized = false;

  double get(std::size_t i, int c) const {
    if (data == nullptr) return 0;
    return componentValue(data + i * stride + std::size_t(c) * componentBytes(component_type), component_type,
                          normalized);
  }
};

class Reader {
 public:
  Reader(const tinygltf::Model& model, const Json& doc, const std::string& name, const ReadOptions& options,
         ParsedMesh& out)
      : model_(model), doc_(doc), n_(name + ": "), options_(options), out_(out), sink_(out) {}

  // `types`: the accepted accessor types; `components`: the accepted component types (with
  // whether they must be normalized: 0 any, 1 must, -1 must not).
  StatusOr<AccessorView> view(int index, const std::string& where, std::initializer_list<int> types,
                              std::initializer_list<std::pair<int, int>> components) const {
    if (index < 0 || std::size_t(index) >= model_.accessors.size()) {
      return protocol::invalidArgument(n_ + where + ": accessor " + std::to_string(index) + ", the file has " +
                                       std::to_string(model_.accessors.size()));
    }
    const tinygltf::Accessor& a = model_.accessors[std::size_t(index)];
    const std::string acc = "accessor " + std::to_string(index);
    if (std::find(types.begin(), types.end(), a.type) == types.end()) {
      return protocol::invalidArgument(n_ + where + ": " + acc + " has the wrong type (" +
                                       std::to_string(typeComponents(a.type)) + " components)");
    }
    bool ok = false;
    for (const auto& [type, norm] : components) {
      ok = ok || (type == a.componentType && (norm == 0 || (norm == 1) == a.normalized));
    }
    if (!ok) {
      return protocol::invalidArgument(n_ + where + ": " + acc + " has component type " +
                                       componentName(a.componentType) + (a.normalized ? " (normalized)" : "") +
                                       ", which this attribute may not have");
    }
    if (a.sparse.isSparse) return protocol::unsupported(n_ + where + ": " + acc + " is sparse (not read)");
    AccessorView v;
    v.count = a.count;
    v.components = typeComponents(a.type);
    v.component_type = a.componentType;
    v.normalized = a.normalized;
    const std::size_t element = std::size_t(v.components) * componentBytes(a.componentType);
    if (a.bufferView < 0) return v;  // all zeros (glTF: an accessor without a bufferView)
    if (std::size_t(a.bufferView) >= model_.bufferViews.size()) {
      return protocol::invalidArgument(n_ + where + ": " + acc + ": bufferView " + std::to_string(a.bufferView) +
                                       ", the file has " + std::to_string(model_.bufferViews.size()));
    }
    const tinygltf::BufferView& bv = model_.bufferViews[std::size_t(a.bufferView)];
    const tinygltf::Buffer& buffer = model_.buffers.at(std::size_t(bv.buffer));
    v.stride = bv.byteStride != 0 ? bv.byteStride : element;
    if (v.stride < element) {
      return protocol::invalidArgument(n_ + where + ": " + acc + ": bufferView " + std::to_string(a.bufferView) +
                                       " byteStride " + std::to_string(v.stride) + " is less than an element (" +
                                       std::to_string(element) + " bytes)");
    }
    // Bytes [begin, end) of the bufferView the accessor reads, without overflow.
    const unsigned __int128 begin = a.byteOffset;
    const unsigned __int128 end =
        a.count == 0 ? begin : begin + static_cast<unsigned __int128>(v.stride) * (a.count - 1) + element;
    if (end > bv.byteLength) {
      auto str = [](unsigned __int128 x) {
        return x > std::numeric_limits<std::uint64_t>::max() ? std::string("2^64+") : std::to_string(std::uint64_t(x));
      };
      return protocol::invalidArgument(n_ + where + ": " + acc + " reads bytes " + str(begin) + ".." + str(end) +
                                       " of bufferView " + std::to_string(a.bufferView) + " (" +
                                       std::to_string(bv.byteLength) + " bytes)");
    }
    if (bv.byteOffset + bv.byteLength > buffer.data.size()) {  // precheck's ranges, against the data
      return protocol::invalidArgument(n_ + where + ": bufferView " + std::to_string(a.bufferView) +
                                       " is outside its buffer's data");
    }
    v.data = buffer.data.data() + bv.byteOffset + a.byteOffset;
    return v;
  }

  Status run() {
    PATINA_ASSIGN_OR_RETURN(std::vector<Instance> instances, drawn());
    // Vertex colours for all or none: when some drawn primitive has COLOR_0.
    has_colors_ = options_.keep_colors && std::any_of(instances.begin(), instances.end(), [&](const Instance& in) {
                    return model_.meshes[std::size_t(in.mesh)].primitives[std::size_t(in.primitive)].attributes.count(
                               "COLOR_0") != 0;
                  });
    // The weld table sized for every drawn vertex up front (at most 2^26 slots: beyond, it grows).
    std::size_t expected = 0;
    for (const Instance& in : instances) {
      const auto& attrs = model_.meshes[std::size_t(in.mesh)].primitives[std::size_t(in.primitive)].attributes;
      const auto pos = attrs.find("POSITION");
      if (pos == attrs.end() || pos->second < 0 || std::size_t(pos->second) >= model_.accessors.size()) continue;
      const tinygltf::Accessor& a = model_.accessors[std::size_t(pos->second)];
      if (a.bufferView < 0 || std::size_t(a.bufferView) >= model_.bufferViews.size()) continue;
      // At most what the bytes hold (3 bytes: the smallest VEC3), whatever the count says.
      expected += std::min<std::size_t>(a.count, model_.bufferViews[std::size_t(a.bufferView)].byteLength / 3 + 1);
    }
    std::size_t slots = 1024;
    while (slots < expected * 2 && slots < (std::size_t{1} << 26)) slots <<= 1;
    table_.assign(slots, 0xffffffffu);
    for (const Instance& in : instances) PATINA_RETURN_IF_ERROR(primitive(in));
    if (out_.mesh.positions.empty()) return protocol::invalidArgument(n_ + "no triangles (the scene draws no mesh)");
    if (!any_uv_) out_.texturing = {};
    return Status::ok();
  }

 private:
  StatusOr<std::vector<Instance>> drawn() const {
    std::vector<int> roots;
    if (!model_.scenes.empty()) {
      const int scene = model_.defaultScene >= 0 ? model_.defaultScene : 0;
      if (std::size_t(scene) >= model_.scenes.size()) {
        return protocol::invalidArgument(n_ + "scene: " + std::to_string(scene) + ", the file has " +
                                         std::to_string(model_.scenes.size()) + " scenes");
      }
      roots = model_.scenes[std::size_t(scene)].nodes;
    } else {
      std::vector<bool> child(model_.nodes.size(), false);
      for (const tinygltf::Node& node : model_.nodes) {
        for (int c : node.children) {
          if (c >= 0 && std::size_t(c) < child.size()) child[std::size_t(c)] = true;
        }
      }
      for (std::size_t i = 0; i < child.size(); ++i) {
        if (!child[i]) roots.push_back(int(i));
      }
    }
    std::vector<Instance> instances;
    std::vector<bool> seen(model_.nodes.size(), false);
    std::vector<std::pair<int, Mat4>> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.emplace_back(*it, identity());
    while (!stack.empty()) {
      auto [index, parent] = stack.back();
      stack.pop_back();
      const std::string where = n_ + "nodes[" + std::to_string(index) + "]";
      if (index < 0 || std::size_t(index) >= model_.nodes.size()) {
        return protocol::invalidArgument(n_ + "node " + std::to_string(index) + ": the file has " +
                                         std::to_string(model_.nodes.size()) + " nodes");
      }
      if (seen[std::size_t(index)]) {
        return protocol::invalidArgument(where + ": reached twice (the node hierarchy must be a tree)");
      }
      seen[std::size_t(index)] = true;
      const tinygltf::Node& node = model_.nodes[std::size_t(index)];
      PATINA_ASSIGN_OR_RETURN(Mat4 local, localTransform(node, where));
      const Mat4 world = multiply(parent, local);
      if (node.mesh >= 0) {
        if (std::size_t(node.mesh) >= model_.meshes.size()) {
          return protocol::invalidArgument(where + ".mesh: " + std::to_string(node.mesh) + ", the file has " +
                                           std::to_string(model_.meshes.size()) + " meshes");
        }
        for (std::size_t p = 0; p < model_.meshes[std::size_t(node.mesh)].primitives.size(); ++p) {
          instances.push_back({node.mesh, int(p), world});
        }
      }
      for (auto c = node.children.rbegin(); c != node.children.rend(); ++c) stack.emplace_back(*c, world);
    }
    return instances;
  }

  // The material's scan material (index in texturing.materials) and the TEXCOORD set it reads
  // (-1: no texture), and its base colour factor.
  struct MaterialUse {
    std::uint32_t index = kNoMaterial;
    int texcoord = -1;
    std::array<double, 4> factor{1, 1, 1, 1};
  };

  StatusOr<MaterialUse> material(int index, const std::string& where) {
    MaterialUse use;
    if (index < 0) return use;
    if (std::size_t(index) >= model_.materials.size()) {
      return protocol::invalidArgument(n_ + where + ".material: " + std::to_string(index) + ", the file has " +
                                       std::to_string(model_.materials.size()) + " materials");
    }
    const tinygltf::Material& m = model_.materials[std::size_t(index)];
    const std::string mw = "materials[" + std::to_string(index) + "].pbrMetallicRoughness";
    const std::vector<double>& f = m.pbrMetallicRoughness.baseColorFactor;
    if (f.size() == 4) {
      for (int k = 0; k < 4; ++k)
        use.factor[std::size_t(k)] = std::isfinite(f[std::size_t(k)]) ? f[std::size_t(k)] : 1.0;
    }
    const int texture = m.pbrMetallicRoughness.baseColorTexture.index;
    auto found = materials_.find(index);
    if (found != materials_.end()) {
      use.index = found->second;
      use.texcoord = texture >= 0 ? m.pbrMetallicRoughness.baseColorTexture.texCoord : -1;
      return use;
    }
    ScanMaterial sm;
    sm.name = m.name;
    if (texture >= 0) {
      // baseColorFactor multiplies the texture (linear); a material with a factor alone gives no
      // colour (COLOR_0 already carries it, multiplied above).
      for (int k = 0; k < 3; ++k) sm.factor[std::size_t(k)] = float(use.factor[std::size_t(k)]);
      sm.has_factor = true;
      if (std::size_t(texture) >= model_.textures.size()) {
        return protocol::invalidArgument(n_ + mw + ".baseColorTexture.index: " + std::to_string(texture) +
                                         ", the file has " + std::to_string(model_.textures.size()) + " textures");
      }
      const int source = model_.textures[std::size_t(texture)].source;
      if (source < 0 || std::size_t(source) >= model_.images.size()) {
        return protocol::invalidArgument(n_ + "textures[" + std::to_string(texture) +
                                         "].source: " + std::to_string(source) + ", the file has " +
                                         std::to_string(model_.images.size()) + " images");
      }
      const tinygltf::Image& image = model_.images[std::size_t(source)];
      const std::string iw = "images[" + std::to_string(source) + "]";
      if (image.bufferView >= 0) {
        // Checked like an accessor: the bufferView's bytes inside its buffer's data.
        const tinygltf::BufferView& bv = model_.bufferViews.at(std::size_t(image.bufferView));
        const tinygltf::Buffer& buffer = model_.buffers.at(std::size_t(bv.buffer));
        if (bv.byteOffset + bv.byteLength > buffer.data.size()) {
          return protocol::invalidArgument(n_ + iw + ".bufferView: outside its buffer's data");
        }
        sm.embedded_image.assign(reinterpret_cast<const char*>(buffer.data.data() + bv.byteOffset), bv.byteLength);
        sm.texture = iw + " (embedded " + (image.mimeType.empty() ? std::string("image") : image.mimeType) + ")";
      } else if (!image.uri.empty() && !isDataUri(image.uri)) {
        sm.texture = percentDecode(image.uri);
      } else {
        sm.embedded_image.assign(image.image.begin(), image.image.end());
        sm.texture = iw + " (embedded " + (image.mimeType.empty() ? std::string("image") : image.mimeType) + ")";
        if (sm.embedded_image.empty()) return protocol::invalidArgument(n_ + iw + ": no image data");
      }
      sm.defined_at = n_ + iw + (image.bufferView >= 0 ? ".bufferView" : ".uri");
      use.texcoord = m.pbrMetallicRoughness.baseColorTexture.texCoord;
    }
    use.index = std::uint32_t(out_.texturing.materials.size());
    out_.texturing.materials.push_back(std::move(sm));
    materials_[index] = use.index;
    return use;
  }

  static std::uint8_t linearToSrgb8(double v) {
    if (!(v > 0)) return 0;
    if (v >= 1) return 255;
    const double s = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055;
    return static_cast<std::uint8_t>(std::lround(s * 255.0));
  }

  // Adds the primitive's vertices (transformed, merged on bit-identical positions): returns the
  // mesh vertex of each.
  Status addVertices(const std::string& where, std::size_t count,
                     const std::function<std::array<double, 3>(std::size_t)>& position, const Mat4& m,
                     std::vector<std::uint32_t>& local) {
    local.resize(count);
    Mesh& mesh = out_.mesh;
    for (std::size_t i = 0; i < count; ++i) {
      const std::array<double, 3> p = position(i);
      for (int k = 0; k < 3; ++k) {
        if (!(std::fabs(p[std::size_t(k)]) <= kMaxCoordinate)) {
          return protocol::invalidArgument(n_ + where + ": vertex " + std::to_string(i) + ": " + "xyz"[k] + " is " +
                                           describeNonFinite(p[std::size_t(k)]));
        }
      }
      const double x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
      const double y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
      const double z = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
      if (const char* bad = sink_.add(x, y, z)) {
        const double v = bad[0] == 'x' ? x : bad[0] == 'y' ? y : z;
        return protocol::invalidArgument(n_ + where + ": vertex " + std::to_string(i) + ": " + bad +
                                         " after the node transform is " + describeNonFinite(v));
      }
      const std::uint32_t next = std::uint32_t(mesh.positions.size() - 1);
      const std::uint32_t same = weld(next);
      if (same != next) mesh.positions.pop_back();
      local[i] = same;
      if (mesh.positions.size() > std::size_t{0xfffffffe}) {
        return protocol::resourceExhausted(n_ + "more than 2^32-1 vertices");
      }
    }
    return Status::ok();
  }

  Status primitive(const Instance& in) {
    const tinygltf::Primitive& prim = model_.meshes[std::size_t(in.mesh)].primitives[std::size_t(in.primitive)];
    const std::string where =
        "meshes[" + std::to_string(in.mesh) + "].primitives[" + std::to_string(in.primitive) + "]";
    const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
    if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN) {
      static const char* const kModes[] = {"POINTS", "LINES", "LINE_LOOP", "LINE_STRIP"};
      const std::string what = mode >= 0 && mode < 4 ? kModes[mode] : "unknown";
      return protocol::unsupported(n_ + where + ".mode: " + std::to_string(mode) + " (" + what +
                                   "): only triangles are read (TRIANGLES, TRIANGLE_STRIP, TRIANGLE_FAN)");
    }
    auto pos = prim.attributes.find("POSITION");
    if (pos == prim.attributes.end()) return protocol::invalidArgument(n_ + where + ".attributes.POSITION: missing");
    PATINA_ASSIGN_OR_RETURN(MaterialUse mat, material(prim.material, where));
    const bool textured = options_.keep_texturing && mat.texcoord >= 0;
    const std::string uv_name = "TEXCOORD_" + std::to_string(std::max(mat.texcoord, 0));

    std::vector<std::uint32_t> local;    // mesh vertex of each primitive vertex
    std::vector<std::uint32_t> corners;  // primitive vertex of each index
    std::vector<std::array<float, 2>> uvs;
    std::vector<Rgba8> colors;
    std::size_t count = 0;

    const Json* draco = nullptr;
    if (auto ext = prim.extensions.find("KHR_draco_mesh_compression"); ext != prim.extensions.end()) {
      const Json& p = doc_["meshes"][std::size_t(in.mesh)]["primitives"][std::size_t(in.primitive)];
      draco = &p["extensions"]["KHR_draco_mesh_compression"];
    }
    if (draco != nullptr) {
      PATINA_RETURN_IF_ERROR(readDraco(*draco, where + ".extensions.KHR_draco_mesh_compression", in, mode, textured,
                                       uv_name, mat, local, corners, uvs, colors, count));
    } else {
      const std::string pw = where + ".attributes.POSITION";
      PATINA_ASSIGN_OR_RETURN(AccessorView p, view(pos->second, pw, {TINYGLTF_TYPE_VEC3},
                                                   {{TINYGLTF_COMPONENT_TYPE_FLOAT, 0},
                                                    {TINYGLTF_COMPONENT_TYPE_BYTE, 0},
                                                    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, 0},
                                                    {TINYGLTF_COMPONENT_TYPE_SHORT, 0},
                                                    {TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, 0}}));
      if (p.data == nullptr && p.count > 0) {
        // glTF reads such an accessor as zeros (for sparse values, which are not read): no geometry.
        return protocol::invalidArgument(n_ + pw + ": accessor " + std::to_string(pos->second) +
                                         " has no bufferView (every position would be 0)");
      }
      count = p.count;
      PATINA_RETURN_IF_ERROR(addVertices(
          pw, count,
          [&](std::size_t i) {
            return std::array<double, 3>{p.get(i, 0), p.get(i, 1), p.get(i, 2)};
          },
          in.world, local));
      if (prim.indices >= 0) {
        const std::string iw = where + ".indices";
        PATINA_ASSIGN_OR_RETURN(AccessorView ix, view(prim.indices, iw, {TINYGLTF_TYPE_SCALAR},
                                                      {{TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, -1},
                                                       {TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, -1},
                                                       {TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, -1}}));
        corners.resize(ix.count);
        for (std::size_t i = 0; i < ix.count; ++i) {
          const double v = ix.get(i, 0);
          if (v >= double(count)) {
            return protocol::invalidArgument(n_ + iw + ": index " + std::to_string(i) + " is " +
                                             std::to_string(std::uint64_t(v)) + ", beyond the " +
                                             std::to_string(count) + " vertices of POSITION");
          }
          corners[i] = std::uint32_t(v);
        }
      } else {
        corners.resize(count);
        for (std::size_t i = 0; i < count; ++i) corners[i] = std::uint32_t(i);
      }
      if (textured) {
        auto t = prim.attributes.find(uv_name);
        if (t != prim.attributes.end()) {
          PATINA_ASSIGN_OR_RETURN(AccessorView uv,
                                  view(t->second, where + ".attributes." + uv_name, {TINYGLTF_TYPE_VEC2},
                                       {{TINYGLTF_COMPONENT_TYPE_FLOAT, 0},
                                        {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, 1},
                                        {TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, 1}}));
          if (uv.count != count) {
            return protocol::invalidArgument(n_ + where + ".attributes." + uv_name + ": " + std::to_string(uv.count) +
                                             " elements, POSITION has " + std::to_string(count));
          }
          uvs.resize(count);
          for (std::size_t i = 0; i < count; ++i) uvs[i] = {float(uv.get(i, 0)), float(1.0 - uv.get(i, 1))};
        }
      }
      if (has_colors_) {
        auto c = prim.attributes.find("COLOR_0");
        if (c != prim.attributes.end()) {
          const std::string cw = where + ".attributes.COLOR_0";
          PATINA_ASSIGN_OR_RETURN(AccessorView col, view(c->second, cw, {TINYGLTF_TYPE_VEC3, TINYGLTF_TYPE_VEC4},
                                                         {{TINYGLTF_COMPONENT_TYPE_FLOAT, 0},
                                                          {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, 1},
                                                          {TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, 1}}));
          if (col.count != count) {
            return protocol::invalidArgument(n_ + cw + ": " + std::to_string(col.count) + " elements, POSITION has " +
                                             std::to_string(count));
          }
          colors.resize(count);
          for (std::size_t i = 0; i < count; ++i) {
            colors[i] = {linearToSrgb8(col.get(i, 0) * mat.factor[0]), linearToSrgb8(col.get(i, 1) * mat.factor[1]),
                         linearToSrgb8(col.get(i, 2) * mat.factor[2]), 255};
          }
        }
      }
    }
    return addTriangles(where, in, mode, mat, textured, local, corners, uvs, colors, count);
  }

  Status readDraco(const Json& ext, const std::string& where, const Instance& in, int mode, bool textured,
                   const std::string& uv_name, const MaterialUse& mat, std::vector<std::uint32_t>& local,
                   std::vector<std::uint32_t>& corners, std::vector<std::array<float, 2>>& uvs,
                   std::vector<Rgba8>& colors, std::size_t& count) {
    if (mode != TINYGLTF_MODE_TRIANGLES) {
      return protocol::unsupported(n_ + where + ": a Draco primitive must be TRIANGLES");
    }
    if (!ext.is_object() || !ext.contains("bufferView") || !isUint(ext["bufferView"]) || !ext.contains("attributes") ||
        !ext["attributes"].is_object()) {
      return protocol::invalidArgument(n_ + where + ": bufferView and attributes are required");
    }
    const std::uint64_t bvi = ext["bufferView"].get<std::uint64_t>();
    if (bvi >= model_.bufferViews.size()) {
      return protocol::invalidArgument(n_ + where + ".bufferView: " + std::to_string(bvi) + ", the file has " +
                                       std::to_string(model_.bufferViews.size()));
    }
    const tinygltf::BufferView& bv = model_.bufferViews[bvi];
    const tinygltf::Buffer& buffer = model_.buffers.at(std::size_t(bv.buffer));
    if (bv.byteOffset + bv.byteLength > buffer.data.size()) {
      return protocol::invalidArgument(n_ + where + ".bufferView: outside its buffer's data");
    }
    draco::DecoderBuffer db;
    db.Init(reinterpret_cast<const char*>(buffer.data.data() + bv.byteOffset), bv.byteLength);
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&db);
    if (!decoded.ok()) {
      return protocol::invalidArgument(n_ + where + ": Draco cannot decode bufferView " + std::to_string(bvi) + ": " +
                                       decoded.status().error_msg_string());
    }
    const std::unique_ptr<draco::Mesh> dm = std::move(decoded).value();
    auto attribute = [&](const char* semantic, int components, const draco::PointAttribute*& found) -> Status {
      found = nullptr;
      const Json& attrs = ext["attributes"];
      if (!attrs.contains(semantic)) return Status::ok();
      if (!isUint(attrs[semantic]))
        return protocol::invalidArgument(n_ + where + ".attributes." + semantic + ": not an id");
      found = dm->GetAttributeByUniqueId(attrs[semantic].get<std::uint32_t>());
      if (found == nullptr || found->num_components() < components) {
        return protocol::invalidArgument(n_ + where + ".attributes." + semantic +
                                         ": no such Draco attribute with at least " + std::to_string(components) +
                                         " components");
      }
      return Status::ok();
    };
    const draco::PointAttribute *position = nullptr, *uv = nullptr, *color = nullptr;
    PATINA_RETURN_IF_ERROR(attribute("POSITION", 3, position));
    if (position == nullptr) return protocol::invalidArgument(n_ + where + ".attributes.POSITION: missing");
    if (textured) PATINA_RETURN_IF_ERROR(attribute(uv_name.c_str(), 2, uv));
    if (has_colors_) PATINA_RETURN_IF_ERROR(attribute("COLOR_0", 3, color));
    count = dm->num_points();
    const std::string pw = where + ".attributes.POSITION";
    PATINA_RETURN_IF_ERROR(addVertices(
        pw, count,
        [&](std::size_t i) {
          std::array<double, 3> p{};
          position->ConvertValue<double, 3>(position->mapped_index(draco::PointIndex(std::uint32_t(i))), p.data());
          return p;
        },
        in.world, local));
    if (uv != nullptr) {
      uvs.resize(count);
      for (std::size_t i = 0; i < count; ++i) {
        std::array<double, 2> t{};
        uv->ConvertValue<double, 2>(uv->mapped_index(draco::PointIndex(std::uint32_t(i))), t.data());
        uvs[i] = {float(t[0]), float(1.0 - t[1])};
      }
    }
    if (color != nullptr) {
      colors.resize(count);
      for (std::size_t i = 0; i < count; ++i) {
        std::array<double, 4> c{0, 0, 0, 1};
        color->ConvertValue<double>(color->mapped_index(draco::PointIndex(std::uint32_t(i))),
                                    std::min<int>(color->num_components(), 4), c.data());
        colors[i] = {linearToSrgb8(c[0] * mat.factor[0]), linearToSrgb8(c[1] * mat.factor[1]),
                     linearToSrgb8(c[2] * mat.factor[2]), 255};
      }
    }
    corners.resize(std::size_t(dm->num_faces()) * 3);
    for (draco::FaceIndex f(0); f < dm->num_faces(); ++f) {
      const auto& face = dm->face(f);
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t v = face[k].value();
        if (v >= count) {
          return protocol::invalidArgument(n_ + where + ": face " + std::to_string(f.value()) + " names point " +
                                           std::to_string(v) + ", beyond the " + std::to_string(count));
        }
        corners[std::size_t(f.value()) * 3 + std::size_t(k)] = v;
      }
    }
    return Status::ok();
  }

  Status addTriangles(const std::string& where, const Instance& in, int mode, const MaterialUse& mat, bool textured,
                      const std::vector<std::uint32_t>& local, const std::vector<std::uint32_t>& corners,
                      const std::vector<std::array<float, 2>>& uvs, const std::vector<Rgba8>& colors,
                      std::size_t count) {
    Mesh& mesh = out_.mesh;
    ScanTexturing& tex = out_.texturing;
    // Colours of the vertices this primitive added (the first one's colour is kept for merged).
    if (has_colors_) {
      const Rgba8 flat{linearToSrgb8(mat.factor[0]), linearToSrgb8(mat.factor[1]), linearToSrgb8(mat.factor[2]), 255};
      const std::size_t before = mesh.colors.size();
      mesh.colors.resize(mesh.positions.size(), flat);
      for (std::size_t i = 0; i < count && !colors.empty(); ++i) {
        if (local[i] >= before) mesh.colors[local[i]] = colors[i];
      }
    }
    const bool flip = determinant3(in.world) < 0;
    std::uint32_t uv_base = kNoUv;
    if (textured && !uvs.empty() && options_.keep_texturing) {
      uv_base = std::uint32_t(tex.uvs.size());
      tex.uvs.insert(tex.uvs.end(), uvs.begin(), uvs.end());
      if (!any_uv_) {
        any_uv_ = true;
        tex.corner_uv.assign(mesh.triangles.size(), {kNoUv, kNoUv, kNoUv});
        tex.triangle_material.assign(mesh.triangles.size(), kNoMaterial);
      }
    }
    auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
      if (flip) std::swap(b, c);
      mesh.triangles.push_back({local[a], local[b], local[c]});
      if (any_uv_) {
        if (uv_base != kNoUv) {
          tex.corner_uv.push_back({uv_base + a, uv_base + b, uv_base + c});
        } else {
          tex.corner_uv.push_back({kNoUv, kNoUv, kNoUv});
        }
        tex.triangle_material.push_back(mat.index);
      }
    };
    const std::size_t n = corners.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (n % 3 != 0) {
        return protocol::invalidArgument(n_ + where + ": " + std::to_string(n) +
                                         (primIndexed(in) ? " indices" : " vertices") + ", not a multiple of 3");
      }
      for (std::size_t i = 0; i + 2 < n; i += 3) emit(corners[i], corners[i + 1], corners[i + 2]);
    } else if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
      for (std::size_t i = 0; i + 2 < n; ++i) {
        if (i % 2 == 0) {
          emit(corners[i], corners[i + 1], corners[i + 2]);
        } else {
          emit(corners[i + 1], corners[i], corners[i + 2]);
        }
      }
    } else {
      for (std::size_t i = 1; i + 1 < n; ++i) emit(corners[0], corners[i], corners[i + 1]);
    }
    return Status::ok();
  }

  bool primIndexed(const Instance& in) const {
    return model_.meshes[std::size_t(in.mesh)].primitives[std::size_t(in.primitive)].indices >= 0;
  }

  // Position bits (-0 as +0) and their hash, for the weld.
  std::array<std::uint32_t, 3> keyOf(std::uint32_t v) const {
    std::array<std::uint32_t, 3> key{};
    for (int k = 0; k < 3; ++k) {
      float f = out_.mesh.positions[v][std::size_t(k)];
      if (f == 0.0f) f = 0.0f;
      std::memcpy(&key[std::size_t(k)], &f, 4);
    }
    return key;
  }
  static std::size_t hashOf(const std::array<std::uint32_t, 3>& k) {
    std::uint64_t h = (std::uint64_t(k[0]) * 0x9E3779B185EBCA87ull) ^ (std::uint64_t(k[1]) * 0xC2B2AE3D27D4EB4Full) ^
                      (std::uint64_t(k[2]) * 0x165667B19E3779F9ull);
    h ^= h >> 29;
    return std::size_t(h * 0xBF58476D1CE4E5B9ull);
  }
  // The first vertex at vertex v's position (v itself when it is new): an open-addressing table
  // of vertex numbers, kept at most half full.
  std::uint32_t weld(std::uint32_t v) {
    constexpr std::uint32_t kEmpty = 0xffffffffu;
    if ((std::size_t(welded_count_) + 1) * 2 > table_.size()) {
      std::vector<std::uint32_t> bigger(std::max<std::size_t>(1024, table_.size() * 2), kEmpty);
      for (std::uint32_t there : table_) {
        if (there == kEmpty) continue;
        std::size_t slot = hashOf(keyOf(there)) & (bigger.size() - 1);
        while (bigger[slot] != kEmpty) slot = (slot + 1) & (bigger.size() - 1);
        bigger[slot] = there;
      }
      table_ = std::move(bigger);
    }
    const auto key = keyOf(v);
    std::size_t slot = hashOf(key) & (table_.size() - 1);
    while (true) {
      const std::uint32_t there = table_[slot];
      if (there == kEmpty) {
        table_[slot] = v;
        ++welded_count_;
        return v;
      }
      if (keyOf(there) == key) return there;
      slot = (slot + 1) & (table_.size() - 1);
    }
  }

  const tinygltf::Model& model_;
  const Json& doc_;
  const std::string n_;
  const ReadOptions& options_;
  ParsedMesh& out_;
  PositionSink sink_;
  bool has_colors_ = false;
  bool any_uv_ = false;
  std::map<int, std::uint32_t> materials_;  // glTF material -> texturing.materials
  std::vector<std::uint32_t> table_;        // weld(): vertex numbers by position hash
  std::uint32_t welded_count_ = 0;
};

}  // namespace

bool looksLikeGlb(std::string_view bytes) { return bytes.substr(0, 4) == "glTF"; }

bool looksLikeGltfJson(std::string_view bytes) {
  for (char c : bytes) {
    if (isSpace(c)) continue;
    return c == '{';
  }
  return false;
}

StatusOr<ParsedMesh> readGltf(std::string_view bytes, const std::string& name, const ReadOptions& options) {
  const bool glb = looksLikeGlb(bytes);
  if (bytes.size() > 0xffffffffu) return protocol::invalidArgument(name + ": more than 4 GiB (glTF's own limit)");
  std::string_view json_text = bytes;
  std::uint64_t bin_bytes = 0;
  if (glb) {
    PATINA_ASSIGN_OR_RETURN(json_text, glbJson(bytes, name));
    const std::size_t next = 20 + json_text.size();
    if (next + 8 <= bytes.size()) bin_bytes = le32(bytes.data() + next);
  }
  const Json doc = Json::parse(json_text.begin(), json_text.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) {
    return protocol::invalidArgument(name + ": not glTF (" + (glb ? "the GLB's JSON chunk" : "the file") +
                                     " is not valid JSON)");
  }
  std::map<std::string, std::string> files;
  PATINA_RETURN_IF_ERROR(precheck(doc, name, glb, bin_bytes, options, files));

  // tinygltf 2.7 refuses an `indices` accessor without a bufferView, which is what a Draco
  // primitive has (its indices are in the Draco stream): it sees the document without them.
  std::string patched;
  {
    Json copy;
    bool strip = false;
    if (auto meshes = doc.find("meshes"); meshes != doc.end() && meshes->is_array()) {
      for (std::size_t m = 0; m < meshes->size(); ++m) {
        const Json& mesh = (*meshes)[m];
        if (!mesh.is_object() || !mesh.contains("primitives") || !mesh["primitives"].is_array()) continue;
        for (std::size_t q = 0; q < mesh["primitives"].size(); ++q) {
          const Json& prim = mesh["primitives"][q];
          if (!prim.is_object() || !prim.contains("indices") || !prim.contains("extensions") ||
              !prim["extensions"].is_object() || !prim["extensions"].contains("KHR_draco_mesh_compression"))
            continue;
          if (!strip) copy = doc;
          strip = true;
          copy["meshes"][m]["primitives"][q].erase("indices");
        }
      }
    }
    if (strip) {
      std::string text = copy.dump();
      if (!glb) {
        patched = std::move(text);
      } else {
        while (text.size() % 4 != 0) text.push_back(' ');
        const std::string_view rest = bytes.substr(20 + json_text.size());
        patched.reserve(20 + text.size() + rest.size());
        auto u32 = [&](std::uint64_t v) {
          const std::uint32_t x = static_cast<std::uint32_t>(v);
          patched.append(reinterpret_cast<const char*>(&x), 4);
        };
        patched = "glTF";
        u32(2);
        u32(20 + text.size() + rest.size());
        u32(text.size());
        u32(kChunkJson);
        patched += text;
        patched += rest;
      }
      if (patched.size() > 0xffffffffu) return protocol::invalidArgument(name + ": more than 4 GiB");
      bytes = patched;
    }
  }

  tinygltf::TinyGLTF loader;
  Files fs_data{&files};
  loader.SetFsCallbacks({&fileExists, &expandPath, &readWholeFile, &writeWholeFile, &fs_data});
  loader.SetImageLoader(&keepImage, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool loaded = false;
  if (glb) {
    loaded = loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(bytes.data()),
                                         static_cast<unsigned int>(bytes.size()), "");
  } else {
    loaded = loader.LoadASCIIFromString(&model, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()), "");
  }
  if (!loaded) return protocol::invalidArgument(name + ": glTF: " + firstLine(err.empty() ? warn : err));

  ParsedMesh out;
  out.format = glb ? "glb" : "gltf";
  Reader reader(model, doc, name, options, out);
  PATINA_RETURN_IF_ERROR(reader.run());
  if (!options.keep_texturing) out.texturing = {};
  return out;
}

}  // namespace patina::bake
