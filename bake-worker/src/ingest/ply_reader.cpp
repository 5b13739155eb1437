// A focused streaming PLY reader: one pass over the bytes, decoding straight into the Mesh
// vectors (no per-property records, no intermediate copies), which is what keeps binary PLY
// above the 300 MB/s target and peak memory near the mesh size (docs/benchmarks.md "Ingest").
#include "ingest/ply_reader.h"

#include <array>
#include <bit>
#include <cstdint>
#include <optional>
#include <vector>

namespace patina::bake {
namespace {

using protocol::Status;
using protocol::StatusOr;

enum class PlyType : std::uint8_t { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::size_t typeSize(PlyType t) {
  switch (t) {
    case PlyType::kInt8:
    case PlyType::kUint8: return 1;
    case PlyType::kInt16:
    case PlyType::kUint16: return 2;
    case PlyType::kInt32:
    case PlyType::kUint32:
    case PlyType::kFloat32: return 4;
    case PlyType::kFloat64: return 8;
  }
  return 1;
}

bool isFloatType(PlyType t) { return t == PlyType::kFloat32 || t == PlyType::kFloat64; }

std::optional<PlyType> parseType(std::string_view s) {
  if (s == "char" || s == "int8") return PlyType::kInt8;
  if (s == "uchar" || s == "uint8") return PlyType::kUint8;
  if (s == "short" || s == "int16") return PlyType::kInt16;
  if (s == "ushort" || s == "uint16") return PlyType::kUint16;
  if (s == "int" || s == "int32") return PlyType::kInt32;
  if (s == "uint" || s == "uint32") return PlyType::kUint32;
  if (s == "float" || s == "float32") return PlyType::kFloat32;
  if (s == "double" || s == "float64") return PlyType::kFloat64;
  return std::nullopt;
}

// What a vertex property is used for.
// kTexcoord / kTexnumber are face properties (MeshLab's per-wedge UVs and texture index).
enum class Role : std::uint8_t {
  kSkip,
  kX,
  kY,
  kZ,
  kNx,
  kNy,
  kNz,
  kRed,
  kGreen,
  kBlue,
  kAlpha,
  kU,
  kV,
  kIndices,
  kTexcoord,
  kTexnumber
};

struct PlyProperty {
  std::string name;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
  PlyType type = PlyType::kFloat32;
  Role role = Role::kSkip;
};

enum class ElementKind { kVertex, kFace, kTristrips, kOther };

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  ElementKind kind = ElementKind::kOther;
  std::vector<PlyProperty> properties;
};

enum class PlyEncoding { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  std::size_t data_offset = 0;
  // `comment TextureFile <name>` lines (MeshLab, VCG), in order: texture k is what a face with
  // `texnumber` k uses (texture 0 without a texnumber).
  struct TextureFile {
    std::string name;
    std::size_t line = 0;
  };
  std::vector<TextureFile> texture_files;
};

// More TextureFile comments than this is no scan: refused, bounding memory.
constexpr std::size_t kMaxTextureFiles = 4096;

std::vector<std::string_view> splitWords(std::string_view line) {
  std::vector<std::string_view> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isBlank(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !isBlank(line[j])) ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

Role vertexRole(std::string_view n) {
  if (n == "x") return Role::kX;
  if (n == "y") return Role::kY;
  if (n == "z") return Role::kZ;
  if (n == "nx") return Role::kNx;
  if (n == "ny") return Role::kNy;
  if (n == "nz") return Role::kNz;
  if (n == "red" || n == "r" || n == "diffuse_red") return Role::kRed;
  if (n == "green" || n == "g" || n == "diffuse_green") return Role::kGreen;
  if (n == "blue" || n == "b" || n == "diffuse_blue") return Role::kBlue;
  if (n == "alpha" || n == "a" || n == "diffuse_alpha") return Role::kAlpha;
  // Per-vertex texture coordinates, by the names MeshLab, Blender and VCG write.
  if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s") return Role::kU;
  if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t") return Role::kV;
  return Role::kSkip;
}

StatusOr<PlyHeader> parseHeader(std::string_view bytes, const std::string& name) {
  PlyHeader header;
  std::size_t pos = 0;
  std::size_t line_number = 0;
  bool saw_format = false;
  auto fail = [&](const std::string& why) {
    return protocol::invalidArgument(name + ": header line " + std::to_string(line_number) + ": " + why);
  };
  while (true) {
    if (pos >= bytes.size()) {
      return protocol::invalidArgument(name + ": header: no end_header line");
    }
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) eol = bytes.size();
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line_number == 1) {
      if (line != "ply") return protocol::unsupported(name + ": not a PLY file (first line is not 'ply')");
      continue;
    }
    const std::vector<std::string_view> w = splitWords(line);
    if (w.empty()) continue;
    if (w[0] == "comment" && w.size() >= 3 && w[1] == "TextureFile") {
      if (header.texture_files.size() >= kMaxTextureFiles) {
        return fail("more than " + std::to_string(kMaxTextureFiles) + " TextureFile comments");
      }
      // The name is the rest of the line (it may hold blanks).
      const std::size_t at = line.find("TextureFile") + 11;
      std::string_view rest = line.substr(at);
      while (!rest.empty() && isBlank(rest.front())) rest.remove_prefix(1);
      while (!rest.empty() && isBlank(rest.back())) rest.remove_suffix(1);
      header.texture_files.push_back({std::string(rest), line_number});
      continue;
    }
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      if (!saw_format) return fail("end_header before a format line");
      header.data_offset = std::min(pos, bytes.size());
      break;
    }
    if (w[0] == "format") {
      if (w.size() < 2) return fail("format line without a format");
      if (w[1] == "ascii") header.encoding = PlyEncoding::kAscii;
      else if (w[1] == "binary_little_endian") header.encoding = PlyEncoding::kBinaryLittleEndian;
      else if (w[1] == "binary_big_endian") header.encoding = PlyEncoding::kBinaryBigEndian;
      else
        return protocol::unsupported(name + ": header line " + std::to_string(line_number) + ": unknown PLY format " +
                                     quoteToken(w[1]));
      saw_format = true;
      continue;
    }
    if (w[0] == "element") {
      if (w.size() != 3) return fail("expected 'element <name> <count>'");
      PlyElement e;
      e.name = std::string(w[1]);
      const char* end = w[2].data() + w[2].size();
      auto [p, ec] = std::from_chars(w[2].data(), end, e.count);
      if (ec != std::errc() || p != end) return fail("bad element count " + quoteToken(w[2]));
      if (e.name == "vertex") e.kind = ElementKind::kVertex;
      else if (e.name == "face") e.kind = ElementKind::kFace;
      else if (e.name == "tristrips") e.kind = ElementKind::kTristrips;
      for (const PlyElement& other : header.elements) {
        if (other.name == e.name && e.kind != ElementKind::kOther) return fail("second '" + e.name + "' element");
      }
      header.elements.push_back(std::move(e));
      continue;
    }
    if (w[0] == "property") {
      if (header.elements.empty()) return fail("property before any element");
      PlyElement& e = header.elements.back();
      PlyProperty prop;
      if (w.size() >= 2 && w[1] == "list") {
        if (w.size() != 5) return fail("expected 'property list <count type> <type> <name>'");
        auto ct = parseType(w[2]);
        auto it = parseType(w[3]);
        if (!ct || !it) {
          return protocol::unsupported(name + ": header line " + std::to_string(line_number) +
                                       ": unknown property type " + quoteToken(!ct ? w[2] : w[3]));
        }
        prop.is_list = true;
        prop.count_type = *ct;
        prop.type = *it;
        prop.name = std::string(w[4]);
        if (isFloatType(prop.count_type)) {
          return protocol::unsupported(name + ": header line " + std::to_string(line_number) +
                                       ": list count type must be an integer type");
        }
      } else {
        if (w.size() != 3) return fail("expected 'property <type> <name>'");
        auto t = parseType(w[1]);
        if (!t) {
          return protocol::unsupported(name + ": header line " + std::to_string(line_number) +
                                       ": unknown property type " + quoteToken(w[1]));
        }
        prop.type = *t;
        prop.name = std::string(w[2]);
      }
      if (e.kind == ElementKind::kVertex && !prop.is_list) prop.role = vertexRole(prop.name);
      if ((e.kind == ElementKind::kFace || e.kind == ElementKind::kTristrips) && prop.is_list &&
          (prop.name == "vertex_indices" || prop.name == "vertex_index")) {
        if (isFloatType(prop.type)) {
          return protocol::unsupported(name + ": header line " + std::to_string(line_number) +
                                       ": vertex index type must be an integer type");
        }
        prop.role = Role::kIndices;
      }
      if (e.kind == ElementKind::kFace && prop.is_list && prop.name == "texcoord") {
        if (!isFloatType(prop.type)) {
          return protocol::unsupported(name + ": header line " + std::to_string(line_number) +
                                       ": texcoord type must be float or double");
        }
        prop.role = Role::kTexcoord;
      }
      if (e.kind == ElementKind::kFace && !prop.is_list && prop.name == "texnumber") {
        if (isFloatType(prop.type)) {
          return protocol::unsupported(name + ": header line " + std::to_string(line_number) +
                                       ": texnumber type must be an integer type");
        }
        prop.role = Role::kTexnumber;
      }
      for (const PlyProperty& other : e.properties) {
        if (prop.role != Role::kSkip && other.role == prop.role) {
          return fail("property " + quoteToken(prop.name) + " given twice");
        }
      }
      e.properties.push_back(std::move(prop));
      continue;
    }
    return fail("unknown header keyword " + quoteToken(w[0]));
  }
  // Consistency of what Patina needs.
  bool has_vertex = false;
  for (const PlyElement& e : header.elements) {
    if (e.kind == ElementKind::kVertex) {
      has_vertex = true;
      int xyz = 0;
      for (const PlyProperty& p : e.properties) {
        if (p.role == Role::kX || p.role == Role::kY || p.role == Role::kZ) ++xyz;
      }
      if (xyz != 3) return protocol::invalidArgument(name + ": header: vertex element lacks x, y or z");
    }
    if (e.kind == ElementKind::kFace || e.kind == ElementKind::kTristrips) {
      int lists = 0;
      for (const PlyProperty& p : e.properties) lists += p.role == Role::kIndices;
      if (lists != 1 && e.count > 0) {
        return protocol::invalidArgument(name + ": header: " + e.name + " element has no vertex_indices list");
      }
    }
  }
  if (!has_vertex) return protocol::invalidArgument(name + ": header: no vertex element");
  return header;
}

// ---- binary values ----

template <typename T>
T loadRaw(const char* p, bool swap) {
  T v;
  if constexpr (sizeof(T) == 1) {
    std::memcpy(&v, p, 1);
  } else {
    using U = std::conditional_t<sizeof(T) == 2, std::uint16_t,
                                 std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>;
    U u;
    std::memcpy(&u, p, sizeof(U));
    if (swap) {
      if constexpr (sizeof(U) == 2) u = static_cast<U>(__builtin_bswap16(u));
      else if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
      else u = __builtin_bswap64(u);
    }
    std::memcpy(&v, &u, sizeof(U));
  }
  return v;
}

double loadDouble(const char* p, PlyType t, bool swap) {
  switch (t) {
    case PlyType::kInt8: return loadRaw<std::int8_t>(p, swap);
    case PlyType::kUint8: return loadRaw<std::uint8_t>(p, swap);
    case PlyType::kInt16: return loadRaw<std::int16_t>(p, swap);
    case PlyType::kUint16: return loadRaw<std::uint16_t>(p, swap);
    case PlyType::kInt32: return loadRaw<std::int32_t>(p, swap);
    case PlyType::kUint32: return loadRaw<std::uint32_t>(p, swap);
    case PlyType::kFloat32: return loadRaw<float>(p, swap);
    case PlyType::kFloat64: return loadRaw<double>(p, swap);
  }
  return 0;
}

std::int64_t loadInteger(const char* p, PlyType t, bool swap) {
  switch (t) {
    case PlyType::kInt8: return loadRaw<std::int8_t>(p, swap);
    case PlyType::kUint8: return loadRaw<std::uint8_t>(p, swap);
    case PlyType::kInt16: return loadRaw<std::int16_t>(p, swap);
    case PlyType::kUint16: return loadRaw<std::uint16_t>(p, swap);
    case PlyType::kInt32: return loadRaw<std::int32_t>(p, swap);
    case PlyType::kUint32: return loadRaw<std::uint32_t>(p, swap);
    default: return -1;  // float index types are refused by the header parser
  }
}

// A colour channel from any property type: uchar as is, ushort scaled, floats in [0, 1].
std::uint8_t toColorByte(double v, PlyType t) {
  if (isFloatType(t)) return unitToByte(v);
  if (t == PlyType::kUint16) return static_cast<std::uint8_t>(static_cast<unsigned>(v) >> 8);
  return static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0));
}

// The part of reading that is the same for ASCII and binary: where values go.
class MeshBuilder {
 public:
  MeshBuilder(ParsedMesh& out, const std::string& name, std::uint64_t vertex_count, std::size_t texture_files)
      : out_(out), name_(name), vertex_count_(vertex_count), texture_files_(texture_files), positions_(out),
        first_face_(std::max<std::size_t>(1, texture_files), UINT64_MAX) {}

  Status beginVertices(const PlyElement& e, const ReadOptions& options, std::uint64_t reserve) {
    bool n[3] = {false, false, false};
    bool c[4] = {false, false, false, false};
    bool uv[2] = {false, false};
    for (const PlyProperty& p : e.properties) {
      if (p.role == Role::kU) uv[0] = true;
      if (p.role == Role::kV) uv[1] = true;
      if (p.role >= Role::kNx && p.role <= Role::kNz) n[static_cast<int>(p.role) - static_cast<int>(Role::kNx)] = true;
      if (p.role >= Role::kRed && p.role <= Role::kAlpha)
        c[static_cast<int>(p.role) - static_cast<int>(Role::kRed)] = true;
    }
    want_normals_ = options.keep_normals && n[0] && n[1] && n[2];
    want_colors_ = options.keep_colors && c[0] && c[1] && c[2];
    want_uvs_ = options.keep_texturing && uv[0] && uv[1];
    if (want_uvs_) out_.texturing.uvs.reserve(reserve);
    out_.mesh.positions.reserve(reserve);
    if (want_normals_) out_.mesh.normals.reserve(reserve);
    if (want_colors_) out_.mesh.colors.reserve(reserve);
    return Status::ok();
  }

  bool wantNormals() const { return want_normals_; }
  bool wantColors() const { return want_colors_; }
  bool wantUvs() const { return want_uvs_; }

  Status addVertex(std::uint64_t i, const double* xyz, const float* normal, const Rgba8& color,
                   const float* uv = nullptr) {
    if (want_uvs_ && uv != nullptr) {
      if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) {
        return protocol::invalidArgument(name_ + ": vertex " + std::to_string(i) +
                                         ": texture coordinate is not finite");
      }
      out_.texturing.uvs.push_back({uv[0], uv[1]});
    }
    if (const char* bad = positions_.add(xyz[0], xyz[1], xyz[2])) {
      const double v = xyz[bad[0] - 'x'];
      return protocol::invalidArgument(name_ + ": vertex " + std::to_string(i) + ": coordinate " + bad + " is " +
                                       describeNonFinite(v));
    }
    if (want_normals_) out_.mesh.normals.push_back({normal[0], normal[1], normal[2]});
    if (want_colors_) out_.mesh.colors.push_back(color);
    return Status::ok();
  }

  Status badIndex(const std::string& element, std::uint64_t i, std::int64_t index) const {
    return protocol::invalidArgument(name_ + ": " + element + " " + std::to_string(i) + ": vertex index " +
                                     std::to_string(index) + " out of range (" + std::to_string(vertex_count_) +
                                     " vertices)");
  }

  // A polygon, fan triangulated. Indices already range checked.
  void addPolygon(const std::uint32_t* v, std::size_t n) {
    for (std::size_t k = 2; k < n; ++k) out_.mesh.triangles.push_back({v[0], v[k - 1], v[k]});
  }

  // Before a face element: whether its records carry per-corner UVs (`texcoord`) and a texture
  // index (`texnumber`) that are kept.
  void beginFaces(const PlyElement& e, const ReadOptions& options) {
    face_uvs_ = face_texnumber_ = false;
    if (!options.keep_texturing) return;
    for (const PlyProperty& p : e.properties) {
      if (p.role == Role::kTexcoord) face_uvs_ = true;
      if (p.role == Role::kTexnumber) face_texnumber_ = true;
    }
  }

  // One face record, after all its properties: the polygon (indices range checked), its
  // `texcoord` values (u v per corner, when the element has them) and `texnumber` (0 without).
  Status addFace(const std::string& element, std::uint64_t i, const std::vector<std::uint32_t>& polygon,
                 const std::vector<double>& texcoord, std::int64_t texnumber) {
    const std::size_t n = polygon.size();
    ScanTexturing& tex = out_.texturing;
    std::vector<Triangle>& tris = out_.mesh.triangles;
    const std::size_t first = tris.size();
    if (face_uvs_) {
      if (texcoord.size() != 2 * n) {
        return protocol::invalidArgument(name_ + ": " + element + " " + std::to_string(i) + ": texcoord has " +
                                         std::to_string(texcoord.size()) + " values for " + std::to_string(n) +
                                         " corners (u and v per corner: " + std::to_string(2 * n) + ")");
      }
      for (double t : texcoord) {
        if (!std::isfinite(t) || std::fabs(t) > 1e30) {
          return protocol::invalidArgument(name_ + ": " + element + " " + std::to_string(i) +
                                           ": texture coordinate is not finite");
        }
      }
      if (face_uv_base_ + n > 0xfffffffeull) {
        return protocol::resourceExhausted(name_ + ": " + element + " " + std::to_string(i) +
                                           ": more than 4294967294 face texture coordinates");
      }
      tex.corner_uv.resize(first, {kNoUv, kNoUv, kNoUv});  // triangles from other elements have none
      const auto base = static_cast<std::uint32_t>(face_uv_base_);
      for (std::size_t k = 0; k < n; ++k) {
        face_uv_values_.push_back({static_cast<float>(texcoord[2 * k]), static_cast<float>(texcoord[2 * k + 1])});
      }
      for (std::size_t k = 2; k < n; ++k) {
        tex.corner_uv.push_back({base, base + static_cast<std::uint32_t>(k - 1), base + static_cast<std::uint32_t>(k)});
      }
      face_uv_base_ += n;
    }
    addPolygon(polygon.data(), n);
    std::size_t texture = 0;
    if (face_texnumber_) {
      if (texnumber < 0 || static_cast<std::uint64_t>(texnumber) >= first_face_.size()) {
        return protocol::invalidArgument(name_ + ": " + element + " " + std::to_string(i) + ": texnumber " +
                                         std::to_string(texnumber) + " out of range (" +
                                         (texture_files_ == 0
                                              ? std::string("the header names no TextureFile")
                                              : std::to_string(texture_files_) + " TextureFile comments") +
                                         ")");
      }
      texture = static_cast<std::size_t>(texnumber);
      tex.triangle_material.resize(first, kNoMaterial);
      tex.triangle_material.resize(tris.size(), static_cast<std::uint32_t>(texture));
    }
    first_face_[texture] = std::min(first_face_[texture], i);
    return Status::ok();
  }

  bool hasFaceUvs() const { return face_uv_base_ > 0; }
  bool hasTexnumbers() const { return !out_.texturing.triangle_material.empty(); }
  std::vector<std::array<float, 2>>& faceUvValues() { return face_uv_values_; }
  // The first face using texture k (UINT64_MAX: none).
  std::uint64_t firstFace(std::size_t k) const { return first_face_.at(k); }

  std::uint64_t vertexCount() const { return vertex_count_; }
  ParsedMesh& out() { return out_; }

 private:
  ParsedMesh& out_;
  const std::string& name_;
  std::uint64_t vertex_count_;
  std::size_t texture_files_;
  PositionSink positions_;
  bool want_normals_ = false;
  bool want_colors_ = false;
  bool want_uvs_ = false;
  bool face_uvs_ = false;
  bool face_texnumber_ = false;
  std::uint64_t face_uv_base_ = 0;
  std::vector<std::array<float, 2>> face_uv_values_;  // per-wedge UVs (texcoord), kept apart from vertex UVs
  std::vector<std::uint64_t> first_face_;             // per TextureFile (at least one): the first face using it
};

// Strip -> triangles. Triangle k of a run (k = 0, 1, ...) is (s[k], s[k+1], s[k+2]) for even k
// and (s[k+1], s[k], s[k+2]) for odd k, so every triangle keeps the strip's orientation.
class StripAssembler {
 public:
  explicit StripAssembler(std::vector<Triangle>& out) : out_(out) {}
  void restart() { run_ = 0; }
  void add(std::uint32_t v) {
    if (run_ >= 2) {
      if ((run_ & 1) == 0) out_.push_back({a_, b_, v});
      else out_.push_back({b_, a_, v});
    }
    a_ = b_;
    b_ = v;
    ++run_;
  }

 private:
  std::vector<Triangle>& out_;
  std::uint32_t a_ = 0, b_ = 0;
  std::uint64_t run_ = 0;
};

Status truncated(const std::string& name, const PlyElement& e, std::uint64_t i) {
  return protocol::invalidArgument(name + ": " + e.name + " " + std::to_string(i) +
                                   ": file truncated (header declares " + std::to_string(e.count) + " " + e.name +
                                   " elements)");
}

// ---- binary ----

class BinaryPlyReader {
 public:
  BinaryPlyReader(std::string_view bytes, const PlyHeader& header, const std::string& name, const ReadOptions& options,
                  MeshBuilder& builder)
      : begin_(bytes.data()), p_(bytes.data() + header.data_offset), end_(bytes.data() + bytes.size()),
        swap_((header.encoding == PlyEncoding::kBinaryBigEndian) == (std::endian::native == std::endian::little)),
        name_(name), options_(options), b_(builder) {}

  Status read(const PlyHeader& header) {
    for (const PlyElement& e : header.elements) {
      switch (e.kind) {
        case ElementKind::kVertex: PATINA_RETURN_IF_ERROR(readVertices(e)); break;
        case ElementKind::kFace: PATINA_RETURN_IF_ERROR(readFaces(e, false)); break;
        case ElementKind::kTristrips: PATINA_RETURN_IF_ERROR(readFaces(e, true)); break;
        case ElementKind::kOther: PATINA_RETURN_IF_ERROR(skipElement(e)); break;
      }
    }
    const char* rest = p_;
    while (rest < end_ && isSpace(*rest)) ++rest;
    if (rest != end_) {
      return protocol::invalidArgument(name_ + ": " + std::to_string(end_ - p_) +
                                       " bytes after the last element (the header counts do not match the data)");
    }
    return Status::ok();
  }

 private:
  void progress() {
    if (options_.consumed) options_.consumed(static_cast<std::size_t>(p_ - begin_));
  }

  // Size of a record without lists, or nullopt.
  static std::optional<std::size_t> fixedStride(const PlyElement& e) {
    std::size_t s = 0;
    for (const PlyProperty& p : e.properties) {
      if (p.is_list) return std::nullopt;
      s += typeSize(p.type);
    }
    return s;
  }

  static std::size_t minimumRecord(const PlyElement& e) {
    std::size_t s = 0;
    for (const PlyProperty& p : e.properties) s += p.is_list ? typeSize(p.count_type) : typeSize(p.type);
    return s;
  }

  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }

  Status readVertices(const PlyElement& e) {
    const auto stride = fixedStride(e);
    if (!stride) return protocol::unsupported(name_ + ": header: list properties in the vertex element");
    if (*stride == 0) return protocol::invalidArgument(name_ + ": header: empty vertex element");
    if (e.count > left() / *stride) return truncated(name_, e, left() / *stride);
    PATINA_RETURN_IF_ERROR(b_.beginVertices(e, options_, e.count));
    struct Slot {
      std::size_t offset;
      PlyType type;
      Role role;
    };
    std::vector<Slot> slots;
    std::size_t off = 0;
    for (const PlyProperty& p : e.properties) {
      if (p.role != Role::kSkip) slots.push_back({off, p.type, p.role});
      off += typeSize(p.type);
    }
    double xyz[3] = {0, 0, 0};
    float normal[3] = {0, 0, 0};
    Rgba8 color{0, 0, 0, 255};
    // Fast path for what scanners and our generator write: little-endian float positions and
    // normals, uchar colours; values are copied, not converted through double per property.
    float uv[2] = {0, 0};
    const bool native_layout = !swap_ && !b_.wantUvs() && std::all_of(slots.begin(), slots.end(), [](const Slot& s) {
      const bool is_color = s.role >= Role::kRed && s.role <= Role::kAlpha;
      return is_color ? s.type == PlyType::kUint8 : s.type == PlyType::kFloat32;
    });
    if (native_layout) {
      std::size_t off_xyz[3] = {0, 0, 0}, off_n[3] = {0, 0, 0}, off_c[4] = {0, 0, 0, 0};
      bool has_c[4] = {false, false, false, false};
      for (const Slot& s : slots) {
        const int r = static_cast<int>(s.role);
        if (s.role <= Role::kZ) off_xyz[r - static_cast<int>(Role::kX)] = s.offset;
        else if (s.role <= Role::kNz) off_n[r - static_cast<int>(Role::kNx)] = s.offset;
        else if (s.role <= Role::kAlpha) {
          off_c[r - static_cast<int>(Role::kRed)] = s.offset;
          has_c[r - static_cast<int>(Role::kRed)] = true;
        }
      }
      const bool normals = b_.wantNormals(), colors = b_.wantColors();
      for (std::uint64_t i = 0; i < e.count; ++i, p_ += *stride) {
        float f[3];
        for (int k = 0; k < 3; ++k) std::memcpy(&f[k], p_ + off_xyz[k], 4);
        xyz[0] = f[0];
        xyz[1] = f[1];
        xyz[2] = f[2];
        if (normals) {
          for (int k = 0; k < 3; ++k) std::memcpy(&normal[k], p_ + off_n[k], 4);
        }
        if (colors) {
          for (int k = 0; k < 4; ++k) {
            if (has_c[k]) color[k] = static_cast<std::uint8_t>(p_[off_c[k]]);
          }
        }
        PATINA_RETURN_IF_ERROR(b_.addVertex(i, xyz, normal, color));
        if ((i & 0x3ffff) == 0) progress();
      }
      return Status::ok();
    }
    for (std::uint64_t i = 0; i < e.count; ++i, p_ += *stride) {
      for (const Slot& s : slots) {
        const double v = loadDouble(p_ + s.offset, s.type, swap_);
        switch (s.role) {
          case Role::kX: xyz[0] = v; break;
          case Role::kY: xyz[1] = v; break;
          case Role::kZ: xyz[2] = v; break;
          case Role::kNx: normal[0] = static_cast<float>(v); break;
          case Role::kNy: normal[1] = static_cast<float>(v); break;
          case Role::kNz: normal[2] = static_cast<float>(v); break;
          case Role::kRed: color[0] = toColorByte(v, s.type); break;
          case Role::kGreen: color[1] = toColorByte(v, s.type); break;
          case Role::kBlue: color[2] = toColorByte(v, s.type); break;
          case Role::kAlpha: color[3] = toColorByte(v, s.type); break;
          case Role::kU: uv[0] = static_cast<float>(v); break;
          case Role::kV: uv[1] = static_cast<float>(v); break;
          default: break;
        }
      }
      PATINA_RETURN_IF_ERROR(b_.addVertex(i, xyz, normal, color, uv));
      if ((i & 0x3ffff) == 0) progress();
    }
    return Status::ok();
  }

  Status readFaces(const PlyElement& e, bool strips) {
    const std::size_t min_record = std::max<std::size_t>(1, minimumRecord(e));
    if (e.count > left() / min_record) return truncated(name_, e, left() / min_record);
    std::vector<Triangle>& tris = b_.out().mesh.triangles;
    if (!strips) tris.reserve(tris.size() + e.count);
    const std::uint64_t nv = b_.vertexCount();
    // Fast path: the common "list uchar int|uint vertex_indices" alone, little-endian data.
    if (!strips && !swap_ && e.properties.size() == 1 && e.properties[0].count_type == PlyType::kUint8 &&
        (e.properties[0].type == PlyType::kInt32 || e.properties[0].type == PlyType::kUint32)) {
      return readTriangleFacesFast(e, nv);
    }
    std::vector<std::uint32_t> polygon;
    std::vector<double> texcoord;
    if (!strips) b_.beginFaces(e, options_);
    StripAssembler strip(tris);
    for (std::uint64_t i = 0; i < e.count; ++i) {
      polygon.clear();
      texcoord.clear();
      std::int64_t texnumber = 0;
      for (const PlyProperty& prop : e.properties) {
        if (!prop.is_list) {
          if (left() < typeSize(prop.type)) return truncated(name_, e, i);
          if (prop.role == Role::kTexnumber && !strips) texnumber = loadInteger(p_, prop.type, swap_);
          p_ += typeSize(prop.type);
          continue;
        }
        const std::size_t cs = typeSize(prop.count_type);
        if (left() < cs) return truncated(name_, e, i);
        const std::int64_t n = loadInteger(p_, prop.count_type, swap_);
        p_ += cs;
        const std::size_t is = typeSize(prop.type);
        if (n < 0) {
          return protocol::invalidArgument(name_ + ": " + e.name + " " + std::to_string(i) + ": negative list length " +
                                           std::to_string(n));
        }
        if (static_cast<std::uint64_t>(n) > left() / is) return truncated(name_, e, i);
        if (prop.role == Role::kTexcoord && !strips) {
          for (std::int64_t k = 0; k < n; ++k, p_ += is) texcoord.push_back(loadDouble(p_, prop.type, swap_));
          continue;
        }
        if (prop.role != Role::kIndices) {
          p_ += static_cast<std::size_t>(n) * is;
          continue;
        }
        if (strips) {
          strip.restart();
          if (tris.capacity() < tris.size() + static_cast<std::size_t>(n)) {
            tris.reserve(std::max(tris.size() + static_cast<std::size_t>(n), tris.capacity() + tris.capacity() / 2));
          }
          for (std::int64_t k = 0; k < n; ++k, p_ += is) {
            const std::int64_t v = loadInteger(p_, prop.type, swap_);
            if (v == -1) {
              strip.restart();
              continue;
            }
            if (v < 0 || static_cast<std::uint64_t>(v) >= nv) return b_.badIndex(e.name, i, v);
            strip.add(static_cast<std::uint32_t>(v));
          }
        } else {
          if (n < 3) {
            return protocol::invalidArgument(name_ + ": " + e.name + " " + std::to_string(i) + ": " +
                                             std::to_string(n) + " vertices (a face needs at least 3)");
          }
          for (std::int64_t k = 0; k < n; ++k, p_ += is) {
            const std::int64_t v = loadInteger(p_, prop.type, swap_);
            if (v < 0 || static_cast<std::uint64_t>(v) >= nv) return b_.badIndex(e.name, i, v);
            polygon.push_back(static_cast<std::uint32_t>(v));
          }
        }
      }
      if (!strips && !polygon.empty()) PATINA_RETURN_IF_ERROR(b_.addFace(e.name, i, polygon, texcoord, texnumber));
      if ((i & 0x3ffff) == 0) progress();
    }
    return Status::ok();
  }

  Status readTriangleFacesFast(const PlyElement& e, std::uint64_t nv) {
    std::vector<Triangle>& tris = b_.out().mesh.triangles;
    const bool is_signed = e.properties[0].type == PlyType::kInt32;
    std::uint32_t polygon[256];
    for (std::uint64_t i = 0; i < e.count; ++i) {
      if (p_ >= end_) return truncated(name_, e, i);
      const std::size_t n = static_cast<std::uint8_t>(*p_);
      if (left() - 1 < n * 4) return truncated(name_, e, i);
      std::memcpy(polygon, p_ + 1, n * 4);
      p_ += 1 + n * 4;
      if (n < 3) {
        return protocol::invalidArgument(name_ + ": " + e.name + " " + std::to_string(i) + ": " + std::to_string(n) +
                                         " vertices (a face needs at least 3)");
      }
      for (std::size_t k = 0; k < n; ++k) {
        if (polygon[k] >= nv) {
          const std::int64_t v = is_signed ? static_cast<std::int64_t>(static_cast<std::int32_t>(polygon[k]))
                                           : static_cast<std::int64_t>(polygon[k]);
          return b_.badIndex(e.name, i, v);
        }
      }
      if (n == 3) tris.push_back({polygon[0], polygon[1], polygon[2]});
      else b_.addPolygon(polygon, n);
      if ((i & 0x3ffff) == 0) progress();
    }
    return Status::ok();
  }

  Status skipElement(const PlyElement& e) {
    if (const auto stride = fixedStride(e)) {
      if (*stride != 0 && e.count > left() / *stride) return truncated(name_, e, left() / *stride);
      p_ += static_cast<std::size_t>(e.count) * *stride;
      return Status::ok();
    }
    const std::size_t min_record = std::max<std::size_t>(1, minimumRecord(e));
    if (e.count > left() / min_record) return truncated(name_, e, left() / min_record);
    for (std::uint64_t i = 0; i < e.count; ++i) {
      for (const PlyProperty& prop : e.properties) {
        if (!prop.is_list) {
          if (left() < typeSize(prop.type)) return truncated(name_, e, i);
          p_ += typeSize(prop.type);
          continue;
        }
        const std::size_t cs = typeSize(prop.count_type);
        if (left() < cs) return truncated(name_, e, i);
        const std::int64_t n = loadInteger(p_, prop.count_type, swap_);
        p_ += cs;
        if (n < 0 || static_cast<std::uint64_t>(n) > left() / typeSize(prop.type)) return truncated(name_, e, i);
        p_ += static_cast<std::size_t>(n) * typeSize(prop.type);
      }
    }
    return Status::ok();
  }

  const char* begin_;
  const char* p_;
  const char* end_;
  bool swap_;
  const std::string& name_;
  const ReadOptions& options_;
  MeshBuilder& b_;
};

// ---- ASCII ----

class AsciiPlyReader {
 public:
  AsciiPlyReader(std::string_view bytes, const PlyHeader& header, const std::string& name, const ReadOptions& options,
                 MeshBuilder& builder)
      : begin_(bytes.data()), p_(bytes.data() + header.data_offset), end_(bytes.data() + bytes.size()), name_(name),
        options_(options), b_(builder) {}

  Status read(const PlyHeader& header) {
    for (const PlyElement& e : header.elements) {
      const std::size_t min_record = 2 * std::max<std::size_t>(1, e.properties.size());
      if (e.count > left() / min_record + 1) return truncated(name_, e, left() / min_record + 1);
      if (e.kind == ElementKind::kVertex) PATINA_RETURN_IF_ERROR(b_.beginVertices(e, options_, e.count));
      if (e.kind == ElementKind::kFace) b_.out().mesh.triangles.reserve(b_.out().mesh.triangles.size() + e.count);
      PATINA_RETURN_IF_ERROR(readElement(e));
    }
    skipSpace();
    if (p_ != end_) {
      return protocol::invalidArgument(name_ +
                                       ": data after the last element (the header counts do not match the data)");
    }
    return Status::ok();
  }

 private:
  std::size_t left() const { return static_cast<std::size_t>(end_ - p_); }
  void skipSpace() {
    while (p_ < end_ && isSpace(*p_)) ++p_;
  }

  // Next token as a number of type t; false at the end of the data.
  enum class Got { kOk, kEnd, kBad };
  Got number(PlyType t, double& value, std::string_view& token) {
    skipSpace();
    if (p_ == end_) return Got::kEnd;
    const char* start = p_;
    while (p_ < end_ && !isSpace(*p_)) ++p_;
    token = std::string_view(start, static_cast<std::size_t>(p_ - start));
    if (isFloatType(t)) {
      const char* e = parseDouble(start, p_, value);
      return e == p_ ? Got::kOk : Got::kBad;
    }
    std::int64_t iv = 0;
    const char* e = parseInteger(start, p_, iv);
    if (e != p_) return Got::kBad;
    value = static_cast<double>(iv);
    return Got::kOk;
  }

  Status badNumber(const PlyElement& e, std::uint64_t i, const PlyProperty& prop, std::string_view token) {
    return protocol::invalidArgument(name_ + ": " + e.name + " " + std::to_string(i) + ": bad number " +
                                     quoteToken(token) + " for property " + prop.name);
  }

  Status readElement(const PlyElement& e) {
    const std::uint64_t nv = b_.vertexCount();
    std::vector<Triangle>& tris = b_.out().mesh.triangles;
    StripAssembler strip(tris);
    std::vector<std::uint32_t> polygon;
    double xyz[3] = {0, 0, 0};
    float normal[3] = {0, 0, 0};
    Rgba8 color{0, 0, 0, 255};
    float uv[2] = {0, 0};
    std::string_view token;
    std::vector<double> texcoord;
    const bool face = e.kind == ElementKind::kFace;
    if (face) b_.beginFaces(e, options_);
    for (std::uint64_t i = 0; i < e.count; ++i) {
      polygon.clear();
      texcoord.clear();
      std::int64_t texnumber = 0;
      for (const PlyProperty& prop : e.properties) {
        double v = 0;
        Got g = number(prop.is_list ? prop.count_type : prop.type, v, token);
        if (g == Got::kEnd) return truncated(name_, e, i);
        if (g == Got::kBad) return badNumber(e, i, prop, token);
        if (!prop.is_list) {
          switch (prop.role) {
            case Role::kX: xyz[0] = v; break;
            case Role::kY: xyz[1] = v; break;
            case Role::kZ: xyz[2] = v; break;
            case Role::kNx: normal[0] = static_cast<float>(v); break;
            case Role::kNy: normal[1] = static_cast<float>(v); break;
            case Role::kNz: normal[2] = static_cast<float>(v); break;
            case Role::kRed: color[0] = toColorByte(v, prop.type); break;
            case Role::kGreen: color[1] = toColorByte(v, prop.type); break;
            case Role::kBlue: color[2] = toColorByte(v, prop.type); break;
            case Role::kAlpha: color[3] = toColorByte(v, prop.type); break;
            case Role::kU: uv[0] = static_cast<float>(v); break;
            case Role::kV: uv[1] = static_cast<float>(v); break;
            case Role::kTexnumber: texnumber = static_cast<std::int64_t>(v); break;
            default: break;
          }
          continue;
        }
        if (v < 0) {
          return protocol::invalidArgument(name_ + ": " + e.name + " " + std::to_string(i) + ": negative list length " +
                                           std::to_string(static_cast<std::int64_t>(v)));
        }
        const std::uint64_t n = static_cast<std::uint64_t>(v);
        if (n > left() / 2 + 1) return truncated(name_, e, i);
        const bool indices = prop.role == Role::kIndices;
        if (indices && !(e.kind == ElementKind::kTristrips) && n < 3) {
          return protocol::invalidArgument(name_ + ": " + e.name + " " + std::to_string(i) + ": " + std::to_string(n) +
                                           " vertices (a face needs at least 3)");
        }
        if (indices) strip.restart();
        for (std::uint64_t k = 0; k < n; ++k) {
          double iv = 0;
          g = number(prop.type, iv, token);
          if (g == Got::kEnd) return truncated(name_, e, i);
          if (g == Got::kBad) return badNumber(e, i, prop, token);
          if (prop.role == Role::kTexcoord) texcoord.push_back(iv);
          if (!indices) continue;
          const std::int64_t index = static_cast<std::int64_t>(iv);
          if (e.kind == ElementKind::kTristrips && index == -1) {
            strip.restart();
            continue;
          }
          if (index < 0 || static_cast<std::uint64_t>(index) >= nv) return b_.badIndex(e.name, i, index);
          if (e.kind == ElementKind::kTristrips) strip.add(static_cast<std::uint32_t>(index));
          else polygon.push_back(static_cast<std::uint32_t>(index));
        }
      }
      if (face && !polygon.empty()) PATINA_RETURN_IF_ERROR(b_.addFace(e.name, i, polygon, texcoord, texnumber));
      if (e.kind == ElementKind::kVertex) PATINA_RETURN_IF_ERROR(b_.addVertex(i, xyz, normal, color, uv));
      if ((i & 0x3ffff) == 0 && options_.consumed) options_.consumed(static_cast<std::size_t>(p_ - begin_));
    }
    return Status::ok();
  }

  const char* begin_;
  const char* p_;
  const char* end_;
  const std::string& name_;
  const ReadOptions& options_;
  MeshBuilder& b_;
};

}  // namespace

StatusOr<ParsedMesh> readPly(std::string_view bytes, const std::string& name, const ReadOptions& options) {
  PATINA_ASSIGN_OR_RETURN(PlyHeader header, parseHeader(bytes, name));
  std::uint64_t vertex_count = 0;
  for (const PlyElement& e : header.elements) {
    if (e.kind == ElementKind::kVertex) vertex_count = e.count;
  }
  if (vertex_count > 0xffffffffull) {
    return protocol::resourceExhausted(name + ": header declares " + std::to_string(vertex_count) +
                                       " vertices (at most 4294967295)");
  }
  ParsedMesh out;
  MeshBuilder builder(out, name, vertex_count, header.texture_files.size());
  if (header.encoding == PlyEncoding::kAscii) {
    out.format = "ply-ascii";
    AsciiPlyReader reader(bytes, header, name, options, builder);
    PATINA_RETURN_IF_ERROR(reader.read(header));
  } else {
    out.format =
        header.encoding == PlyEncoding::kBinaryLittleEndian ? "ply-binary-little-endian" : "ply-binary-big-endian";
    BinaryPlyReader reader(bytes, header, name, options, builder);
    PATINA_RETURN_IF_ERROR(reader.read(header));
  }
  // Texture coordinates: per face corner (`texcoord`, MeshLab's wedge UVs) when the faces have
  // them, else per vertex (every corner uses its vertex's). Texture k is the k-th TextureFile
  // comment (ingest resolves it beside the PLY; without one, the only image there); a face
  // uses texture `texnumber`, or texture 0 without one.
  ScanTexturing& tex = out.texturing;
  const std::size_t nt = out.mesh.triangles.size();
  if (builder.hasFaceUvs()) {
    tex.uvs = std::move(builder.faceUvValues());
    tex.corner_uv.resize(nt, {kNoUv, kNoUv, kNoUv});
  } else if (!tex.uvs.empty() && tex.uvs.size() == out.mesh.positions.size()) {
    tex.corner_uv.assign(out.mesh.triangles.begin(), out.mesh.triangles.end());
  } else {
    tex = {};
    return out;
  }
  if (!header.texture_files.empty()) {
    const bool by_face = builder.hasTexnumbers();
    if (by_face) tex.triangle_material.resize(nt, kNoMaterial);
    else tex.triangle_material.assign(nt, 0);
    for (std::size_t k = 0; k < header.texture_files.size(); ++k) {
      const auto& file = header.texture_files[k];
      // without texnumber every face uses texture 0; a texture no face uses is not read
      const std::uint64_t first = by_face ? builder.firstFace(k) : (k == 0 && nt > 0 ? 0 : UINT64_MAX);
      ScanMaterial material{"", first == UINT64_MAX ? "" : file.name,
                            name + ": header line " + std::to_string(file.line)};
      if (header.texture_files.size() > 1 || by_face) {
        material.defined_at +=
            " (TextureFile " + std::to_string(k) +
            (first == UINT64_MAX ? ", used by no face)" : ", first used by face " + std::to_string(first) + ")");
      }
      tex.materials.push_back(std::move(material));
    }
  }
  return out;
}

}  // namespace patina::bake
