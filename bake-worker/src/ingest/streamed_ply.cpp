// Streamed binary PLY ingest (streamed_ply.h): one pass over the vertices, one over the faces,
// then the out-of-core repairs and measures over the arrays' mappings.
#include "ingest/streamed_ply.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>

#include "hierarchy/cell_spill.h"
#include "ingest/parsed_mesh.h"
#include "ingest/repairs.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using protocol::Status;
using protocol::StatusOr;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

const std::size_t kPage = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));

// ---- the header: only what this path takes; anything else is "not streamable" --------------

enum class Role { kSkip, kX, kY, kZ, kNx, kNy, kNz, kRed, kGreen, kBlue, kAlpha, kUv };

// The vertex property names ply_reader.cpp gives a role (it is the reference for them).
Role roleOf(std::string_view n) {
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
  if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s" || n == "v" || n == "t" || n == "texture_v" ||
      n == "texture_t")
    return Role::kUv;
  return Role::kSkip;
}

std::optional<std::size_t> scalarSize(std::string_view s) {
  if (s == "char" || s == "int8" || s == "uchar" || s == "uint8") return 1;
  if (s == "short" || s == "int16" || s == "ushort" || s == "uint16") return 2;
  if (s == "int" || s == "int32" || s == "uint" || s == "uint32" || s == "float" || s == "float32") return 4;
  if (s == "double" || s == "float64") return 8;
  return std::nullopt;
}

struct Layout {
  std::size_t data_offset = 0;
  std::uint64_t vertex_count = 0;
  std::uint64_t face_count = 0;
  std::size_t stride = 0;
  std::size_t off_xyz[3] = {0, 0, 0};
  bool xyz_double = false;
  bool has_normals = false;
  std::size_t off_n[3] = {0, 0, 0};
  bool has_colors = false;
  bool has_c[4] = {false, false, false, false};
  std::size_t off_c[4] = {0, 0, 0, 0};
  bool signed_indices = true;
};

std::vector<std::string_view> words(std::string_view line) {
  std::vector<std::string_view> w;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isBlank(line[i])) ++i;
    std::size_t j = i;
    while (j < line.size() && !isBlank(line[j])) ++j;
    if (j > i) w.push_back(line.substr(i, j - i));
    i = j;
  }
  return w;
}

// The layout of a PLY this path takes, or nullopt (including for every malformed header: the
// in-memory reader then names the problem).
std::optional<Layout> streamableLayout(std::string_view bytes) {
  if (bytes.substr(0, 4) != "ply\n" && bytes.substr(0, 5) != "ply\r\n") return std::nullopt;
  if (std::endian::native != std::endian::little) return std::nullopt;
  Layout layout;
  enum { kNone, kVertex, kFace, kDone } element = kNone;
  bool format = false, face_list = false;
  int seen[12] = {};
  int xyz_type = -1;  // 0 float, 1 double: one type for all three
  std::size_t pos = bytes.find('\n') + 1;
  while (true) {
    if (pos >= bytes.size()) return std::nullopt;
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string_view::npos) return std::nullopt;
    std::string_view line = bytes.substr(pos, eol - pos);
    pos = eol + 1;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    const auto w = words(line);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") {
      if (w.size() >= 2 && w[1] == "TextureFile") return std::nullopt;
      continue;
    }
    if (w[0] == "end_header") {
      layout.data_offset = pos;
      break;
    }
    if (w[0] == "format") {
      if (w.size() < 2 || w[1] != "binary_little_endian" || format) return std::nullopt;
      format = true;
      continue;
    }
    if (w[0] == "element") {
      if (w.size() != 3) return std::nullopt;
      std::uint64_t count = 0;
      const char* end = w[2].data() + w[2].size();
      auto [p, ec] = std::from_chars(w[2].data(), end, count);
      if (ec != std::errc() || p != end) return std::nullopt;
      if (element == kNone && w[1] == "vertex") {
        element = kVertex;
        layout.vertex_count = count;
      } else if (element == kVertex && w[1] == "face") {
        element = kFace;
        layout.face_count = count;
      } else {
        return std::nullopt;
      }
      continue;
    }
    if (w[0] == "property") {
      if (element == kVertex) {
        if (w.size() != 3) return std::nullopt;
        const auto size = scalarSize(w[1]);
        if (!size) return std::nullopt;
        const Role role = roleOf(w[2]);
        const int r = static_cast<int>(role);
        if (role == Role::kUv || (role != Role::kSkip && seen[r]++)) return std::nullopt;
        const bool is_float = w[1] == "float" || w[1] == "float32";
        const bool is_double = w[1] == "double" || w[1] == "float64";
        const bool is_uchar = w[1] == "uchar" || w[1] == "uint8";
        if (role >= Role::kX && role <= Role::kZ) {
          if (!is_float && !is_double) return std::nullopt;
          if (xyz_type >= 0 && xyz_type != static_cast<int>(is_double)) return std::nullopt;
          xyz_type = static_cast<int>(is_double);
          layout.xyz_double = is_double;
          layout.off_xyz[r - static_cast<int>(Role::kX)] = layout.stride;
        } else if (role >= Role::kNx && role <= Role::kNz) {
          if (!is_float) return std::nullopt;
          layout.off_n[r - static_cast<int>(Role::kNx)] = layout.stride;
        } else if (role >= Role::kRed && role <= Role::kAlpha) {
          if (!is_uchar) return std::nullopt;
          layout.off_c[r - static_cast<int>(Role::kRed)] = layout.stride;
          layout.has_c[r - static_cast<int>(Role::kRed)] = true;
        }
        layout.stride += *size;
      } else if (element == kFace) {
        if (face_list || w.size() != 5 || w[1] != "list" || (w[2] != "uchar" && w[2] != "uint8")) return std::nullopt;
        if (w[4] != "vertex_indices" && w[4] != "vertex_index") return std::nullopt;
        if (w[3] == "int" || w[3] == "int32") layout.signed_indices = true;
        else if (w[3] == "uint" || w[3] == "uint32") layout.signed_indices = false;
        else return std::nullopt;
        face_list = true;
      } else {
        return std::nullopt;
      }
      continue;
    }
    return std::nullopt;
  }
  // x, y and z, given in this order of roles or not, all of one type; a face list.
  if (!format || element != kFace || !face_list) return std::nullopt;
  for (int r = static_cast<int>(Role::kX); r <= static_cast<int>(Role::kZ); ++r)
    if (seen[r] != 1) return std::nullopt;
  if (layout.vertex_count > 0xffffffffull) return std::nullopt;
  layout.has_normals =
      seen[static_cast<int>(Role::kNx)] && seen[static_cast<int>(Role::kNy)] && seen[static_cast<int>(Role::kNz)];
  layout.has_colors = layout.has_c[0] && layout.has_c[1] && layout.has_c[2];
  return layout;
}

// ---- files ----------------------------------------------------------------------------------

// An anonymous file of `bytes` in `folder`, blocks reserved (so a full disk is an error here,
// not a SIGBUS later), mapped shared read-write.
StatusOr<StreamedMesh::Array> makeArray(const fs::path& folder, const std::string& what, std::size_t bytes) {
  StreamedMesh::Array a;
  a.fd = spill::openAnonymousFile(folder, "ingest-" + what);
  if (a.fd < 0)
    return protocol::ioError("ingest: cannot create a spill file in " + folder.string() + ": " + std::strerror(errno));
  const std::size_t size = std::max<std::size_t>(bytes, 1);
  const int err = ::posix_fallocate(a.fd, 0, static_cast<off_t>(size));
  if (err != 0) {
    ::close(a.fd);
    return protocol::ioError("ingest: cannot write the spill file of the " + what + " in " + folder.string() + ": " +
                             std::strerror(err));
  }
  void* p = ::mmap(nullptr, size, PROT_READ | PROT_WRITE, MAP_SHARED, a.fd, 0);
  if (p == MAP_FAILED) {
    const int e = errno;
    ::close(a.fd);
    return protocol::ioError("ingest: cannot map the spill file of the " + what + ": " + std::strerror(e));
  }
  a.map = p;
  a.bytes = size;
  return a;
}

void dropPages(const StreamedMesh::Array& a) {
  if (a.map != nullptr) ::madvise(a.map, a.bytes, MADV_DONTNEED);
}

void freeArray(StreamedMesh::Array& a) {
  if (a.map != nullptr) ::munmap(a.map, a.bytes);
  if (a.fd >= 0) ::close(a.fd);
  a = {};
}

// The input, mapped read-only; pages behind the reader are dropped.
class Input {
 public:
  ~Input() {
    if (data_ != nullptr) ::munmap(data_, size_);
    if (fd_ >= 0) ::close(fd_);
  }
  Status open(const fs::path& file, const std::string& name) {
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
    void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
    if (p == MAP_FAILED) return protocol::ioError(name + ": cannot map: " + std::strerror(errno));
    data_ = static_cast<char*>(p);
    ::madvise(data_, size_, MADV_SEQUENTIAL);
    return Status::ok();
  }
  std::string_view bytes() const { return {data_, size_}; }
  // Drops the pages of [0, upto) not dropped yet (in steps of at least 16 MiB).
  void consumed(std::size_t upto) {
    upto = std::min(upto, size_) / kPage * kPage;
    if (data_ == nullptr || upto <= released_ + (std::size_t{16} << 20)) return;
    ::madvise(data_ + released_, upto - released_, MADV_DONTNEED);
    released_ = upto;
  }

 private:
  int fd_ = -1;
  char* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t released_ = 0;
};

// Drops the pages of an array written front to back, behind the write cursor.
class Writer {
 public:
  explicit Writer(const StreamedMesh::Array& a) : a_(a) {}
  void wrote(std::size_t upto) {
    upto = upto / kPage * kPage;
    if (upto <= released_ + (std::size_t{16} << 20)) return;
    ::madvise(static_cast<char*>(a_.map) + released_, upto - released_, MADV_DONTNEED);
    released_ = upto;
  }

 private:
  const StreamedMesh::Array& a_;
  std::size_t released_ = 0;
};

// The edge census (mesh_edges.h) out of core: for each range of vertices, the edges whose
// smaller end lies in it, as sorted (small, large) keys; runs of 4096 triangles whose vertices
// all lie outside the range are skipped. Same counts as countEdges.
void countEdgesStreamed(const MeshView& mesh, std::size_t range, IngestReport& r) {
  constexpr std::size_t kRun = 4096;
  const std::size_t nt = mesh.triangle_count, nv = mesh.vertex_count;
  std::vector<std::array<std::uint32_t, 2>> run_range((nt + kRun - 1) / kRun);
  for (std::size_t b = 0; b < run_range.size(); ++b) {
    std::uint32_t lo_v = 0xffffffffu, hi_v = 0;
    for (std::size_t i = b * kRun, e = std::min(nt, (b + 1) * kRun); i < e; ++i) {
      const Triangle& t = mesh.triangles[i];
      lo_v = std::min({lo_v, t[0], t[1], t[2]});
      hi_v = std::max({hi_v, t[0], t[1], t[2]});
    }
    run_range[b] = {lo_v, hi_v};
    if ((b & 0x3ff) == 0x3ff) mesh.release_pages();
  }
  std::vector<std::uint64_t> keys;
  for (std::size_t lo = 0; lo < nv; lo += range) {
    const std::size_t hi = std::min(nv, lo + range);
    keys.clear();
    for (std::size_t b = 0; b < run_range.size(); ++b) {
      if (run_range[b][1] < lo || run_range[b][0] >= hi) continue;
      if ((b & 0x3ff) == 0x3ff) mesh.release_pages();
      for (std::size_t i = b * kRun, e = std::min(nt, (b + 1) * kRun); i < e; ++i) {
        const Triangle& t = mesh.triangles[i];
        for (int k = 0; k < 3; ++k) {
          const std::uint32_t a = t[k], c = t[(k + 1) % 3];
          const std::uint32_t small = std::min(a, c);
          if (small < lo || small >= hi) continue;
          keys.push_back((std::uint64_t(small) << 32) | std::max(a, c));
        }
      }
    }
    std::sort(keys.begin(), keys.end());
    for (std::size_t i = 0; i < keys.size();) {
      std::size_t j = i + 1;
      while (j < keys.size() && keys[j] == keys[i]) ++j;
      if (j - i == 1) ++r.boundary_edges;
      if (j - i >= 3) ++r.non_manifold_edges;
      i = j;
    }
  }
}

Status truncated(const std::string& name, const char* element, std::uint64_t count, std::uint64_t i) {
  return protocol::invalidArgument(name + ": " + element + " " + std::to_string(i) +
                                   ": file truncated (header declares " + std::to_string(count) + " " + element +
                                   " elements)");
}

}  // namespace

StreamedMesh::~StreamedMesh() {
  freeArray(positions);
  freeArray(normals);
  freeArray(colors);
  freeArray(triangle_array);
}

void StreamedMesh::releasePages() const {
  dropPages(positions);
  dropPages(normals);
  dropPages(colors);
  dropPages(triangle_array);
}

MeshView StreamedMesh::view() const {
  MeshView v;
  v.origin = origin;
  v.positions = static_cast<const Vec3f*>(positions.map);
  v.vertex_count = vertices;
  v.normals = static_cast<const Vec3f*>(normals.map);
  v.colors = static_cast<const Rgba8*>(colors.map);
  v.triangles = static_cast<const Triangle*>(triangle_array.map);
  v.triangle_count = triangles;
  v.release_pages = [this] { releasePages(); };
  return v;
}

StatusOr<StreamedIngest> ingestStreamedPly(const fs::path& file, const fs::path& spill_dir,
                                           const IngestOptions& options) {
  const auto t0 = Clock::now();
  const std::string name = file.string();
  StreamedIngest result;
  // Options this path does not do: the in-memory path does them.
  if (options.weld == WeldMode::kAlways || options.remove_unreferenced) return result;
  Input input;
  PATINA_RETURN_IF_ERROR(input.open(file, name));
  const std::string_view bytes = input.bytes();
  const std::optional<Layout> found = streamableLayout(bytes);
  if (!found) return result;
  const Layout& layout = *found;
  const fs::path folder = spill::spillFolder(spill_dir);
  auto mesh = std::make_unique<StreamedMesh>();
  IngestReport& r = result.report;
  r.file = name;
  r.format = "ply-binary-little-endian";
  r.file_bytes = bytes.size();
  const bool keep_normals = options.keep_normals && layout.has_normals;
  const bool keep_colors = options.keep_colors && layout.has_colors;

  // --- vertices: positions (relative to the provisional origin, as PositionSink), the file's
  // normals and colours, the exact bounds in double.
  const char* p = bytes.data() + layout.data_offset;
  const char* const end = bytes.data() + bytes.size();
  auto left = [&] { return static_cast<std::size_t>(end - p); };
  const std::uint64_t nv = layout.vertex_count;
  if (nv > left() / layout.stride) return truncated(name, "vertex", nv, left() / layout.stride);
  PATINA_ASSIGN_OR_RETURN(mesh->positions, makeArray(folder, "positions", nv * sizeof(Vec3f)));
  PATINA_ASSIGN_OR_RETURN(mesh->normals, makeArray(folder, "normals", nv * sizeof(Vec3f)));
  if (keep_colors) {
    PATINA_ASSIGN_OR_RETURN(mesh->colors, makeArray(folder, "colours", nv * sizeof(Rgba8)));
  }
  Vec3f* positions = static_cast<Vec3f*>(mesh->positions.map);
  Vec3f* normals = static_cast<Vec3f*>(mesh->normals.map);
  Rgba8* colors = static_cast<Rgba8*>(mesh->colors.map);
  Vec3d origin{0, 0, 0};
  {
    Writer wp(mesh->positions), wn(mesh->normals), wc(mesh->colors);
    for (std::uint64_t i = 0; i < nv; ++i, p += layout.stride) {
      double xyz[3];
      for (int k = 0; k < 3; ++k) {
        if (layout.xyz_double) {
          std::memcpy(&xyz[k], p + layout.off_xyz[k], 8);
        } else {
          float f;
          std::memcpy(&f, p + layout.off_xyz[k], 4);
          xyz[k] = f;
        }
      }
      for (int k = 0; k < 3; ++k)
        if (!(std::fabs(xyz[k]) <= kMaxCoordinate))
          return protocol::invalidArgument(name + ": vertex " + std::to_string(i) + ": coordinate " +
                                           std::string(1, static_cast<char>('x' + k)) + " is " +
                                           describeNonFinite(xyz[k]));
      if (i == 0) {
        const double far = std::max({std::fabs(xyz[0]), std::fabs(xyz[1]), std::fabs(xyz[2])});
        origin = far > 1024.0 ? Vec3d{std::round(xyz[0]), std::round(xyz[1]), std::round(xyz[2])} : Vec3d{0, 0, 0};
        r.bbox_min = r.bbox_max = {xyz[0], xyz[1], xyz[2]};
      } else {
        for (int k = 0; k < 3; ++k) {
          r.bbox_min[k] = std::min(r.bbox_min[k], xyz[k]);
          r.bbox_max[k] = std::max(r.bbox_max[k], xyz[k]);
        }
      }
      positions[i] = {static_cast<float>(xyz[0] - origin[0]), static_cast<float>(xyz[1] - origin[1]),
                      static_cast<float>(xyz[2] - origin[2])};
      if (keep_normals)
        for (int k = 0; k < 3; ++k) std::memcpy(&normals[i][k], p + layout.off_n[k], 4);
      if (keep_colors) {
        Rgba8 c{0, 0, 0, 255};
        for (int k = 0; k < 4; ++k)
          if (layout.has_c[k]) c[k] = static_cast<std::uint8_t>(p[layout.off_c[k]]);
        colors[i] = c;
      }
      if ((i & 0xfffff) == 0xfffff) {
        input.consumed(static_cast<std::size_t>(p - bytes.data()));
        wp.wrote((i + 1) * sizeof(Vec3f));
        if (keep_normals) wn.wrote((i + 1) * sizeof(Vec3f));
        if (keep_colors) wc.wrote((i + 1) * sizeof(Rgba8));
      }
    }
  }
  mesh->releasePages();

  // --- faces: range checks, fan triangulation, the degenerate drops (on the provisional floats,
  // as finishIngest tests them), the used vertices.
  const std::uint64_t nf = layout.face_count;
  if (nf > left()) return truncated(name, "face", nf, left());
  // At most one triangle per 4 bytes of face data (an n-gon is 1 + 4n bytes, n - 2 triangles).
  const std::size_t max_triangles = left() / 4 + 1;
  {
    // The bound is reserved lazily: map it, reserve blocks as the cursor reaches them.
    StreamedMesh::Array& t = mesh->triangle_array;
    t.fd = spill::openAnonymousFile(folder, "ingest-triangles");
    if (t.fd < 0)
      return protocol::ioError("ingest: cannot create a spill file in " + folder.string() + ": " +
                               std::strerror(errno));
    t.bytes = max_triangles * sizeof(Triangle);
    if (::ftruncate(t.fd, static_cast<off_t>(t.bytes)) != 0)
      return protocol::ioError("ingest: cannot size the spill file of the triangles: " +
                               std::string(std::strerror(errno)));
    void* m = ::mmap(nullptr, t.bytes, PROT_READ | PROT_WRITE, MAP_SHARED, t.fd, 0);
    if (m == MAP_FAILED) {
      t.map = nullptr;
      return protocol::ioError("ingest: cannot map the spill file of the triangles: " +
                               std::string(std::strerror(errno)));
    }
    t.map = m;
  }
  Triangle* tris = static_cast<Triangle*>(mesh->triangle_array.map);
  std::size_t kept = 0, reserved = 0;
  constexpr std::size_t kReserveStep = std::size_t{64} << 20;
  std::vector<std::uint64_t> used((nv + 63) / 64, 0);
  std::uint64_t faces_read = 0;
  {
    Writer wt(mesh->triangle_array);
    std::uint32_t polygon[256];
    for (std::uint64_t i = 0; i < nf; ++i) {
      if (p >= end) return truncated(name, "face", nf, i);
      const std::size_t n = static_cast<std::uint8_t>(*p);
      if (left() - 1 < n * 4) return truncated(name, "face", nf, i);
      std::memcpy(polygon, p + 1, n * 4);
      p += 1 + n * 4;
      if (n < 3)
        return protocol::invalidArgument(name + ": face " + std::to_string(i) + ": " + std::to_string(n) +
                                         " vertices (a face needs at least 3)");
      for (std::size_t k = 0; k < n; ++k) {
        if (polygon[k] >= nv) {
          const std::int64_t v = layout.signed_indices
                                     ? static_cast<std::int64_t>(static_cast<std::int32_t>(polygon[k]))
                                     : static_cast<std::int64_t>(polygon[k]);
          return protocol::invalidArgument(name + ": face " + std::to_string(i) + ": vertex index " +
                                           std::to_string(v) + " out of range (" + std::to_string(nv) + " vertices)");
        }
      }
      if ((kept + n) * sizeof(Triangle) > reserved) {
        const std::size_t want = std::min(reserved + kReserveStep, mesh->triangle_array.bytes);
        const int err = ::posix_fallocate(mesh->triangle_array.fd, static_cast<off_t>(reserved),
                                          static_cast<off_t>(want - reserved));
        if (err != 0)
          return protocol::ioError("ingest: cannot write the spill file of the triangles in " + folder.string() + ": " +
                                   std::strerror(err));
        reserved = want;
      }
      for (std::size_t k = 2; k < n; ++k) {
        const Triangle t{polygon[0], polygon[k - 1], polygon[k]};
        ++faces_read;
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
          ++r.dropped_repeated_index;
        } else if (zeroArea(positions, t)) {
          ++r.dropped_zero_area;
        } else {
          tris[kept++] = t;
          for (std::uint32_t v : t) used[v >> 6] |= std::uint64_t{1} << (v & 63);
        }
      }
      if ((i & 0xfffff) == 0xfffff) {
        input.consumed(static_cast<std::size_t>(p - bytes.data()));
        wt.wrote(kept * sizeof(Triangle));
        dropPages(mesh->positions);
      }
    }
  }
  {
    const char* rest = p;
    while (rest < end && isSpace(*rest)) ++rest;
    if (rest != end)
      return protocol::invalidArgument(name + ": " + std::to_string(end - p) +
                                       " bytes after the last element (the header counts do not match the data)");
  }
  r.parse_seconds = secondsSince(t0);
  if (kept == 0) {
    if (faces_read == 0)
      return protocol::invalidArgument(name + ": no triangles (the file has " + std::to_string(nv) +
                                       (nv == 1 ? " vertex" : " vertices") + " and no faces)");
    return protocol::invalidArgument(name + ": no triangles (all " + std::to_string(faces_read) + " are degenerate: " +
                                     std::to_string(r.dropped_repeated_index) + " with a repeated vertex, " +
                                     std::to_string(r.dropped_zero_area) + " of zero area)");
  }
  mesh->vertices = nv;
  mesh->triangles = kept;
  std::uint64_t referenced = 0;
  for (std::uint64_t w : used) referenced += static_cast<std::uint64_t>(std::popcount(w));
  r.unreferenced_vertices = nv - referenced;
  std::vector<std::uint64_t>().swap(used);
  mesh->releasePages();

  // --- the final origin; positions move with it (the same float arithmetic as finishIngest).
  const Vec3d final_origin = chooseOrigin(r.bbox_min, r.bbox_max);
  if (final_origin != origin) {
    const Vec3d delta{origin[0] - final_origin[0], origin[1] - final_origin[1], origin[2] - final_origin[2]};
    for (std::size_t i = 0; i < nv; ++i) {
      Vec3f& q = positions[i];
      q = {static_cast<float>(q[0] + delta[0]), static_cast<float>(q[1] + delta[1]),
           static_cast<float>(q[2] + delta[2])};
      if ((i & 0xfffff) == 0xfffff) dropPages(mesh->positions);
    }
  }
  mesh->origin = final_origin;
  mesh->releasePages();
  MeshView view = mesh->view();

  if (options.count_non_manifold) countEdgesStreamed(view, std::size_t{1} << 22, r);

  // --- normals: the area-weighted ones when the file has none (what the ingest stage computes),
  // a block of vertices at a time.
  if (!keep_normals) {
    computeVertexNormals(view, std::size_t{1} << 22, [&](std::size_t lo, const std::vector<Vec3f>& part) {
      std::memcpy(normals + lo, part.data(), part.size() * sizeof(Vec3f));
      dropPages(mesh->normals);
    });
  }
  mesh->releasePages();

  r.vertices = nv;
  r.triangles = kept;
  r.has_normals = keep_normals;
  r.has_colors = keep_colors;
  r.color_source = keep_colors ? "vertex" : "";
  r.texture = nlohmann::json(nullptr);
  r.origin = final_origin;
  r.seconds = secondsSince(t0);
  result.mesh = std::move(mesh);
  return result;
}

}  // namespace patina::bake
