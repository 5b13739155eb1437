// Ingest: sniff the format from the bytes, run its reader over a memory map (pages behind the
// reader are dropped as it goes, so peak memory is the mesh plus a small window), then repair
// and measure: weld, drop degenerate faces, count unreferenced vertices and edge classes, and
// move the origin to the bounding-box centre.
#include "ingest/ingest.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "color/scan_color.h"
#include "ingest/gltf_reader.h"
#include "ingest/obj_reader.h"
#include "ingest/ply_reader.h"
#include "ingest/repairs.h"
#include "ingest/stl_reader.h"
#include "mesh/mesh_edges.h"

namespace patina::bake {
namespace {

using protocol::Status;
using protocol::StatusOr;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A read-only private mapping of a whole file. release(n) drops the pages of the first n bytes
// from this process (they stay in the page cache), keeping the resident set small while a
// reader streams through a file larger than the mesh it produces.
class MappedFile {
 public:
  MappedFile() = default;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  ~MappedFile() {
    if (data_ != nullptr) munmap(data_, size_);
    if (fd_ >= 0) close(fd_);
  }

  Status open(const std::filesystem::path& file, const std::string& name) {
    fd_ = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) {
      if (errno == ENOENT) return protocol::notFound(name + ": no such file");
      return protocol::ioError(name + ": cannot open: " + std::strerror(errno));
    }
    struct stat st {};
    if (fstat(fd_, &st) != 0) return protocol::ioError(name + ": cannot stat: " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) return protocol::ioError(name + ": not a regular file");
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_ == 0) return Status::ok();
    void* p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p == MAP_FAILED) return protocol::ioError(name + ": cannot map: " + std::strerror(errno));
    data_ = static_cast<char*>(p);
    madvise(data_, size_, MADV_SEQUENTIAL);
    return Status::ok();
  }

  std::string_view bytes() const { return {data_, size_}; }

  void release(std::size_t upto) {
    static const std::size_t kPage = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
    upto = std::min(upto, size_) / kPage * kPage;
    if (upto < released_) released_ = 0;  // a new pass over the file faulted the pages back in
    if (data_ == nullptr || upto <= released_ + (std::size_t{4} << 20)) return;
    madvise(data_ + released_, upto - released_, MADV_DONTNEED);
    released_ = upto;
  }

 private:
  int fd_ = -1;
  char* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t released_ = 0;
};

bool endsWithStl(const std::string& name) {
  if (name.size() < 4) return false;
  std::string ext = name.substr(name.size() - 4);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext == ".stl";
}

StatusOr<ParsedMesh> readAny(std::string_view bytes, const std::string& name, const ReadOptions& options) {
  if (bytes.empty()) return protocol::invalidArgument(name + ": empty file");
  // A UTF-8 byte-order mark (Windows editors put one before OBJ and ASCII files) is not content.
  if (bytes.substr(0, 3) == "\xEF\xBB\xBF") bytes.remove_prefix(3);
  if (bytes.substr(0, 4) == "ply\n" || bytes.substr(0, 5) == "ply\r\n") return readPly(bytes, name, options);
  if (looksLikeBinaryStl(bytes, false)) return readBinaryStl(bytes, name, options);
  if (looksLikeAsciiStl(bytes)) return readAsciiStl(bytes, name, options);
  if (looksLikeObj(bytes)) return readObj(bytes, name, options);
  if (looksLikeGlb(bytes) || looksLikeGltfJson(bytes)) return readGltf(bytes, name, options);
  if (looksLikeBinaryStl(bytes, endsWithStl(name))) return readBinaryStl(bytes, name, options);
  return protocol::unsupported(name + ": unknown format (not PLY, OBJ, STL or glTF)");
}

struct PositionKey {
  std::uint32_t x, y, z;
  bool operator==(const PositionKey&) const = default;
};

PositionKey keyOf(const Vec3f& p) {
  auto bits = [](float f) {
    if (f == 0.0f) f = 0.0f;  // -0 and +0 are the same place
    std::uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
  };
  return {bits(p[0]), bits(p[1]), bits(p[2])};
}

std::uint64_t hashKey(const PositionKey& k) {
  std::uint64_t h = (static_cast<std::uint64_t>(k.x) * 0x9E3779B185EBCA87ull) ^
                    (static_cast<std::uint64_t>(k.y) * 0xC2B2AE3D27D4EB4Full) ^
                    (static_cast<std::uint64_t>(k.z) * 0x165667B19E3779F9ull);
  h ^= h >> 29;
  return h * 0xBF58476D1CE4E5B9ull;
}

// Merges vertices at bit-identical positions into the first one (attributes of the first
// are kept). Returns how many vertices were merged away.
std::uint64_t weldExact(Mesh& mesh) {
  const std::size_t nv = mesh.positions.size();
  if (nv < 2) return 0;
  std::size_t capacity = 16;
  while (capacity < nv * 2) capacity <<= 1;
  constexpr std::uint32_t kEmpty = 0xffffffffu;
  std::vector<std::uint32_t> table(capacity, kEmpty);
  std::vector<std::uint32_t> remap(nv);
  std::uint32_t next = 0;
  for (std::size_t i = 0; i < nv; ++i) {
    const PositionKey key = keyOf(mesh.positions[i]);
    std::size_t slot = hashKey(key) & (capacity - 1);
    while (true) {
      const std::uint32_t there = table[slot];
      if (there == kEmpty) {
        table[slot] = next;
        remap[i] = next;
        mesh.positions[next] = mesh.positions[i];
        if (mesh.hasNormals()) mesh.normals[next] = mesh.normals[i];
        if (mesh.hasColors()) mesh.colors[next] = mesh.colors[i];
        ++next;
        break;
      }
      if (keyOf(mesh.positions[there]) == key) {
        remap[i] = there;
        break;
      }
      slot = (slot + 1) & (capacity - 1);
    }
  }
  table = {};
  for (Triangle& t : mesh.triangles) t = {remap[t[0]], remap[t[1]], remap[t[2]]};
  const std::uint64_t welded = nv - next;
  mesh.positions.resize(next);
  mesh.positions.shrink_to_fit();
  if (mesh.hasNormals()) mesh.normals.resize(next);
  if (mesh.hasColors()) mesh.colors.resize(next);
  return welded;
}

// A file the scan names (`ref`, untrusted, relative to the folder `base` inside asset_dir),
// resolved inside asset_dir: absolute names and names climbing out of it are refused.
StatusOr<std::filesystem::path> resolveReference(const std::filesystem::path& asset_dir,
                                                 const std::filesystem::path& base, std::string ref,
                                                 const std::string& where, const std::string& what) {
  namespace fs = std::filesystem;
  std::replace(ref.begin(), ref.end(), '\\', '/');  // Windows exporters write textures\a.png
  const std::string label = where + ": " + what + " " + quoteToken(ref);
  if (ref.empty()) return protocol::invalidArgument(label + ": empty file name");
  if (ref.find('\0') != std::string::npos) return protocol::invalidArgument(label + ": NUL in the file name");
  if (ref[0] == '/' || (ref.size() > 1 && ref[1] == ':')) {
    return protocol::invalidArgument(label + ": an absolute path (the scan's files must be relative to it)");
  }
  const fs::path rel = (base / fs::path(ref)).lexically_normal();
  if (rel.empty() || *rel.begin() == "..") {
    return protocol::invalidArgument(label + ": outside the upload (names may not climb out of its folder)");
  }
  const fs::path full = asset_dir / rel;
  std::error_code ec;
  if (!fs::exists(full, ec)) return protocol::notFound(label + ": no such file in the upload");
  if (!fs::is_regular_file(full, ec)) return protocol::invalidArgument(label + ": not a regular file");
  return full;
}

StatusOr<std::string> readFileUpTo(const std::filesystem::path& file, const std::string& label,
                                   std::uintmax_t max_bytes) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(file, ec);
  if (ec) return protocol::ioError(label + ": cannot read: " + ec.message());
  if (size > max_bytes) {
    return protocol::invalidArgument(label + ": more than " + std::to_string(max_bytes >> 20) + " MiB");
  }
  std::ifstream in(file, std::ios::binary);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(size))) return protocol::ioError(label + ": cannot read");
  return bytes;
}

StatusOr<std::string> readSmallFile(const std::filesystem::path& file, const std::string& label) {
  return readFileUpTo(file, label, std::uintmax_t{64} << 20);
}

// The mesh's own folder inside asset_dir: where its references resolve from.
std::filesystem::path meshDirIn(const std::string& name, const std::filesystem::path& asset_dir) {
  namespace fs = std::filesystem;
  std::error_code rel_ec;
  fs::path mesh_dir = fs::path(name).parent_path().empty()
                          ? fs::path()
                          : fs::relative(fs::absolute(fs::path(name).parent_path()), fs::absolute(asset_dir), rel_ec);
  if (rel_ec || mesh_dir == ".") mesh_dir.clear();
  if (!mesh_dir.empty() && *mesh_dir.begin() == "..") mesh_dir.clear();
  return mesh_dir;
}

// A reader's access to the scan's other files (glTF buffers): resolved inside asset_dir from
// the mesh's folder, at most 4 GiB (a GLB's own limit).
std::function<StatusOr<std::string>(const std::string&, const std::string&)> fileReaderFor(
    const std::string& name, const std::filesystem::path& asset_dir) {
  return [name, asset_dir](const std::string& uri, const std::string& where) -> StatusOr<std::string> {
    PATINA_ASSIGN_OR_RETURN(std::filesystem::path file,
                            resolveReference(asset_dir, meshDirIn(name, asset_dir), uri, where, "buffer"));
    return readFileUpTo(file, where + ": buffer " + quoteToken(uri), std::uintmax_t{4} << 30);
  };
}

// Reads a texture a glTF embeds (encoded bytes) through a private temporary file, so the
// image goes through the same decoder and limits as every other texture.
StatusOr<color::PhotoImage> readEmbeddedImage(const std::string& bytes, const std::string& label) {
  std::string ext = ".png";
  if (bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF &&
      static_cast<unsigned char>(bytes[1]) == 0xD8) {
    ext = ".jpg";
  }
  std::string pattern = (std::filesystem::temp_directory_path() / ("patina-embedded-XXXXXX" + ext)).string();
  const int fd = mkstemps(pattern.data(), static_cast<int>(ext.size()));
  if (fd < 0) return protocol::ioError(label + ": cannot create a temporary file: " + std::strerror(errno));
  const std::filesystem::path file(pattern);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n <= 0) break;
    done += static_cast<std::size_t>(n);
  }
  close(fd);
  StatusOr<color::PhotoImage> image =
      done == bytes.size() ? color::readPhoto(file) : StatusOr<color::PhotoImage>(protocol::ioError("cannot write"));
  std::error_code ec;
  std::filesystem::remove(file, ec);
  return image;
}

// The scan's textures, read and turned into per-vertex colour (color/scan_color.h). The OBJ
// material libraries give each material its map_Kd; a reader may have named textures already.
StatusOr<nlohmann::json> applyTextures(ParsedMesh& parsed, const std::string& name, const IngestOptions& options,
                                       const std::filesystem::path& asset_dir) {
  namespace fs = std::filesystem;
  ScanTexturing& tex = parsed.texturing;
  const fs::path mesh_name = fs::path(name).filename();
  const fs::path mesh_dir = meshDirIn(name, asset_dir);
  // OBJ: mtllib files, each material's map_Kd relative to its library's folder.
  std::map<std::string, fs::path> texture_base;  // material name -> folder of its texture, inside asset_dir
  for (const auto& [library, line] : tex.material_libraries) {
    PATINA_ASSIGN_OR_RETURN(fs::path file,
                            resolveReference(asset_dir, mesh_dir, library, mesh_name.string() + ": " + line, "mtllib"));
    // Lexically, not fs::relative: that resolves symbolic links, and the worker stages named scan
    // files as links into the upload store, whose folder is not the scan's.
    const fs::path mtl_rel = file.lexically_relative(asset_dir);
    const std::string mtl_name = mtl_rel.string();
    PATINA_ASSIGN_OR_RETURN(std::string bytes, readSmallFile(file, mtl_name));
    PATINA_ASSIGN_OR_RETURN(std::vector<MtlMaterial> entries, readMtl(bytes, mtl_name));
    for (const MtlMaterial& entry : entries) {
      for (ScanMaterial& material : tex.materials) {
        // the first library that defines a material gives it its texture and Kd
        if (material.name != entry.name || !material.texture.empty() || material.has_factor) continue;
        if (entry.map_kd.empty() && !entry.has_kd) continue;
        material.texture = entry.map_kd;
        material.factor = entry.kd;
        material.has_factor = entry.has_kd;
        material.defined_at =
            mtl_name + ": line " + std::to_string(entry.map_kd.empty() ? entry.kd_line : entry.map_kd_line);
        texture_base[material.name] = mtl_rel.parent_path();
      }
    }
  }
  // A scan whose texture coordinates name no texture (Spot: an OBJ without mtllib, its PNG
  // beside it) takes the only image of its folder; with several the choice is not ours to guess.
  // A material library that gives a Kd but no map_Kd has said what the colour is: no guessing.
  const bool named_any = std::any_of(tex.materials.begin(), tex.materials.end(),
                                     [](const ScanMaterial& m) { return !m.texture.empty() || m.has_factor; });
  const bool names_its_images = parsed.format == "gltf" || parsed.format == "glb";
  if (!named_any && tex.hasUvs() && !names_its_images) {
    std::vector<std::string> found;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(asset_dir / mesh_dir, ec)) {
      std::string ext = entry.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(),
                     [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
      if (!entry.is_regular_file(ec)) continue;
      for (const char* known : {".png", ".jpg", ".jpeg", ".tif", ".tiff", ".exr"}) {
        if (ext == known) found.push_back(entry.path().filename().string());
      }
    }
    std::sort(found.begin(), found.end());
    if (found.size() > 1) {
      std::string list;
      for (const std::string& f : found) list += (list.empty() ? "" : ", ") + f;
      return protocol::invalidArgument(mesh_name.string() +
                                       ": the scan has texture coordinates but names no texture (no mtllib / "
                                       "map_Kd), and the upload holds several images (" +
                                       list + "): add the material library that says which is its texture");
    }
    if (found.size() == 1) {
      ScanMaterial only;
      only.texture = found[0];
      only.defined_at = "the only image beside " + mesh_name.string();
      tex.materials.assign(1, only);
      texture_base[""] = mesh_dir;
      tex.triangle_material.assign(parsed.mesh.triangles.size(), 0);
    }
  }
  std::vector<const color::PhotoImage*> images(tex.materials.size(), nullptr);
  std::vector<std::string> names(tex.materials.size());
  std::map<fs::path, std::unique_ptr<color::PhotoImage>> loaded;
  std::vector<std::unique_ptr<color::PhotoImage>> owned;
  bool any_texture = false;
  bool any_flat = false;
  for (std::size_t m = 0; m < tex.materials.size(); ++m) {
    const ScanMaterial& material = tex.materials[m];
    if (material.texture.empty()) {
      any_flat = any_flat || material.has_factor;
      continue;
    }
    const std::string keyword = material.defined_at.find(".mtl") != std::string::npos ? "map_Kd" : "texture";
    std::unique_ptr<color::PhotoImage> own;  // an embedded image, this material's alone
    if (!material.embedded_image.empty()) {
      auto read = readEmbeddedImage(material.embedded_image, material.defined_at);
      if (!read.isOk()) {
        return protocol::Status(read.status().code(), material.defined_at + ": " + material.texture +
                                                          ": cannot read the image: " + read.status().message());
      }
      own = std::make_unique<color::PhotoImage>(std::move(read).value());
    }
    fs::path file;
    if (!own) {
      // glTF images resolve from the glTF's folder; OBJ map_Kd from its MTL's (texture_base).
      const auto base = texture_base.find(material.name);
      const fs::path from = base != texture_base.end() ? base->second : names_its_images ? mesh_dir : fs::path();
      PATINA_ASSIGN_OR_RETURN(file, resolveReference(asset_dir, from, material.texture, material.defined_at, keyword));
    }
    auto& image = own ? own : loaded[file];
    if (!image) {
      auto read = color::readPhoto(file);
      if (!read.isOk()) {
        return protocol::Status(read.status().code(), material.defined_at + ": " + keyword + " " +
                                                          quoteToken(material.texture) +
                                                          ": cannot read the image: " + read.status().message());
      }
      image = std::make_unique<color::PhotoImage>(std::move(read).value());
    }
    if (own) {
      images[m] = own.get();
      owned.push_back(std::move(own));
    } else {
      images[m] = image.get();
    }
    names[m] = material.texture;
    any_texture = true;
  }
  if (!any_flat && (!any_texture || !tex.hasUvs())) return nlohmann::json(nullptr);
  color::ScanColors colors = color::colorsFromTextures(parsed.mesh, tex, images, names, options.threads);
  if (colors.textured_vertices == 0) return nlohmann::json(nullptr);  // no face uses a coloured material
  parsed.mesh.colors = std::move(colors.colors);
  colors.colors.clear();
  return colors.toJson();
}

StatusOr<IngestResult> finishIngest(ParsedMesh parsed, std::uint64_t file_bytes, const std::string& name,
                                    const IngestOptions& options, Clock::time_point t0, double parse_seconds,
                                    const std::filesystem::path& asset_dir) {
  IngestResult result;
  IngestReport& r = result.report;
  Mesh& mesh = parsed.mesh;
  if (mesh.hasColors()) r.color_source = "vertex";
  if (options.read_textures && !asset_dir.empty()) {
    PATINA_ASSIGN_OR_RETURN(r.texture, applyTextures(parsed, name, options, asset_dir));
    if (!r.texture.is_null()) r.color_source = r.texture["textures"].empty() ? "material" : "texture";
  }
  parsed.texturing = {};
  r.file = name;
  r.format = parsed.format;
  r.file_bytes = file_bytes;
  r.parse_seconds = parse_seconds;
  const std::uint64_t faces_read = mesh.triangles.size();

  if (options.weld == WeldMode::kAlways || (options.weld == WeldMode::kAuto && parsed.is_soup)) {
    r.welded_vertices = weldExact(mesh);
  }

  // Degenerate faces: dropped and counted, in place; the vertices of the others are used.
  std::vector<std::uint8_t> used(mesh.positions.size(), 0);
  std::size_t kept = 0;
  for (const Triangle& t : mesh.triangles) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++r.dropped_repeated_index;
    } else if (zeroArea(mesh.positions.data(), t)) {
      ++r.dropped_zero_area;
    } else {
      mesh.triangles[kept++] = t;
      used[t[0]] = used[t[1]] = used[t[2]] = 1;
    }
  }
  mesh.triangles.resize(kept);
  if (mesh.triangles.empty()) {
    if (faces_read == 0) {
      const std::size_t nv = mesh.positions.size();
      return protocol::invalidArgument(name + ": no triangles (the file has " + std::to_string(nv) +
                                       (nv == 1 ? " vertex" : " vertices") + " and no faces)");
    }
    return protocol::invalidArgument(name + ": no triangles (all " + std::to_string(faces_read) + " are degenerate: " +
                                     std::to_string(r.dropped_repeated_index) + " with a repeated vertex, " +
                                     std::to_string(r.dropped_zero_area) + " of zero area)");
  }

  // Unreferenced vertices: counted, and removed when asked.
  {
    r.unreferenced_vertices = static_cast<std::uint64_t>(std::count(used.begin(), used.end(), std::uint8_t{0}));
    if (options.remove_unreferenced && r.unreferenced_vertices > 0) {
      std::vector<std::uint32_t> remap(mesh.positions.size());
      std::uint32_t next = 0;
      for (std::size_t i = 0; i < used.size(); ++i) {
        if (!used[i]) continue;
        remap[i] = next;
        mesh.positions[next] = mesh.positions[i];
        if (mesh.hasNormals()) mesh.normals[next] = mesh.normals[i];
        if (mesh.hasColors()) mesh.colors[next] = mesh.colors[i];
        ++next;
      }
      mesh.positions.resize(next);
      if (mesh.hasNormals()) mesh.normals.resize(next);
      if (mesh.hasColors()) mesh.colors.resize(next);
      for (Triangle& t : mesh.triangles) t = {remap[t[0]], remap[t[1]], remap[t[2]]};
      // The box shrinks to what is left.
      Vec3d lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
      for (const Vec3f& p : mesh.positions) {
        for (int k = 0; k < 3; ++k) {
          const double w = mesh.origin[k] + p[k];
          lo[k] = std::min(lo[k], w);
          hi[k] = std::max(hi[k], w);
        }
      }
      parsed.bbox_min = lo;
      parsed.bbox_max = hi;
    }
  }
  used = {};

  // Final origin; positions move with it (the provisional one came from the first vertex).
  const Vec3d origin = chooseOrigin(parsed.bbox_min, parsed.bbox_max);
  if (origin != mesh.origin) {
    const Vec3d delta{mesh.origin[0] - origin[0], mesh.origin[1] - origin[1], mesh.origin[2] - origin[2]};
    for (Vec3f& p : mesh.positions) {
      p = {static_cast<float>(p[0] + delta[0]), static_cast<float>(p[1] + delta[1]),
           static_cast<float>(p[2] + delta[2])};
    }
    mesh.origin = origin;
  }

  if (options.count_non_manifold) {
    const EdgeCensus census = countEdges(mesh);
    r.non_manifold_edges = census.non_manifold_edges;
    r.boundary_edges = census.boundary_edges;
  }

  r.vertices = mesh.positions.size();
  r.triangles = mesh.triangles.size();
  r.has_normals = mesh.hasNormals();
  r.has_colors = mesh.hasColors();
  r.bbox_min = parsed.bbox_min;
  r.bbox_max = parsed.bbox_max;
  r.origin = mesh.origin;
  result.mesh = std::move(mesh);
  r.seconds = secondsSince(t0);
  return result;
}

ReadOptions readOptionsFor(const IngestOptions& options) {
  ReadOptions ro;
  ro.keep_normals = options.keep_normals;
  ro.keep_colors = options.keep_colors;
  ro.keep_texturing = options.read_textures;
  return ro;
}

}  // namespace

nlohmann::json IngestReport::toJson() const {
  return {
      {"file", file},
      {"format", format},
      {"bytes", file_bytes},
      {"vertices", vertices},
      {"triangles", triangles},
      {"droppedFaces", {{"repeatedIndex", dropped_repeated_index}, {"zeroArea", dropped_zero_area}}},
      {"weldedVertices", welded_vertices},
      {"unreferencedVertices", unreferenced_vertices},
      {"nonManifoldEdges", non_manifold_edges},
      {"boundaryEdges", boundary_edges},
      {"normals", has_normals},
      {"colors", has_colors},
      {"colorSource", color_source.empty() ? nlohmann::json(nullptr) : nlohmann::json(color_source)},
      {"texture", texture},
      {"bounds", {{"min", bbox_min}, {"max", bbox_max}}},
      {"origin", origin},
      {"parseSeconds", parse_seconds},
      {"seconds", seconds},
  };
}

StatusOr<IngestResult> ingestMeshBytes(std::string_view bytes, const std::string& name, const IngestOptions& options) {
  const auto t0 = Clock::now();
  ReadOptions ro = readOptionsFor(options);
  if (!options.asset_dir.empty()) ro.read_file = fileReaderFor(name, options.asset_dir);
  PATINA_ASSIGN_OR_RETURN(ParsedMesh parsed, readAny(bytes, name, ro));
  return finishIngest(std::move(parsed), bytes.size(), name, options, t0, secondsSince(t0), options.asset_dir);
}

StatusOr<IngestResult> ingestMesh(const std::filesystem::path& file, const IngestOptions& options) {
  const auto t0 = Clock::now();
  const std::string name = file.string();
  std::uint64_t size = 0;
  std::filesystem::path asset_dir = options.asset_dir.empty() ? file.parent_path() : options.asset_dir;
  if (asset_dir.empty()) asset_dir = ".";
  // The mapping ends with the reader, before repairs allocate anything.
  StatusOr<ParsedMesh> parsed = [&]() -> StatusOr<ParsedMesh> {
    MappedFile mapped;
    PATINA_RETURN_IF_ERROR(mapped.open(file, name));
    size = mapped.bytes().size();
    ReadOptions ro = readOptionsFor(options);
    ro.consumed = [&mapped](std::size_t n) { mapped.release(n); };
    ro.read_file = fileReaderFor(name, asset_dir);
    return readAny(mapped.bytes(), name, ro);
  }();
  if (!parsed.isOk()) return parsed.status();
  const double parse_seconds = secondsSince(t0);
  return finishIngest(std::move(parsed).value(), size, name, options, t0, parse_seconds, asset_dir);
}

}  // namespace patina::bake
