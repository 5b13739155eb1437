// What the format readers (ply_reader, obj_reader, stl_reader) hand to ingest, and the small
// helpers they share. Header-only on purpose: the fuzz targets compile the readers directly
// with no other Patina library than protocol's Status.
#pragma once

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "mesh/mesh.h"
#include "patina/protocol/status.h"

namespace patina::bake {

// The scan's texturing as a reader found it: a side channel next to the Mesh (which stays
// position-indexed), read by ingest to turn a texture into per-vertex colour
// (color/scan_color.h) and then dropped. Texture coordinates follow OBJ's convention (v = 0 at
// the bottom row of the image); glTF readers flip v. Texture names are as the file wrote them,
// resolved by ingest inside the upload folder, never by a reader.
struct ScanMaterial {
  std::string name;        // OBJ usemtl / glTF material name ("" when the file names none)
  std::string texture;     // map_Kd / TextureFile / baseColorTexture image; "" = no texture
  std::string defined_at;  // where `texture` was named, for messages ("spot.mtl line 4")
  // The material's diffuse factor (MTL `Kd`, glTF `baseColorFactor`), linear RGB: it multiplies
  // the texture, or is the material's flat colour when it has no texture. Without one the texture
  // is taken as it is and an untextured material gives no colour.
  std::array<float, 3> factor{1.0f, 1.0f, 1.0f};
  bool has_factor = false;
  // The encoded image when the file embeds it (glTF bufferView or data: URI); `texture` is then
  // a label for the report ("images[0] (embedded image/png)"), not a file name.
  std::string embedded_image{};
};

inline constexpr std::uint32_t kNoUv = 0xffffffffu;
inline constexpr std::uint32_t kNoMaterial = 0xffffffffu;

struct ScanTexturing {
  std::vector<std::array<float, 2>> uvs;                // the file's texture coordinates
  std::vector<std::array<std::uint32_t, 3>> corner_uv;  // per triangle, per corner: index in uvs or kNoUv
  std::vector<std::uint32_t> triangle_material;         // per triangle: index in materials or kNoMaterial
  std::vector<ScanMaterial> materials;
  // OBJ `mtllib` names in file order, with the line naming them ("line 3"): ingest reads them.
  std::vector<std::pair<std::string, std::string>> material_libraries;

  bool hasUvs() const { return !corner_uv.empty(); }
};

// Reader output. Positions are relative to mesh.origin, a provisional origin picked from the
// first vertex; ingest moves it to the final one (ingest.h). The bounding box is exact, in
// double world units, over every vertex of the file.
struct ParsedMesh {
  Mesh mesh;
  Vec3d bbox_min{0, 0, 0};
  Vec3d bbox_max{0, 0, 0};
  std::string format;       // "ply-ascii", "obj", "stl-binary", ...
  bool is_soup = false;     // every triangle has its own three vertices (STL)
  ScanTexturing texturing;  // empty unless the file has texture coordinates or materials
};

struct ReadOptions {
  bool keep_normals = true;
  bool keep_colors = true;
  bool keep_texturing = true;  // texture coordinates and materials (ParsedMesh::texturing)
  // Called now and then with the number of leading input bytes the reader will not read again,
  // so a memory-mapped caller can drop those pages (peak memory stays near the mesh size).
  std::function<void(std::size_t)> consumed;
  // The scan's other files a reader needs for its geometry (glTF buffers with a `uri`): returns
  // the bytes of `uri` (untrusted, as the file wrote it, percent-decoded), resolved by ingest
  // inside the upload; `where` names the reference for messages. Unset: such files are refused.
  std::function<protocol::StatusOr<std::string>(const std::string& uri, const std::string& where)> read_file;
};

// Coordinates beyond this are refused: no scan is a million kilometres (in mm) across, and
// the bound keeps every relative float position and origin move finite.
inline constexpr double kMaxCoordinate = 1e12;

// Collects vertices: checks they are finite, keeps the exact bounding box in double and stores
// float positions relative to the provisional origin (0, or the first vertex rounded to whole
// units when that vertex is far from 0).
class PositionSink {
 public:
  explicit PositionSink(ParsedMesh& out) : out_(out) {}

  // Returns the name of the first bad coordinate ("x", "y" or "z": not finite, or beyond
  // kMaxCoordinate), or nullptr.
  const char* add(double x, double y, double z) {
    if (!(std::fabs(x) <= kMaxCoordinate)) return "x";
    if (!(std::fabs(y) <= kMaxCoordinate)) return "y";
    if (!(std::fabs(z) <= kMaxCoordinate)) return "z";
    Mesh& m = out_.mesh;
    if (m.positions.empty()) {
      const double far = std::max({std::fabs(x), std::fabs(y), std::fabs(z)});
      m.origin = far > kFarFromZero ? Vec3d{std::round(x), std::round(y), std::round(z)} : Vec3d{0, 0, 0};
      out_.bbox_min = out_.bbox_max = {x, y, z};
    } else {
      out_.bbox_min = {std::min(out_.bbox_min[0], x), std::min(out_.bbox_min[1], y), std::min(out_.bbox_min[2], z)};
      out_.bbox_max = {std::max(out_.bbox_max[0], x), std::max(out_.bbox_max[1], y), std::max(out_.bbox_max[2], z)};
    }
    m.positions.push_back({static_cast<float>(x - m.origin[0]), static_cast<float>(y - m.origin[1]),
                           static_cast<float>(z - m.origin[2])});
    return nullptr;
  }

 private:
  // Beyond this, float positions would lose more than ~1e-4 relative detail: work offset.
  static constexpr double kFarFromZero = 1024.0;
  ParsedMesh& out_;
};

// What is wrong with a coordinate PositionSink refused, for messages.
inline const char* describeNonFinite(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return "infinite";
  return "out of range (more than 1e12 from 0)";
}

// Parses a decimal number at [p, end) (an optional leading '+' is accepted, as C's strtod
// does). Returns the end of the number, or nullptr when there is none.
inline const char* parseDouble(const char* p, const char* end, double& value) {
  if (p < end && *p == '+') ++p;
  auto [ptr, ec] = std::from_chars(p, end, value);
  if (ec == std::errc::result_out_of_range) {
    // from_chars leaves value untouched on overflow; an overflowing literal is infinite.
    value = (p < end && *p == '-') ? -HUGE_VAL : HUGE_VAL;
    return ptr;
  }
  if (ec != std::errc()) return nullptr;
  return ptr;
}

template <typename Int>
inline const char* parseInteger(const char* p, const char* end, Int& value) {
  if (p < end && *p == '+') ++p;
  auto [ptr, ec] = std::from_chars(p, end, value);
  if (ec != std::errc()) return nullptr;
  return ptr;
}

inline bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
inline bool isSpace(char c) { return isBlank(c) || c == '\n'; }

// Quotes a short piece of untrusted text for a message: printable ASCII, at most 32 characters.
inline std::string quoteToken(std::string_view token) {
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < 32; ++i) {
    const unsigned char c = static_cast<unsigned char>(token[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (token.size() > 32) out += "...";
  return out + "'";
}

// Colour channel from a float in [0, 1] (OBJ and float PLY colours), clamped.
inline std::uint8_t unitToByte(double v) {
  if (!(v > 0.0)) return 0;
  if (v >= 1.0) return 255;
  return static_cast<std::uint8_t>(std::lround(v * 255.0));
}

}  // namespace patina::bake
