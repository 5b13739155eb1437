// Synthetic scans: value-noise height fields and a noisy sphere. Everything is integer hashing
// and IEEE double arithmetic (no <random> distributions), so a seed always gives the same mesh.
#include "generate/generate.h"
#include "generate/calibration.h"
#include "generate/temple.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

namespace patina::bake {
namespace {

using protocol::Status;
using protocol::StatusOr;

constexpr std::uint64_t kMaxTriangles = std::uint64_t{1} << 31;

std::uint64_t mix(std::uint64_t z) {  // splitmix64's finaliser
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

// Lattice value in [-1, 1] for integer point (i, j, k).
double lattice(std::uint64_t seed, std::int64_t i, std::int64_t j, std::int64_t k) {
  std::uint64_t h = mix(seed ^ mix(static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull ^
                                   mix(static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4Full ^
                                       static_cast<std::uint64_t>(k) * 0x165667B19E3779F9ull)));
  return static_cast<double>(h >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}

double smooth(double t) { return t * t * (3.0 - 2.0 * t); }

// Trilinear value noise with smoothstep weights, in [-1, 1].
double valueNoise(std::uint64_t seed, double x, double y, double z) {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const auto i = static_cast<std::int64_t>(fx), j = static_cast<std::int64_t>(fy), k = static_cast<std::int64_t>(fz);
  const double u = smooth(x - fx), v = smooth(y - fy), w = smooth(z - fz);
  auto lerp = [](double a, double b, double t) { return a + (b - a) * t; };
  const double c00 = lerp(lattice(seed, i, j, k), lattice(seed, i + 1, j, k), u);
  const double c10 = lerp(lattice(seed, i, j + 1, k), lattice(seed, i + 1, j + 1, k), u);
  const double c01 = lerp(lattice(seed, i, j, k + 1), lattice(seed, i + 1, j, k + 1), u);
  const double c11 = lerp(lattice(seed, i, j + 1, k + 1), lattice(seed, i + 1, j + 1, k + 1), u);
  return lerp(lerp(c00, c10, v), lerp(c01, c11, v), w);
}

// Fractal sum of `octaves` noise layers, each twice the frequency and half the amplitude.
double fbm(std::uint64_t seed, double x, double y, double z, int octaves) {
  double sum = 0, amp = 1, norm = 0;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * valueNoise(seed + static_cast<std::uint64_t>(o) * 101, x, y, z);
    norm += amp;
    amp *= 0.5;
    x *= 2.0;
    y *= 2.0;
    z *= 2.0;
  }
  return sum / norm;
}

// The scaled value is in [0, 255] (clamped first), never negative, so adding 0.5 and truncating
// rounds half up.
std::uint8_t toByte(double v) {
  return static_cast<std::uint8_t>(std::clamp(v, 0.0, 1.0) * 255.0 + 0.5);  // NOLINT(bugprone-incorrect-roundings)
}

// A height field of (cols x rows) vertices over a `size`-wide square; height(x, y) in model
// units, colour(x, y, h).
template <typename Height, typename Colour>
Mesh heightField(std::uint64_t cols, std::uint64_t rows, double size, Height height, Colour colour) {
  Mesh m;
  m.positions.resize(cols * rows);
  m.colors.resize(cols * rows);
  const double step = size / static_cast<double>(std::max(cols, rows) - 1);
  for (std::uint64_t r = 0; r < rows; ++r) {
    for (std::uint64_t c = 0; c < cols; ++c) {
      const double x = static_cast<double>(c) * step - 0.5 * step * static_cast<double>(cols - 1);
      const double y = static_cast<double>(r) * step - 0.5 * step * static_cast<double>(rows - 1);
      const double h = height(x, y);
      const std::size_t i = r * cols + c;
      m.positions[i] = {static_cast<float>(x), static_cast<float>(y), static_cast<float>(h)};
      m.colors[i] = colour(x, y, h);
    }
  }
  m.triangles.resize(2 * (cols - 1) * (rows - 1));
  std::size_t t = 0;
  for (std::uint64_t r = 0; r + 1 < rows; ++r) {
    for (std::uint64_t c = 0; c + 1 < cols; ++c) {
      const auto v00 = static_cast<std::uint32_t>(r * cols + c);
      const auto v10 = v00 + 1;
      const auto v01 = static_cast<std::uint32_t>(v00 + cols);
      const auto v11 = v01 + 1;
      m.triangles[t++] = {v00, v10, v01};
      m.triangles[t++] = {v10, v11, v01};
    }
  }
  return m;
}

// a x b with 2ab closest to n and b >= min_b; a is searched near sqrt(n / (2 ratio)), so b ~ ratio * a.
void closestProduct(std::uint64_t n, double ratio, std::uint64_t min_b, std::uint64_t& best_a, std::uint64_t& best_b) {
  const double a0 = std::max(1.0, std::sqrt(n / (2.0 * ratio)));
  best_a = 1;
  best_b = min_b;
  std::uint64_t best_err = ~std::uint64_t{0};
  const auto lo = std::max<std::uint64_t>(1, static_cast<std::uint64_t>(a0 * 0.75));
  const auto hi = static_cast<std::uint64_t>(a0 * 1.34) + 1;
  for (std::uint64_t a = lo; a <= hi; ++a) {
    const auto b = std::max<std::uint64_t>(min_b, static_cast<std::uint64_t>(std::llround(n / (2.0 * a))));
    const std::uint64_t t = 2 * a * b;
    const std::uint64_t err = t > n ? t - n : n - t;
    if (err < best_err) {
      best_err = err;
      best_a = a;
      best_b = b;
    }
  }
}

// cols x rows with 2 (cols-1)(rows-1) closest to n, roughly square.
void gridShape(std::uint64_t n, std::uint64_t& cols, std::uint64_t& rows) {
  std::uint64_t a = 0, b = 0;
  closestProduct(n, 1.0, 1, a, b);
  cols = a + 1;
  rows = b + 1;
}

Mesh makeGrid(const GenerateOptions& o) {
  std::uint64_t cols = 0, rows = 0;
  gridShape(o.triangles, cols, rows);
  const double size = 1000.0;
  const std::uint64_t seed = o.seed;
  return heightField(
      cols, rows, size, [&](double x, double y) { return 60.0 * fbm(seed, x / 250.0, y / 250.0, 0.5, 6); },
      [](double, double, double h) {
        const double t = (h / 60.0 + 1.0) / 2.0;  // low = blue-green, high = sand
        return Rgba8{toByte(0.2 + 0.7 * t), toByte(0.45 + 0.35 * t), toByte(0.6 - 0.3 * t), 255};
      });
}

Mesh makeRelief(const GenerateOptions& o) {
  std::uint64_t cols = 0, rows = 0;
  gridShape(o.triangles, cols, rows);
  const double size = 400.0;
  const std::uint64_t seed = o.seed;
  auto height = [seed](double x, double y) {
    // Carved figures: terraces of a low-frequency field, grooves along noise contours, chisel
    // marks (high-frequency noise), like a weathered bas-relief.
    const double f = fbm(seed, x / 90.0, y / 90.0, 0.25, 4);
    const double levels = 5.0;
    const double q = std::floor((f + 1.0) * levels) / levels;
    const double terrace =
        q + smooth(std::clamp(((f + 1.0) * levels - std::floor((f + 1.0) * levels)) * 4.0 - 3.0, 0.0, 1.0)) / levels;
    const double g = fbm(seed ^ 0x5bd1e995ull, x / 30.0, y / 30.0, 0.75, 3);
    const double groove = -std::max(0.0, 1.0 - std::fabs(g) * 12.0);
    const double chisel = fbm(seed ^ 0x27d4eb2full, x / 2.5, y / 2.5, 0.1, 2);
    return 12.0 * terrace + 1.5 * groove + 0.25 * chisel;
  };
  auto colour = [seed](double x, double y, double h) {
    const double stain = 0.5 + 0.5 * fbm(seed ^ 0x9e3779b9ull, x / 40.0, y / 40.0, 0.6, 3);
    const double shade = std::clamp(0.55 + h / 60.0, 0.0, 1.0);
    return Rgba8{toByte(shade * (0.75 + 0.2 * stain)), toByte(shade * (0.68 + 0.15 * stain)),
                 toByte(shade * (0.55 + 0.05 * stain)), 255};
  };
  return heightField(cols, rows, size, height, colour);
}

Mesh makeBlob(const GenerateOptions& o) {
  // Lat-long sphere with `rings` latitude circles of `segments` vertices plus two poles:
  // 2 * segments * rings triangles.
  std::uint64_t rings = 0, segments = 0;
  closestProduct(o.triangles, 2.0, 3, rings, segments);  // segments ~ 2 rings
  rings = std::max<std::uint64_t>(rings, 2);
  const double radius = 100.0;
  const std::uint64_t seed = o.seed;
  Mesh m;
  const std::uint64_t nv = rings * segments + 2;
  m.positions.resize(nv);
  m.colors.resize(nv);
  auto place = [&](std::size_t i, double ux, double uy, double uz) {
    const double d = fbm(seed, ux * 1.5 + 7.0, uy * 1.5 + 7.0, uz * 1.5 + 7.0, 5);
    const double r = radius * (1.0 + 0.35 * d);
    m.positions[i] = {static_cast<float>(ux * r), static_cast<float>(uy * r), static_cast<float>(uz * r)};
    const double t = std::clamp(0.5 + d, 0.0, 1.0);
    m.colors[i] = {toByte(0.55 + 0.4 * t), toByte(0.4 + 0.3 * t), toByte(0.3 + 0.2 * t), 255};
  };
  place(0, 0, 0, 1);
  place(nv - 1, 0, 0, -1);
  for (std::uint64_t r = 0; r < rings; ++r) {
    const double theta = std::numbers::pi * static_cast<double>(r + 1) / static_cast<double>(rings + 1);
    const double st = std::sin(theta), ct = std::cos(theta);
    for (std::uint64_t s = 0; s < segments; ++s) {
      const double phi = 2.0 * std::numbers::pi * static_cast<double>(s) / static_cast<double>(segments);
      place(1 + r * segments + s, st * std::cos(phi), st * std::sin(phi), ct);
    }
  }
  auto ring = [&](std::uint64_t r, std::uint64_t s) {
    return static_cast<std::uint32_t>(1 + r * segments + (s % segments));
  };
  const auto south = static_cast<std::uint32_t>(nv - 1);
  m.triangles.reserve(2 * segments * rings);
  for (std::uint64_t s = 0; s < segments; ++s) m.triangles.push_back({0, ring(0, s), ring(0, s + 1)});
  for (std::uint64_t r = 0; r + 1 < rings; ++r) {
    for (std::uint64_t s = 0; s < segments; ++s) {
      m.triangles.push_back({ring(r, s), ring(r + 1, s), ring(r + 1, s + 1)});
      m.triangles.push_back({ring(r, s), ring(r + 1, s + 1), ring(r, s + 1)});
    }
  }
  for (std::uint64_t s = 0; s < segments; ++s)
    m.triangles.push_back({south, ring(rings - 1, s + 1), ring(rings - 1, s)});
  return m;
}

// Buffered writer over stdio that remembers the first failure.
class FileWriter {
 public:
  FileWriter(const std::filesystem::path& file) : name_(file.string()), f_(std::fopen(file.c_str(), "wb")) {
    if (f_ == nullptr) status_ = protocol::ioError(name_ + ": cannot create: " + std::strerror(errno));
    buffer_.reserve(kBuffer);
  }
  ~FileWriter() {
    if (f_ != nullptr) std::fclose(f_);
  }
  void append(const void* data, std::size_t n) {
    const char* p = static_cast<const char*>(data);
    buffer_.insert(buffer_.end(), p, p + n);
    if (buffer_.size() >= kBuffer) flush();
  }
  void append(std::string_view s) { append(s.data(), s.size()); }
  Status close() {
    flush();
    if (f_ != nullptr) {
      if (std::fclose(f_) != 0 && status_.isOk())
        status_ = protocol::ioError(name_ + ": write failed: " + std::strerror(errno));
      f_ = nullptr;
    }
    return status_;
  }

 private:
  static constexpr std::size_t kBuffer = 1 << 20;
  void flush() {
    if (f_ != nullptr && !buffer_.empty() && status_.isOk() &&
        std::fwrite(buffer_.data(), 1, buffer_.size(), f_) != buffer_.size()) {
      status_ = protocol::ioError(name_ + ": write failed: " + std::strerror(errno));
    }
    buffer_.clear();
  }
  std::string name_;
  std::FILE* f_;
  Status status_;
  std::vector<char> buffer_;
};

}  // namespace

StatusOr<Mesh> generateMesh(const GenerateOptions& options) {
  if (options.kind == "calibration") {  // fixed dimensions (calibration.h); --triangles is not used
    Mesh mesh = makeCalibrationSolid();
    mesh.origin = options.origin;
    return mesh;
  }
  if (options.triangles < 2 || options.triangles > kMaxTriangles) {
    return protocol::invalidArgument("generate: --triangles " + std::to_string(options.triangles) +
                                     " out of range (2 .. " + std::to_string(kMaxTriangles) + ")");
  }
  Mesh mesh;
  if (options.kind == "grid") mesh = makeGrid(options);
  else if (options.kind == "relief") mesh = makeRelief(options);
  else if (options.kind == "blob") mesh = makeBlob(options);
  else if (options.kind == "temple") mesh = makeTemple(options);
  else
    return protocol::invalidArgument("generate: unknown kind '" + options.kind +
                                     "' (relief, blob, grid, temple or calibration)");
  mesh.origin = options.origin;
  return mesh;
}

Status writePly(const Mesh& mesh, const std::filesystem::path& file, const std::vector<std::string>& comments) {
  FileWriter out(file);
  const bool world_double = mesh.origin != Vec3d{0, 0, 0};
  std::string header = "ply\nformat binary_little_endian 1.0\ncomment patina-bake generate\n";
  for (const std::string& comment : comments) header.append("comment ").append(comment).append("\n");
  header += "element vertex " + std::to_string(mesh.vertexCount()) + "\n";
  const char* ptype = world_double ? "double" : "float";
  for (const char* axis : {"x", "y", "z"}) header += std::string("property ") + ptype + " " + axis + "\n";
  if (mesh.hasNormals()) header += "property float nx\nproperty float ny\nproperty float nz\n";
  if (mesh.hasColors())
    header += "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty uchar alpha\n";
  header +=
      "element face " + std::to_string(mesh.triangleCount()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  out.append(header);
  char record[64];
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i) {
    std::size_t n = 0;
    const Vec3f& p = mesh.positions[i];
    if (world_double) {
      for (int k = 0; k < 3; ++k) {
        const double w = mesh.origin[k] + p[k];
        std::memcpy(record + n, &w, 8);
        n += 8;
      }
    } else {
      std::memcpy(record, p.data(), 12);
      n = 12;
    }
    if (mesh.hasNormals()) {
      std::memcpy(record + n, mesh.normals[i].data(), 12);
      n += 12;
    }
    if (mesh.hasColors()) {
      std::memcpy(record + n, mesh.colors[i].data(), 4);
      n += 4;
    }
    out.append(record, n);
  }
  for (const Triangle& t : mesh.triangles) {
    record[0] = 3;
    std::memcpy(record + 1, t.data(), 12);
    out.append(record, 13);
  }
  return out.close();
}

Status writeObj(const Mesh& mesh, const std::filesystem::path& file) {
  FileWriter out(file);
  out.append("# patina-bake generate\n");
  char line[128];
  const bool offset = mesh.origin != Vec3d{0, 0, 0};
  for (const Vec3f& p : mesh.positions) {
    char* e = line;
    *e++ = 'v';
    for (int k = 0; k < 3; ++k) {
      *e++ = ' ';
      e = offset ? std::to_chars(e, line + sizeof line, mesh.origin[k] + p[k]).ptr
                 : std::to_chars(e, line + sizeof line, p[k]).ptr;
    }
    *e++ = '\n';
    out.append(line, static_cast<std::size_t>(e - line));
  }
  for (const Triangle& t : mesh.triangles) {
    char* e = line;
    *e++ = 'f';
    for (int k = 0; k < 3; ++k) {
      *e++ = ' ';
      e = std::to_chars(e, line + sizeof line, t[k] + std::uint64_t{1}).ptr;
    }
    *e++ = '\n';
    out.append(line, static_cast<std::size_t>(e - line));
  }
  return out.close();
}

}  // namespace patina::bake
