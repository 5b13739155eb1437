// A focused streaming OBJ reader: a cheap counting pass (memchr over lines) sizes the vectors
// exactly, then one parsing pass with std::from_chars. No per-line strings or streams.
#include "ingest/obj_reader.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace patina::bake {
namespace {

using protocol::Status;
using protocol::StatusOr;

constexpr std::uint32_t kNoNormal = std::numeric_limits<std::uint32_t>::max();
// More materials (or mtllib files) than this in one OBJ is no scan: refused, bounding memory.
constexpr std::size_t kMaxMaterials = 4096;

const char* findEol(const char* p, const char* end) {
  const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
  return nl ? static_cast<const char*>(nl) : end;
}

const char* skipBlanks(const char* p, const char* eol) {
  while (p < eol && isBlank(*p)) ++p;
  return p;
}

bool isKeyword(const char* p, const char* eol, std::string_view kw) {
  const std::size_t n = kw.size();
  return static_cast<std::size_t>(eol - p) >= n && std::memcmp(p, kw.data(), n) == 0 &&
         (static_cast<std::size_t>(eol - p) == n || isBlank(p[n]));
}

struct Counts {
  std::uint64_t vertices = 0;
  std::uint64_t faces = 0;
};

Counts countStatements(std::string_view bytes, const ReadOptions& options) {
  Counts c;
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  const char* last_report = p;
  while (p < end) {
    const char* eol = findEol(p, end);
    if (options.consumed && eol - last_report > (8 << 20)) {
      last_report = eol;
      options.consumed(static_cast<std::size_t>(eol - bytes.data()));
    }
    if (eol - p >= 2 && isBlank(p[1])) {
      if (p[0] == 'v') ++c.vertices;
      else if (p[0] == 'f') ++c.faces;
    }
    p = eol + 1;
  }
  return c;
}

class ObjParser {
 public:
  ObjParser(std::string_view bytes, const std::string& name, const ReadOptions& options)
      : bytes_(bytes), name_(name), options_(options), positions_(out_) {}

  StatusOr<ParsedMesh> run() {
    out_.format = "obj";
    const Counts counts = countStatements(bytes_, options_);
    // Every statement has at least two bytes, so these are bounded by the input size.
    out_.mesh.positions.reserve(counts.vertices);
    out_.mesh.triangles.reserve(counts.faces);
    if (options_.keep_colors) colors_.reserve(counts.vertices);
    const char* p = bytes_.data();
    const char* end = p + bytes_.size();
    const char* last_report = p;
    while (p < end) {
      const char* eol = findEol(p, end);
      ++line_;
      PATINA_RETURN_IF_ERROR(statement(p, eol));
      p = eol + 1;
      if (options_.consumed && p - last_report > (8 << 20)) {
        last_report = p;
        options_.consumed(static_cast<std::size_t>(std::min(p, end) - bytes_.data()));
      }
    }
    finish();
    return std::move(out_);
  }

 private:
  Status fail(const std::string& why) const {
    return protocol::invalidArgument(name_ + ": line " + std::to_string(line_) + ": " + why);
  }

  Status statement(const char* p, const char* eol) {
    if (eol > p && eol[-1] == '\r') --eol;
    p = skipBlanks(p, eol);
    if (p == eol || *p == '#') return Status::ok();
    if (isKeyword(p, eol, "v")) return vertex(p + 1, eol);
    if (isKeyword(p, eol, "f")) return face(p + 1, eol);
    if (isKeyword(p, eol, "vn")) return normal(p + 2, eol);
    if (isKeyword(p, eol, "vt")) return texcoord(p + 2, eol);
    if (isKeyword(p, eol, "usemtl")) return useMaterial(p + 6, eol);
    if (isKeyword(p, eol, "mtllib")) return materialLibrary(p + 6, eol);
    return Status::ok();  // g, o, s, l, p, free-form statements: not geometry we keep
  }

  Status texcoord(const char* p, const char* eol) {
    ++texcoord_count_;
    if (!options_.keep_texturing) return Status::ok();
    double v[3] = {0, 0, 0};
    std::string_view bad;
    const int n = numbers(p, eol, v, 3, bad);
    if (n < 0) return fail("bad number " + quoteToken(bad));
    if (n < 1) return fail("texture coordinate without values");
    if (!std::isfinite(v[0]) || !std::isfinite(v[1])) return fail("texture coordinate is not finite");
    out_.texturing.uvs.push_back({static_cast<float>(v[0]), static_cast<float>(v[1])});
    return Status::ok();
  }

  // `usemtl name`: the faces after it use that material (looked up in the mtllib files by ingest).
  Status useMaterial(const char* p, const char* eol) {
    if (!options_.keep_texturing) return Status::ok();
    p = skipBlanks(p, eol);
    const char* e = eol;
    while (e > p && isBlank(e[-1])) --e;
    const std::string name(p, static_cast<std::size_t>(e - p));
    std::vector<ScanMaterial>& materials = out_.texturing.materials;
    for (std::size_t i = 0; i < materials.size(); ++i) {
      if (materials[i].name == name) {
        material_ = static_cast<std::uint32_t>(i);
        return Status::ok();
      }
    }
    if (materials.size() >= kMaxMaterials) {
      return fail("more than " + std::to_string(kMaxMaterials) + " materials");
    }
    material_ = static_cast<std::uint32_t>(materials.size());
    materials.push_back({name, "", ""});
    return Status::ok();
  }

  Status materialLibrary(const char* p, const char* eol) {
    if (!options_.keep_texturing) return Status::ok();
    while (true) {
      p = skipBlanks(p, eol);
      if (p == eol) return Status::ok();
      const char* e = p;
      while (e < eol && !isBlank(*e)) ++e;
      if (out_.texturing.material_libraries.size() >= kMaxMaterials) {
        return fail("more than " + std::to_string(kMaxMaterials) + " material libraries");
      }
      out_.texturing.material_libraries.emplace_back(std::string(p, static_cast<std::size_t>(e - p)),
                                                     "line " + std::to_string(line_));
      p = e;
    }
  }

  // Reads up to `max` numbers; returns how many, or -1 on a malformed token.
  int numbers(const char* p, const char* eol, double* out, int max, std::string_view& bad) {
    int n = 0;
    while (true) {
      p = skipBlanks(p, eol);
      if (p == eol) return n;
      if (*p == '#') return n;
      if (n == max) return n;  // extra values are ignored (e.g. a vertex weight after colours)
      const char* e = parseDouble(p, eol, out[n]);
      if (e == nullptr || (e < eol && !isBlank(*e))) {
        const char* t = p;
        while (t < eol && !isBlank(*t)) ++t;
        bad = std::string_view(p, static_cast<std::size_t>(t - p));
        return -1;
      }
      ++n;
      p = e;
    }
  }

  Status vertex(const char* p, const char* eol) {
    double v[7];
    std::string_view bad;
    const int n = numbers(p, eol, v, 7, bad);
    if (n < 0) return fail("bad number " + quoteToken(bad));
    if (n < 3) return fail("vertex with " + std::to_string(n) + " coordinates (needs 3)");
    const std::uint64_t index = out_.mesh.positions.size();
    if (index == 0xffffffffull) return protocol::resourceExhausted(name_ + ": more than 4294967295 vertices");
    if (const char* axis = positions_.add(v[0], v[1], v[2])) {
      return fail("coordinate " + std::string(axis) + " is " + describeNonFinite(v[axis[0] - 'x']));
    }
    if (n == 6) {
      if (options_.keep_colors && colors_.size() == index) {
        colors_.push_back({unitToByte(v[3]), unitToByte(v[4]), unitToByte(v[5]), 255});
      }
    } else {
      all_vertices_colored_ = false;
    }
    return Status::ok();
  }

  Status normal(const char* p, const char* eol) {
    ++normal_count_;
    if (!options_.keep_normals) return Status::ok();
    double v[3];
    std::string_view bad;
    const int n = numbers(p, eol, v, 3, bad);
    if (n < 0) return fail("bad number " + quoteToken(bad));
    if (n < 3) return fail("normal with " + std::to_string(n) + " coordinates (needs 3)");
    file_normals_.push_back({static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])});
    return Status::ok();
  }

  // Resolves a 1-based or negative OBJ reference to a 0-based index among `count` so far.
  Status resolve(std::int64_t ref, std::uint64_t count, const char* what, std::uint32_t& index) const {
    if (ref == 0) return fail(std::string(what) + " index 0 (OBJ indices start at 1)");
    const std::int64_t resolved = ref > 0 ? ref - 1 : static_cast<std::int64_t>(count) + ref;
    if (resolved < 0 || static_cast<std::uint64_t>(resolved) >= count) {
      const std::string noun = std::string(what) == "vertex" ? (count == 1 ? "vertex" : "vertices")
                                                             : std::string(what) + (count == 1 ? "" : "s");
      return fail(std::string(what) + " index " + std::to_string(ref) + " out of range (" + std::to_string(count) +
                  " " + noun + " so far)");
    }
    index = static_cast<std::uint32_t>(resolved);
    return Status::ok();
  }

  Status face(const char* p, const char* eol) {
    corners_.clear();
    corner_uvs_.clear();
    bool every_corner_has_normal = true;
    const std::uint64_t nv = out_.mesh.positions.size();
    while (true) {
      p = skipBlanks(p, eol);
      if (p == eol || *p == '#') break;
      const char* corner = p;
      std::int64_t refs[3] = {0, 0, 0};
      bool present[3] = {false, false, false};
      for (int part = 0; part < 3; ++part) {
        if (part > 0) {
          if (p == eol || *p != '/') break;
          ++p;
          if (p < eol && (*p == '/' || isBlank(*p))) continue;  // empty vt in v//vn
          if (p == eol) break;
        }
        const char* e = parseInteger(p, eol, refs[part]);
        if (e == nullptr) {
          const char* t = p;
          while (t < eol && !isBlank(*t)) ++t;
          return fail("bad face corner " + quoteToken(std::string_view(corner, static_cast<std::size_t>(t - corner))));
        }
        present[part] = true;
        p = e;
      }
      if (p < eol && !isBlank(*p)) {
        const char* t = p;
        while (t < eol && !isBlank(*t)) ++t;
        return fail("bad face corner " + quoteToken(std::string_view(corner, static_cast<std::size_t>(t - corner))));
      }
      if (!present[0]) return fail("face corner without a vertex index");
      std::uint32_t v = 0;
      PATINA_RETURN_IF_ERROR(resolve(refs[0], nv, "vertex", v));
      std::uint32_t uv = kNoUv;
      if (present[1]) PATINA_RETURN_IF_ERROR(resolve(refs[1], texcoord_count_, "texture coordinate", uv));
      if (!options_.keep_texturing) uv = kNoUv;
      if (present[2]) {
        std::uint32_t n = 0;
        PATINA_RETURN_IF_ERROR(resolve(refs[2], normal_count_, "normal", n));
        if (options_.keep_normals && all_corners_have_normals_) {
          if (vertex_normal_.size() < nv)
            vertex_normal_.resize(out_.mesh.positions.capacity() > nv ? out_.mesh.positions.capacity() : nv, kNoNormal);
          if (vertex_normal_[v] == kNoNormal) vertex_normal_[v] = n;
        }
      } else {
        every_corner_has_normal = false;
      }
      corners_.push_back(v);
      corner_uvs_.push_back(uv);
    }
    if (corners_.size() < 3) {
      return fail("face with " + std::to_string(corners_.size()) + " vertices (a face needs at least 3)");
    }
    if (!every_corner_has_normal) {
      all_corners_have_normals_ = false;
      vertex_normal_ = {};
    }
    std::vector<Triangle>& tris = out_.mesh.triangles;
    for (std::size_t k = 2; k < corners_.size(); ++k) tris.push_back({corners_[0], corners_[k - 1], corners_[k]});
    if (options_.keep_texturing) {
      ScanTexturing& tex = out_.texturing;
      const std::size_t before = tris.size() - (corners_.size() - 2);  // triangles before this face
      const bool any_uv = std::any_of(corner_uvs_.begin(), corner_uvs_.end(), [](auto u) { return u != kNoUv; });
      if (any_uv || !tex.corner_uv.empty()) {
        tex.corner_uv.resize(before, {kNoUv, kNoUv, kNoUv});
        for (std::size_t k = 2; k < corners_.size(); ++k)
          tex.corner_uv.push_back({corner_uvs_[0], corner_uvs_[k - 1], corner_uvs_[k]});
      }
      if (material_ != kNoMaterial || !tex.triangle_material.empty()) {
        tex.triangle_material.resize(before, kNoMaterial);
        tex.triangle_material.resize(tris.size(), material_);
      }
    }
    return Status::ok();
  }

  void finish() {
    Mesh& m = out_.mesh;
    ScanTexturing& tex = out_.texturing;
    if (!tex.corner_uv.empty()) tex.corner_uv.resize(m.triangles.size(), {kNoUv, kNoUv, kNoUv});
    if (!tex.triangle_material.empty()) tex.triangle_material.resize(m.triangles.size(), kNoMaterial);
    if (options_.keep_colors && all_vertices_colored_ && colors_.size() == m.positions.size() && !colors_.empty()) {
      m.colors = std::move(colors_);
    }
    if (options_.keep_normals && all_corners_have_normals_ && !m.triangles.empty() && !vertex_normal_.empty()) {
      m.normals.assign(m.positions.size(), Vec3f{0, 0, 0});
      for (std::size_t i = 0; i < m.positions.size() && i < vertex_normal_.size(); ++i) {
        if (vertex_normal_[i] != kNoNormal) m.normals[i] = file_normals_[vertex_normal_[i]];
      }
    }
  }

  std::string_view bytes_;
  const std::string& name_;
  const ReadOptions& options_;
  ParsedMesh out_;
  PositionSink positions_;
  std::uint64_t line_ = 0;
  std::uint64_t texcoord_count_ = 0;
  std::uint64_t normal_count_ = 0;
  std::vector<Vec3f> file_normals_;
  std::vector<std::uint32_t> vertex_normal_;  // per vertex: the first `vn` a corner gave it
  std::vector<Rgba8> colors_;
  bool all_vertices_colored_ = true;
  bool all_corners_have_normals_ = true;
  std::vector<std::uint32_t> corners_;
  std::vector<std::uint32_t> corner_uvs_;
  std::uint32_t material_ = kNoMaterial;  // the last usemtl
};

}  // namespace

StatusOr<ParsedMesh> readObj(std::string_view bytes, const std::string& name, const ReadOptions& options) {
  ObjParser parser(bytes, name, options);
  return parser.run();
}

StatusOr<std::vector<MtlMaterial>> readMtl(std::string_view bytes, const std::string& name) {
  std::vector<MtlMaterial> out;
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  std::uint64_t line = 0;
  while (p < end) {
    const char* eol = findEol(p, end);
    ++line;
    const char* e = eol;
    if (e > p && e[-1] == '\r') --e;
    while (e > p && isBlank(e[-1])) --e;
    const char* s = skipBlanks(p, e);
    p = eol + 1;
    if (s == e || *s == '#') continue;
    for (const char* q = s; q < e; ++q) {
      if (*q == 0)
        return protocol::invalidArgument(name + ": line " + std::to_string(line) + ": NUL byte (not an MTL file)");
    }
    if (isKeyword(s, e, "newmtl")) {
      if (out.size() >= kMaxMaterials) {
        return protocol::invalidArgument(name + ": line " + std::to_string(line) + ": more than " +
                                         std::to_string(kMaxMaterials) + " materials");
      }
      const char* n = skipBlanks(s + 6, e);
      out.push_back({std::string(n, static_cast<std::size_t>(e - n)), "", line});
    } else if (isKeyword(s, e, "Kd")) {
      const std::string where = name + ": line " + std::to_string(line) + ": Kd";
      if (out.empty()) return protocol::invalidArgument(where + " before any newmtl");
      const char* q = skipBlanks(s + 2, e);
      bool xyz = false;
      if (isKeyword(q, e, "spectral")) {
        return protocol::unsupported(where + " spectral: reflectance curve files are not read (give Kd r g b)");
      }
      if (isKeyword(q, e, "xyz")) {
        xyz = true;
        q = skipBlanks(q + 3, e);
      }
      double v[3] = {0, 0, 0};
      int n = 0;
      while (q < e) {
        const char* t = q;
        while (t < e && !isBlank(*t)) ++t;
        if (n == 3) return protocol::invalidArgument(where + ": more than three values");
        const char* got = parseDouble(q, t, v[n]);
        if (got != t)
          return protocol::invalidArgument(where + ": bad number " + quoteToken(std::string_view(q, t - q)));
        if (!std::isfinite(v[n]) || v[n] < 0) {
          return protocol::invalidArgument(where + ": " + quoteToken(std::string_view(q, t - q)) +
                                           " is not a finite number >= 0");
        }
        ++n;
        q = skipBlanks(t, e);
      }
      if (n == 0) return protocol::invalidArgument(where + " without a value");
      if (n == 1) v[1] = v[2] = v[0];  // the spec: g and b default to r
      if (n == 2) return protocol::invalidArgument(where + ": two values (give one, or three)");
      if (xyz) {
        // CIE XYZ (D65) to linear sRGB; a colour outside sRGB is clamped to it.
        const double x = v[0], y = v[1], z = v[2];
        v[0] = std::max(0.0, 3.2404542 * x - 1.5371385 * y - 0.4985314 * z);
        v[1] = std::max(0.0, -0.9692660 * x + 1.8760108 * y + 0.0415560 * z);
        v[2] = std::max(0.0, 0.0556434 * x - 0.2040259 * y + 1.0572252 * z);
      }
      MtlMaterial& m = out.back();
      m.kd = {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
      m.has_kd = true;
      m.kd_line = line;
    } else if (isKeyword(s, e, "map_Kd")) {
      if (out.empty()) {
        return protocol::invalidArgument(name + ": line " + std::to_string(line) + ": map_Kd before any newmtl");
      }
      // Options (-s 1 1 1, -clamp on, ...) come first; the file name is the last token.
      const char* t = e;
      while (t > s && !isBlank(t[-1])) --t;
      if (t <= s + 6)
        return protocol::invalidArgument(name + ": line " + std::to_string(line) + ": map_Kd without a file");
      out.back().map_kd = std::string(t, static_cast<std::size_t>(e - t));
      out.back().map_kd_line = line;
    }
  }
  return out;
}

bool looksLikeObj(std::string_view bytes) {
  const char* p = bytes.data();
  const char* end = p + std::min<std::size_t>(bytes.size(), 1 << 16);
  for (const char* q = p; q < end; ++q) {
    const unsigned char c = static_cast<unsigned char>(*q);
    if (c == 0 || (c < 0x20 && !isSpace(*q))) return false;  // binary bytes: not a text format
  }
  while (p < end) {
    const char* eol = findEol(p, end);
    const char* s = skipBlanks(p, eol);
    if (s < eol && *s != '#' && *s != '\r') {
      for (std::string_view kw : {"v", "vt", "vn", "vp", "f", "g", "o", "s", "mtllib", "usemtl", "l", "p"}) {
        if (isKeyword(s, eol, kw)) return true;
      }
      return false;
    }
    p = eol + 1;
  }
  return false;
}

}  // namespace patina::bake
