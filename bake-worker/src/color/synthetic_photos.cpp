#include "color/synthetic_photos.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>

#include "color/view_maps.h"

namespace patina::bake::color {
namespace {

Vec3f sub(const Vec3f& a, const Vec3f& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3f cross(const Vec3f& a, const Vec3f& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
float dot(const Vec3f& a, const Vec3f& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Vec3f normalized(const Vec3f& a) {
  const float l = std::sqrt(dot(a, a));
  return l > 0 ? Vec3f{a[0] / l, a[1] / l, a[2] / l} : Vec3f{0, 0, 0};
}

void computeNormals(Mesh& mesh) {
  mesh.normals.assign(mesh.positions.size(), Vec3f{0, 0, 0});
  for (const Triangle& t : mesh.triangles) {
    const Vec3f n =
        cross(sub(mesh.positions[t[1]], mesh.positions[t[0]]), sub(mesh.positions[t[2]], mesh.positions[t[0]]));
    for (std::uint32_t v : t) {
      for (int c = 0; c < 3; ++c) mesh.normals[v][c] += n[c];
    }
  }
  for (Vec3f& n : mesh.normals) n = normalized(n);
}

Rgb sampleTexture(const PhotoImage& texture, float s, float t) {
  // OBJ texture coordinates: origin at the bottom-left of the image; wrap.
  s -= std::floor(s);
  t -= std::floor(t);
  const double u = s * texture.width, v = (1.0 - t) * texture.height;
  const double fu = std::clamp(u - 0.5, 0.0, texture.width - 1.0), fv = std::clamp(v - 0.5, 0.0, texture.height - 1.0);
  const int x0 = static_cast<int>(fu), y0 = static_cast<int>(fv);
  const int x1 = std::min(x0 + 1, texture.width - 1), y1 = std::min(y0 + 1, texture.height - 1);
  const float ax = static_cast<float>(fu - x0), ay = static_cast<float>(fv - y0);
  Rgb out;
  for (int c = 0; c < 3; ++c) {
    auto at = [&](int x, int y) {
      return texture
          .rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(texture.width) + static_cast<std::size_t>(x)) *
                   3 +
               static_cast<std::size_t>(c)];
    };
    const float top = at(x0, y0) + ax * (at(x1, y0) - at(x0, y0));
    const float bottom = at(x0, y1) + ax * (at(x1, y1) - at(x0, y1));
    out[static_cast<std::size_t>(c)] = top + ay * (bottom - top);
  }
  return out;
}

void gaussianBlur(std::vector<float>& rgb, int width, int height, double sigma) {
  const int radius = static_cast<int>(std::ceil(3 * sigma));
  std::vector<float> kernel(static_cast<std::size_t>(2 * radius + 1));
  float total = 0;
  for (int i = -radius; i <= radius; ++i) {
    kernel[static_cast<std::size_t>(i + radius)] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
    total += kernel[static_cast<std::size_t>(i + radius)];
  }
  for (float& k : kernel) k /= total;
  std::vector<float> tmp(rgb.size());
  auto idx = [width](int x, int y, int c) {
    return (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)) * 3 +
           static_cast<std::size_t>(c);
  };
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) {
        float s = 0;
        for (int i = -radius; i <= radius; ++i)
          s += kernel[static_cast<std::size_t>(i + radius)] * rgb[idx(std::clamp(x + i, 0, width - 1), y, c)];
        tmp[idx(x, y, c)] = s;
      }
    }
  }
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      for (int c = 0; c < 3; ++c) {
        float s = 0;
        for (int i = -radius; i <= radius; ++i)
          s += kernel[static_cast<std::size_t>(i + radius)] * tmp[idx(x, std::clamp(y + i, 0, height - 1), c)];
        rgb[idx(x, y, c)] = s;
      }
    }
  }
}

// The smallest box around the mesh's vertices: {lo, hi}.
std::array<Vec3f, 2> bounds(const Mesh& mesh) {
  Vec3f lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(), std::numeric_limits<float>::max()};
  Vec3f hi{-lo[0], -lo[1], -lo[2]};
  for (const Vec3f& p : mesh.positions) {
    for (int c = 0; c < 3; ++c) {
      lo[c] = std::min(lo[c], p[c]);
      hi[c] = std::max(hi[c], p[c]);
    }
  }
  return {lo, hi};
}

bool parseFloat(std::string_view token, float& out) {
  auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
  return ec == std::errc() && std::isfinite(out);
}

}  // namespace

Rgb TexturedMesh::albedo(std::uint32_t triangle, float u, float v) const {
  const Triangle& t = mesh.triangles[triangle];
  const float w0 = 1 - u - v;
  if (corner_uv.empty()) {
    const Vec3f& a = mesh.positions[t[0]];
    const Vec3f& b = mesh.positions[t[1]];
    const Vec3f& c = mesh.positions[t[2]];
    return reliefAlbedo(w0 * a[0] + u * b[0] + v * c[0], w0 * a[1] + u * b[1] + v * c[1]);
  }
  const auto& a = corner_uv[3 * static_cast<std::size_t>(triangle)];
  const auto& b = corner_uv[3 * static_cast<std::size_t>(triangle) + 1];
  const auto& c = corner_uv[3 * static_cast<std::size_t>(triangle) + 2];
  return sampleTexture(texture, w0 * a[0] + u * b[0] + v * c[0], w0 * a[1] + u * b[1] + v * c[1]);
}

protocol::StatusOr<TexturedMesh> loadTexturedObj(const std::filesystem::path& obj,
                                                 const std::filesystem::path& texture_file) {
  std::ifstream in(obj);
  if (!in) return protocol::notFound(obj.string() + ": not found");
  TexturedMesh out;
  PATINA_ASSIGN_OR_RETURN(out.texture, readPhoto(texture_file));
  std::vector<std::array<float, 2>> uvs;
  std::vector<int> first_uv;  // per vertex, the first texture coordinate a face gives it
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    std::istringstream s(line);
    std::string tag;
    s >> tag;
    const std::string at = obj.filename().string() + ": line " + std::to_string(number);
    if (tag == "v") {
      std::string x, y, z;
      s >> x >> y >> z;
      Vec3f p;
      if (!parseFloat(x, p[0]) || !parseFloat(y, p[1]) || !parseFloat(z, p[2])) {
        return protocol::invalidArgument(at + ": bad vertex");
      }
      out.mesh.positions.push_back(p);
      first_uv.push_back(-1);
    } else if (tag == "vt") {
      std::string a, b;
      s >> a >> b;
      std::array<float, 2> uv;
      if (!parseFloat(a, uv[0]) || !parseFloat(b, uv[1]))
        return protocol::invalidArgument(at + ": bad texture coordinate");
      uvs.push_back(uv);
    } else if (tag == "f") {
      std::vector<std::pair<std::uint32_t, int>> corners;
      std::string corner;
      while (s >> corner) {
        const std::size_t slash = corner.find('/');
        long long vi = 0, ti = 0;
        auto r1 =
            std::from_chars(corner.data(), corner.data() + (slash == std::string::npos ? corner.size() : slash), vi);
        if (r1.ec != std::errc() || slash == std::string::npos)
          return protocol::invalidArgument(at + ": face corner needs v/vt");
        const std::size_t end = corner.find('/', slash + 1);
        auto r2 = std::from_chars(corner.data() + slash + 1,
                                  corner.data() + (end == std::string::npos ? corner.size() : end), ti);
        if (r2.ec != std::errc()) return protocol::invalidArgument(at + ": face corner needs v/vt");
        vi = vi < 0 ? static_cast<long long>(out.mesh.positions.size()) + vi : vi - 1;
        ti = ti < 0 ? static_cast<long long>(uvs.size()) + ti : ti - 1;
        if (vi < 0 || vi >= static_cast<long long>(out.mesh.positions.size()) || ti < 0 ||
            ti >= static_cast<long long>(uvs.size())) {
          return protocol::invalidArgument(at + ": index out of range");
        }
        corners.emplace_back(static_cast<std::uint32_t>(vi), static_cast<int>(ti));
      }
      for (std::size_t k = 1; k + 1 < corners.size(); ++k) {
        const std::pair<std::uint32_t, int> tri[3] = {corners[0], corners[k], corners[k + 1]};
        out.mesh.triangles.push_back({tri[0].first, tri[1].first, tri[2].first});
        for (const auto& [v, t] : tri) {
          out.corner_uv.push_back(uvs[static_cast<std::size_t>(t)]);
          if (first_uv[v] < 0) first_uv[v] = t;
        }
      }
    }
  }
  if (out.mesh.triangles.empty()) return protocol::invalidArgument(obj.string() + ": no faces");
  computeNormals(out.mesh);
  out.truth.resize(out.mesh.positions.size(), Rgb{0, 0, 0});
  for (std::size_t v = 0; v < first_uv.size(); ++v) {
    if (first_uv[v] >= 0) {
      const auto& uv = uvs[static_cast<std::size_t>(first_uv[v])];
      out.truth[v] = sampleTexture(out.texture, uv[0], uv[1]);
    }
  }
  return out;
}

Rgb reliefAlbedo(float x, float y) {
  const bool odd =
      (static_cast<int>(std::floor((x + 0.5f) * 6)) + static_cast<int>(std::floor((y + 0.5f) * 6))) % 2 != 0;
  const Rgb base = odd ? Rgb{0.55f, 0.25f, 0.10f} : Rgb{0.10f, 0.30f, 0.50f};
  const float shade = 0.75f + 0.25f * std::sin(9.0f * x + 3.0f * y);
  return {base[0] * shade, base[1] * shade, base[2] * shade};
}

TexturedMesh makeTexturedRelief(int side) {
  TexturedMesh out;
  side = std::max(side, 2);
  for (int j = 0; j < side; ++j) {
    for (int i = 0; i < side; ++i) {
      const float x = -0.5f + static_cast<float>(i) / static_cast<float>(side - 1);
      const float y = -0.5f + static_cast<float>(j) / static_cast<float>(side - 1);
      const float bump = 0.25f * std::exp(-((x - 0.15f) * (x - 0.15f) + (y + 0.1f) * (y + 0.1f)) / 0.008f);
      const float z = 0.04f * std::sin(9.4f * x) * std::cos(6.3f * y) + bump;
      out.mesh.positions.push_back({x, y, z});
      out.truth.push_back(reliefAlbedo(x, y));
    }
  }
  const auto s = static_cast<std::uint32_t>(side);
  for (std::uint32_t j = 0; j + 1 < s; ++j) {
    for (std::uint32_t i = 0; i + 1 < s; ++i) {
      const std::uint32_t a = j * s + i, b = a + 1, c = a + s, d = c + 1;
      out.mesh.triangles.push_back({a, b, d});
      out.mesh.triangles.push_back({a, d, c});
    }
  }
  computeNormals(out.mesh);
  return out;
}

std::vector<SyntheticShot> orbitShots(const Mesh& mesh, int count, int width, int height, const Vec3f& up_axis,
                                      double elevation_deg, double distance, double k1, double k2, std::uint64_t seed) {
  const auto [lo, hi] = bounds(mesh);
  const Vec3f centre{(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  const float radius = 0.5f * std::sqrt(dot(sub(hi, lo), sub(hi, lo)));
  const Vec3f up = normalized(up_axis);
  // Two horizontal axes perpendicular to `up`.
  Vec3f a = std::abs(up[0]) < 0.9f ? Vec3f{1, 0, 0} : Vec3f{0, 1, 0};
  a = normalized(sub(a, Vec3f{up[0] * dot(a, up), up[1] * dot(a, up), up[2] * dot(a, up)}));
  const Vec3f b = cross(up, a);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-1, 1);
  std::vector<SyntheticShot> shots;
  const double tan_half = 1.05 * radius / (distance * radius) / std::sqrt(1 - 1.0 / (distance * distance));
  for (int i = 0; i < count; ++i) {
    const double azimuth = 2 * std::numbers::pi * i / count + 0.2 * jitter(rng);
    const double elevation = (elevation_deg + (i % 3 - 1) * 18.0) * std::numbers::pi / 180;
    Vec3f dir;
    for (int c = 0; c < 3; ++c) {
      dir[c] = static_cast<float>(std::cos(elevation) * (std::cos(azimuth) * a[c] + std::sin(azimuth) * b[c]) +
                                  std::sin(elevation) * up[c]);
    }
    const double d = distance * radius * (1 + 0.1 * jitter(rng));
    const Vec3f eye{static_cast<float>(centre[0] + d * dir[0]), static_cast<float>(centre[1] + d * dir[1]),
                    static_cast<float>(centre[2] + d * dir[2])};
    const Vec3f forward = normalized(sub(centre, eye));
    const Vec3f right = normalized(cross(forward, up));
    const Vec3f down = cross(forward, right);
    SyntheticShot shot;
    protocol::Camera& cam = shot.camera;
    cam.image = "shot_" + std::to_string(i) + ".png";
    cam.width = width;
    cam.height = height;
    cam.fx = cam.fy = 0.5 * std::min(width, height) / tan_half;
    cam.cx = width / 2.0 + 3.5;
    cam.cy = height / 2.0 - 2.25;
    cam.k1 = k1;
    cam.k2 = k2;
    cam.rotation = {right[0], right[1], right[2], down[0], down[1], down[2], forward[0], forward[1], forward[2]};
    for (int r = 0; r < 3; ++r) {
      cam.translation[static_cast<std::size_t>(r)] =
          -(cam.rotation[3 * r] * eye[0] + cam.rotation[3 * r + 1] * eye[1] + cam.rotation[3 * r + 2] * eye[2]);
    }
    const Vec3f light_dir = normalized(
        Vec3f{static_cast<float>(jitter(rng)), static_cast<float>(jitter(rng)), static_cast<float>(jitter(rng))});
    shot.light = light_dir;
    shot.seed = seed * 1000 + static_cast<std::uint64_t>(i);
    if (i == 1) {
      shot.exposure = 1.45;
      shot.white_balance = {1.10f, 1.0f, 0.80f};
    }
    if (i == 2) shot.blur_sigma = 2.5;
    if (i == 3) shot.occluder = true;
    shots.push_back(shot);
  }
  return shots;
}

void lightUnevenly(std::vector<SyntheticShot>& shots, const Mesh& mesh, const std::vector<std::size_t>& close_ups,
                   double close_factor, std::uint64_t seed) {
  const auto [lo, hi] = bounds(mesh);
  const Vec3f centre{(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  for (std::size_t i = 0; i < shots.size(); ++i) {
    SyntheticShot& shot = shots[i];
    shot.exposure = std::exp(std::log(0.6) + unit(rng) * (std::log(1.6) - std::log(0.6)));
    for (int c = 0; c < 3; ++c) shot.white_balance[c] = static_cast<float>(0.85 + 0.3 * unit(rng));
    shot.light = normalized(Vec3f{static_cast<float>(2 * unit(rng) - 1), static_cast<float>(2 * unit(rng) - 1),
                                  static_cast<float>(2 * unit(rng) - 1)});
    shot.light_strength = 0.35;
    if (std::find(close_ups.begin(), close_ups.end(), i) == close_ups.end()) continue;
    protocol::Camera& cam = shot.camera;
    const auto& r = cam.rotation;
    // Centre C = -R^T t; moved toward the mesh's centre; t = -R C.
    std::array<double, 3> eye{};
    for (int c = 0; c < 3; ++c) {
      eye[static_cast<std::size_t>(c)] = -(r[static_cast<std::size_t>(c)] * cam.translation[0] +
                                           r[static_cast<std::size_t>(3 + c)] * cam.translation[1] +
                                           r[static_cast<std::size_t>(6 + c)] * cam.translation[2]);
    }
    for (int c = 0; c < 3; ++c) {
      eye[static_cast<std::size_t>(c)] = centre[c] + close_factor * (eye[static_cast<std::size_t>(c)] - centre[c]);
    }
    for (int row = 0; row < 3; ++row) {
      cam.translation[static_cast<std::size_t>(row)] =
          -(r[static_cast<std::size_t>(3 * row)] * eye[0] + r[static_cast<std::size_t>(3 * row + 1)] * eye[1] +
            r[static_cast<std::size_t>(3 * row + 2)] * eye[2]);
    }
    shot.exposure = 0.5;
    shot.light = {static_cast<float>(r[6]), static_cast<float>(r[7]), static_cast<float>(r[8])};  // from behind
  }
}

Sphere occluderSphere(const TexturedMesh& textured, const SyntheticShot& shot) {
  // A sphere a third of the way from the camera, off the optical axis.
  const protocol::Camera& cam = shot.camera;
  const MeshCamera camera(cam, textured.mesh.origin);
  const Vec3f eye = camera.center();
  const auto& rot = cam.rotation;
  const Vec3f forward{static_cast<float>(rot[6]), static_cast<float>(rot[7]), static_cast<float>(rot[8])};
  const Vec3f right{static_cast<float>(rot[0]), static_cast<float>(rot[1]), static_cast<float>(rot[2])};
  float target = 0;
  for (const Vec3f& p : textured.mesh.positions) target += dot(sub(p, eye), forward);
  target /= static_cast<float>(std::max<std::size_t>(1, textured.mesh.positions.size()));
  const float sphere_distance = target / 3;
  const float sphere_radius = sphere_distance * 0.12f;
  return {{eye[0] + sphere_distance * forward[0] + 0.8f * sphere_radius * right[0],
           eye[1] + sphere_distance * forward[1] + 0.8f * sphere_radius * right[1],
           eye[2] + sphere_distance * forward[2] + 0.8f * sphere_radius * right[2]},
          sphere_radius};
}

PhotoImage renderShot(const TexturedMesh& textured, const RayScene& scene, const SyntheticShot& shot, int threads) {
  const protocol::Camera& cam = shot.camera;
  const MeshCamera camera(cam, textured.mesh.origin);
  PhotoImage photo;
  photo.width = cam.width;
  photo.height = cam.height;
  photo.rgb.assign(photo.pixelCount() * 3, 0.0f);
  const bool stencil = shot.occluder && shot.occluder_stencil;
  if (stencil) photo.alpha.assign(photo.pixelCount(), 1.0f);
  const Vec3f eye = camera.center();
  const Sphere occluder = occluderSphere(textured, shot);
  const Vec3f sphere = occluder.centre;
  const float sphere_radius = occluder.radius;
  const Rgb background{0.04f, 0.05f, 0.06f};
  const Rgb occluder_color{0.85f, 0.08f, 0.05f};
  const std::size_t w = static_cast<std::size_t>(cam.width);
  parallelFor(static_cast<std::size_t>(cam.height), threads, [&](std::size_t row0, std::size_t row1) {
    for (std::size_t row = row0; row < row1; ++row) {
      for (std::size_t col = 0; col < w; ++col) {
        Rgb sum{0, 0, 0};
        float covered = 0;
        int samples = 0;
        const int ss = std::max(1, shot.supersample);
        for (int sy = 0; sy < ss; ++sy) {
          for (int sx = 0; sx < ss; ++sx) {
            const double u = static_cast<double>(col) + (0.5 + sx) / ss;
            const double v = static_cast<double>(row) + (0.5 + sy) / ss;
            double x = 0, y = 0;
            if (!camera.undistortPixel(u, v, x, y)) continue;
            ++samples;
            const Vec3f dir = camera.rayDirection(x, y);
            const RayHit hit = scene.intersect(eye, dir, 0.0f, std::numeric_limits<float>::infinity());
            float t_mesh = hit.hit ? hit.distance : std::numeric_limits<float>::infinity();
            if (shot.occluder) {
              const Vec3f oc = sub(eye, sphere);
              const float qa = dot(dir, dir), qb = 2 * dot(oc, dir), qc = dot(oc, oc) - sphere_radius * sphere_radius;
              const float disc = qb * qb - 4 * qa * qc;
              if (disc >= 0) {
                const float t = (-qb - std::sqrt(disc)) / (2 * qa);
                if (t > 0 && t < t_mesh) {
                  for (int c = 0; c < 3; ++c) sum[c] += occluder_color[c];
                  continue;
                }
              }
            }
            covered += 1;
            if (!hit.hit) {
              for (int c = 0; c < 3; ++c) sum[c] += background[c];
              continue;
            }
            const Rgb albedo = textured.albedo(hit.triangle, hit.u, hit.v);
            Vec3f n = hit.geometric_normal;
            if (dot(n, dir) > 0) n = {-n[0], -n[1], -n[2]};
            const float shade = 1.0f + static_cast<float>(shot.light_strength) * dot(n, shot.light);
            for (int c = 0; c < 3; ++c) sum[c] += albedo[c] * shade;
          }
        }
        const std::size_t i = row * w + col;
        if (samples == 0) continue;
        for (int c = 0; c < 3; ++c) {
          photo.rgb[i * 3 + static_cast<std::size_t>(c)] =
              sum[c] / samples * static_cast<float>(shot.exposure) * shot.white_balance[c];
        }
        if (stencil) photo.alpha[i] = covered / static_cast<float>(samples);
      }
    }
  });
  if (shot.blur_sigma > 0) gaussianBlur(photo.rgb, photo.width, photo.height, shot.blur_sigma);
  if (shot.noise_sigma > 0) {
    std::mt19937_64 rng(shot.seed);
    std::normal_distribution<float> noise(0.0f, static_cast<float>(shot.noise_sigma));
    for (float& v : photo.rgb) v = srgbToLinear(std::clamp(linearToSrgb(v) + noise(rng), 0.0f, 1.0f));
  }
  return photo;
}

protocol::StatusOr<protocol::CameraRig> writePhotoSet(const TexturedMesh& textured, const RayScene& scene,
                                                      const std::vector<SyntheticShot>& shots,
                                                      const std::filesystem::path& dir, int threads) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return protocol::ioError(dir.string() + ": " + ec.message());
  protocol::CameraRig rig;
  for (const SyntheticShot& shot : shots) {
    PATINA_RETURN_IF_ERROR(writePhoto(renderShot(textured, scene, shot, threads), dir / shot.camera.image));
    rig.cameras.push_back(shot.camera);
  }
  std::ofstream out(dir / "cameras.json");
  out << protocol::cameraRigToJson(rig).dump(2) << "\n";
  if (!out) return protocol::ioError((dir / "cameras.json").string() + ": cannot write");
  return rig;
}

}  // namespace patina::bake::color
