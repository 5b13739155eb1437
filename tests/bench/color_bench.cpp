// Colour-mapping benchmarks (issue 6; results in docs/benchmarks.md "Colour mapping"):
//   color_bench accuracy [--out-svg F]   ΔE*ab of five blends on the synthetic relief and spot sets
//   color_bench speed --triangles N --photos K --width W --height H   time per phase, peak RSS
//   color_bench david   the David-scale case (18M triangles, 60 photos 1920x2560 = 294 MP)
// Photo sets are rendered into build/bench-data/ first (not timed) and reused when present.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "color/color_mapping.h"
#include "color/synthetic_photos.h"
#include "process_cpu.h"

using namespace patina::bake;
using namespace patina::bake::color;
using patina::protocol::ColorMask;
namespace fs = std::filesystem;

namespace {

double seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

double peakRssMiB() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

std::string readFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<ColorPhoto> photoSet(const TexturedMesh& textured, const RayScene& scene, const fs::path& dir, int count,
                                 int width, int height, const Vec3f& up, double elevation, int supersample = 2) {
  if (!fs::exists(dir / "cameras.json")) {
    const auto t = std::chrono::steady_clock::now();
    auto shots = orbitShots(textured.mesh, count, width, height, up, elevation, 2.6, -0.04, 0.01, 11);
    for (SyntheticShot& shot : shots) shot.supersample = supersample;
    auto rig = writePhotoSet(textured, scene, shots, dir, 0);
    if (!rig.isOk()) {
      std::fprintf(stderr, "%s\n", rig.status().toString().c_str());
      std::exit(1);
    }
    std::fprintf(stderr, "rendered %d photos %dx%d into %s in %.1f s\n", count, width, height, dir.c_str(), seconds(t));
  }
  auto rig = patina::protocol::parsePatinaCameras(readFile(dir / "cameras.json"));
  if (!rig.isOk()) {
    std::fprintf(stderr, "%s\n", rig.status().toString().c_str());
    std::exit(1);
  }
  std::vector<ColorPhoto> photos;
  for (const auto& c : rig->cameras) photos.push_back({c, dir / c.image, 1.0, std::nullopt});
  return photos;
}

// The thesis's blend, as before issue 17: weighted mean, no harmonisation, depth mask normalised
// over the whole set (the knobs that turn the new parts off).
ColorMappingOptions thesisBlend() {
  ColorMappingOptions o;
  o.estimator = BlendEstimator::kMean;
  o.harmonize = false;
  o.depth_normalization = DepthNormalization::kSet;
  return o;
}

struct Row {
  std::string name;
  double mean = 0, p95 = 0, masks = 0, blend = 0;
};

int accuracy(const std::string& svg_path) {
  const fs::path root = fs::path(PATINA_BINARY_DIR) / "bench-data" / "color-accuracy";
  const std::vector<ColorMask> core{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder};
  const std::vector<ColorMask> full{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil,
                                    ColorMask::kFocus};
  struct Config {
    const char* name;
    std::vector<ColorMask> masks;
    BlendMode mode;
  };
  const std::vector<Config> configs{{"best single image", core, BlendMode::kBestSingle},
                                    {"plain average", {}, BlendMode::kWeightedMean},
                                    {"angle only", {ColorMask::kAngle}, BlendMode::kWeightedMean},
                                    {"core masks (angle+depth+border)", core, BlendMode::kWeightedMean},
                                    {"core + focus + stencil", full, BlendMode::kWeightedMean}};
  std::map<std::string, std::vector<Row>> tables;
  for (const std::string set : {"relief", "spot"}) {
    TexturedMesh textured;
    if (set == "relief") {
      textured = makeTexturedRelief(300);
    } else {
      const fs::path spot = fs::path(PATINA_SHARED_DATA) / "spot";
      auto loaded = loadTexturedObj(spot / "spot_triangulated.obj", spot / "spot_texture.png");
      if (!loaded.isOk()) {
        std::fprintf(stderr, "%s\n", loaded.status().toString().c_str());
        return 1;
      }
      textured = std::move(*loaded);
    }
    RayScene scene(textured.mesh);
    auto photos = photoSet(textured, scene, root / set, 8, 800, 600, set == "relief" ? Vec3f{0, 0, 1} : Vec3f{0, 1, 0},
                           set == "relief" ? 50 : 15);
    std::vector<ColorMapping> results;
    for (const Config& c : configs) {
      ColorMappingOptions options = thesisBlend();
      options.masks.masks = c.masks;
      options.mode = c.mode;
      auto m =
          mapPhotoColors(scene, textured.mesh.origin, textured.mesh.positions, textured.mesh.normals, photos, options);
      if (!m.isOk()) {
        std::fprintf(stderr, "%s\n", m.status().toString().c_str());
        return 1;
      }
      results.push_back(std::move(*m));
    }
    std::printf("\n%s: %zu vertices, %zu triangles, 8 photos 800x600\n", set.c_str(), textured.mesh.vertexCount(),
                textured.mesh.triangleCount());
    std::printf("| blend | mean ΔE*ab | p95 ΔE*ab | masks s | blend s |\n|---|---|---|---|---|\n");
    for (std::size_t k = 0; k < configs.size(); ++k) {
      std::vector<double> errors;
      for (std::size_t i = 0; i < textured.mesh.vertexCount(); ++i) {
        bool all = true;
        for (const ColorMapping& r : results) all = all && r.coverage[i] > 0;
        if (all) errors.push_back(deltaE76(results[k].colors[i], textured.truth[i]));
      }
      std::sort(errors.begin(), errors.end());
      Row row;
      row.name = configs[k].name;
      for (double e : errors) row.mean += e;
      row.mean /= static_cast<double>(std::max<std::size_t>(1, errors.size()));
      row.p95 = errors.empty() ? 0 : errors[static_cast<std::size_t>(0.95 * static_cast<double>(errors.size() - 1))];
      row.masks = results[k].seconds_masks;
      row.blend = results[k].seconds_blend;
      std::printf("| %s | %.2f | %.2f | %.2f | %.2f |\n", row.name.c_str(), row.mean, row.p95, row.masks, row.blend);
      tables[set].push_back(row);
    }
    std::printf("(%zu vertices covered by every blend)\n", [&] {
      std::size_t n = 0;
      for (std::size_t i = 0; i < textured.mesh.vertexCount(); ++i) {
        bool all = true;
        for (const ColorMapping& r : results) all = all && r.coverage[i] > 0;
        n += all;
      }
      return n;
    }());
    std::printf("quality report (core + focus + stencil):\n");
    for (const ImageQuality& q : results.back().images) {
      std::printf("  %s: points %llu, mean weight %.3f, coherence ΔE %.2f%s\n", q.image.c_str(),
                  static_cast<unsigned long long>(q.points), q.mean_weight, q.coherence, q.flagged ? "  FLAGGED" : "");
    }
  }
  if (!svg_path.empty()) {
    // Grouped bars: mean (solid) and p95 (light) ΔE per blend, one group per photo set.
    std::ofstream svg(svg_path);
    const int w = 960, h = 330, left = 60, bottom = 290;
    double top = 0;
    for (auto& [set, rows] : tables)
      for (const Row& r : rows) top = std::max(top, r.p95);
    top = std::ceil(top / 5) * 5;
    const double scale = (bottom - 30) / top;
    svg << "<svg xmlns='http://www.w3.org/2000/svg' width='" << w << "' height='" << h
        << "' font-family='sans-serif' font-size='11'>\n<rect width='100%' height='100%' fill='white'/>\n";
    svg << "<text x='" << left
        << "' y='16' font-size='13'>Colour mapping accuracy vs ground truth (ΔE*ab; dark = mean, light = p95)</text>\n";
    for (int t = 0; t <= static_cast<int>(top); t += 5) {
      const double y = bottom - t * scale;
      svg << "<line x1='" << left << "' x2='680' y1='" << y << "' y2='" << y << "' stroke='#ddd'/>"
          << "<text x='" << left - 6 << "' y='" << y + 4 << "' text-anchor='end'>" << t << "</text>\n";
    }
    const char* colours[5] = {"#8c564b", "#7f7f7f", "#1f77b4", "#2ca02c", "#d62728"};
    int group = 0;
    for (auto& [set, rows] : tables) {
      const double x0 = left + 20 + group * 320;
      for (std::size_t k = 0; k < rows.size(); ++k) {
        const double x = x0 + static_cast<double>(k) * 60;
        svg << "<rect x='" << x << "' y='" << bottom - rows[k].p95 * scale << "' width='24' height='"
            << rows[k].p95 * scale << "' fill='" << colours[k] << "' opacity='0.35'/>";
        svg << "<rect x='" << x + 24 << "' y='" << bottom - rows[k].mean * scale << "' width='24' height='"
            << rows[k].mean * scale << "' fill='" << colours[k] << "'/>\n";
      }
      svg << "<text x='" << x0 + 140 << "' y='" << bottom + 16 << "' text-anchor='middle' font-size='12'>" << set
          << "</text>\n";
      ++group;
    }
    for (std::size_t k = 0; k < configs.size(); ++k) {  // legend, one line per blend, on the right
      const int y = 50 + static_cast<int>(k) * 18;
      svg << "<rect x='700' y='" << y << "' width='10' height='10' fill='" << colours[k] << "'/><text x='716' y='"
          << y + 9 << "'>" << configs[k].name << "</text>\n";
    }
    svg << "</svg>\n";
    std::fprintf(stderr, "wrote %s\n", svg_path.c_str());
  }
  return 0;
}

// Issue 17: the robust blend, the harmonisation and the depth normalisations on an evenly lit,
// an unevenly lit (with two dark close-ups) and an occluded set (an occluder not in the mesh,
// no stencil), relief of 90,000 vertices, 8 photos 800x600; and spot evenly lit.
int robust() {
  const fs::path root = fs::path(PATINA_BINARY_DIR) / "bench-data" / "color-robust";
  const std::vector<ColorMask> full{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil,
                                    ColorMask::kFocus};
  struct Config {
    std::string name;
    ColorMappingOptions options;
  };
  std::vector<Config> configs;
  {
    ColorMappingOptions o = thesisBlend();
    o.masks.masks = {};
    configs.push_back({"plain average", o});
    o.masks.masks = full;
    configs.push_back({"thesis blend (all masks)", o});
    ColorMappingOptions r = o;
    r.estimator = BlendEstimator::kRobust;
    configs.push_back({"+ robust", r});
    ColorMappingOptions h = o;
    h.harmonize = true;
    configs.push_back({"+ harmonised", h});
    ColorMappingOptions both = r;
    both.harmonize = true;
    configs.push_back({"+ robust + harmonised, depth per set (default)", both});
    both.depth_normalization = DepthNormalization::kPhoto;
    configs.push_back({"+ robust + harmonised, depth per photo", both});
    both.depth_normalization = DepthNormalization::kCapped;
    configs.push_back({"+ robust + harmonised, depth capped", both});
  }
  for (const std::string set : {"relief-even", "relief-uneven", "relief-occluded", "spot-even"}) {
    TexturedMesh textured;
    const bool spot = set == "spot-even";
    if (!spot) {
      textured = makeTexturedRelief(300);
    } else {
      const fs::path dir = fs::path(PATINA_SHARED_DATA) / "spot";
      auto loaded = loadTexturedObj(dir / "spot_triangulated.obj", dir / "spot_texture.png");
      if (!loaded.isOk()) {
        std::fprintf(stderr, "%s\n", loaded.status().toString().c_str());
        return 1;
      }
      textured = std::move(*loaded);
    }
    RayScene scene(textured.mesh);
    std::vector<SyntheticShot> shots = orbitShots(textured.mesh, 8, 800, 600, spot ? Vec3f{0, 1, 0} : Vec3f{0, 0, 1},
                                                  spot ? 15 : 50, 2.6, -0.04, 0.01, 11);
    if (set == "relief-uneven") lightUnevenly(shots, textured.mesh, {1, 4}, 0.55, 7);
    if (set == "relief-occluded") shots[3].occluder_stencil = false;
    const fs::path dir = root / set;
    if (!fs::exists(dir / "cameras.json")) {
      auto rig = writePhotoSet(textured, scene, shots, dir, 0);
      if (!rig.isOk()) {
        std::fprintf(stderr, "%s\n", rig.status().toString().c_str());
        return 1;
      }
    }
    std::vector<ColorPhoto> photos;
    photos.reserve(shots.size());
    for (const SyntheticShot& shot : shots) photos.push_back({shot.camera, dir / shot.camera.image, 1.0, std::nullopt});
    // The occluder's region: points whose line of sight to camera 3 passes inside the sphere.
    std::vector<std::uint8_t> region(textured.mesh.vertexCount(), 0);
    if (set == "relief-occluded") {
      const Sphere sphere = occluderSphere(textured, shots[3]);
      const Vec3f eye = MeshCamera(shots[3].camera, textured.mesh.origin).center();
      for (std::size_t i = 0; i < region.size(); ++i) {
        const Vec3f& p = textured.mesh.positions[i];
        double d[3], oc[3], len2 = 0, dot = 0, dist2 = 0;
        for (int c = 0; c < 3; ++c) {
          d[c] = p[c] - eye[c];
          oc[c] = sphere.centre[c] - eye[c];
          len2 += d[c] * d[c];
          dot += oc[c] * d[c];
        }
        const double t = std::clamp(dot / len2, 0.0, 1.0);
        for (int c = 0; c < 3; ++c) dist2 += (t * d[c] - oc[c]) * (t * d[c] - oc[c]);
        region[i] = dist2 < 0.9 * sphere.radius * sphere.radius;
      }
    }
    std::vector<ColorMapping> results;
    std::vector<double> totals;
    for (const Config& c : configs) {
      const auto t = std::chrono::steady_clock::now();
      auto m = mapPhotoColors(scene, textured.mesh.origin, textured.mesh.positions, textured.mesh.normals, photos,
                              c.options);
      totals.push_back(seconds(t));
      if (!m.isOk()) {
        std::fprintf(stderr, "%s\n", m.status().toString().c_str());
        return 1;
      }
      results.push_back(std::move(*m));
    }
    // The most frontal photo alone, over the points it covers.
    std::size_t frontal = 0;
    const std::size_t up = spot ? 7 : 8;  // the camera's forward component along the world up axis
    for (std::size_t k = 0; k < photos.size(); ++k) {
      if (photos[k].camera.rotation[up] < photos[frontal].camera.rotation[up]) frontal = k;
    }
    auto single = mapPhotoColors(scene, textured.mesh.origin, textured.mesh.positions, textured.mesh.normals,
                                 {photos[frontal]}, configs[1].options);
    if (!single.isOk()) return 1;
    auto stats = [&](const ColorMapping& m, bool only_region, bool only_frontal) {
      std::vector<double> errors;
      for (std::size_t i = 0; i < textured.mesh.vertexCount(); ++i) {
        bool all = true;
        for (const ColorMapping& r : results) all = all && r.coverage[i] > 0;
        if (!all || (only_region && !region[i]) || (only_frontal && single->coverage[i] == 0)) continue;
        errors.push_back(deltaE76(m.colors[i], textured.truth[i]));
      }
      std::sort(errors.begin(), errors.end());
      double mean = 0;
      for (double e : errors) mean += e;
      mean /= static_cast<double>(std::max<std::size_t>(1, errors.size()));
      const double p95 =
          errors.empty() ? 0 : errors[static_cast<std::size_t>(0.95 * static_cast<double>(errors.size() - 1))];
      return std::array<double, 3>{mean, p95, static_cast<double>(errors.size())};
    };
    std::printf("\n%s: %zu vertices, 8 photos 800x600\n", set.c_str(), textured.mesh.vertexCount());
    std::printf("| blend | mean ΔE*ab | p95 ΔE*ab |%s vs most frontal photo | masks s | blend s | samples s | report s "
                "| total s |\n|---|---|---|%s---|---|---|---|---|---|\n",
                set == "relief-occluded" ? " occluder region mean |" : "", set == "relief-occluded" ? "---|" : "");
    for (std::size_t k = 0; k < configs.size(); ++k) {
      const auto a = stats(results[k], false, false);
      const auto f = stats(results[k], false, true);
      const ColorMapping& m = results[k];
      std::printf("| %s | %.2f | %.2f |", configs[k].name.c_str(), a[0], a[1]);
      if (set == "relief-occluded") std::printf(" %.2f |", stats(m, true, false)[0]);
      std::printf(" %.2f vs %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n", f[0], stats(*single, false, true)[0],
                  m.seconds_masks, m.seconds_blend, m.seconds_samples, m.seconds_report, totals[k]);
    }
    const auto a = stats(results[4], false, false);
    std::printf("(%.0f vertices covered by every blend; most frontal photo %s; ", a[2],
                photos[frontal].camera.image.c_str());
    if (results[4].harmonization) std::printf("harmonisation %s)\n", results[4].harmonization->dump().c_str());
    std::printf("report (default blend):\n");
    for (const ImageQuality& q : results[4].images) {
      std::printf("  %s: coherence %.2f, after harmonisation %.2f, outliers %.3f, gain %.3f %.3f %.3f%s\n",
                  q.image.c_str(), q.coherence, q.harmonised_coherence, q.outlier_fraction, q.gain[0], q.gain[1],
                  q.gain[2], q.flagged ? "  FLAGGED" : "");
    }
  }
  return 0;
}

struct SpeedCase {
  long long triangles = 1000000;
  int photos = 8, width = 2560, height = 1920;
  int supersample = 2;   // synthetic rendering only (not timed)
  bool compact = false;  // Embree COMPACT BVH (the David-scale case: ~72 B/triangle)
  bool generate_only = false;
  double cache_mb = -1;  // ColorMappingOptions::cache_bytes in MiB; < 0 keeps the default
  bool legacy = false;   // the thesis blend (the knobs that turn the issue-17 parts off)
  int compare = 0;       // > 0: this many rounds of thesis blend then default blend, one row each
};

int speedRun(const SpeedCase& c, const TexturedMesh& textured, const std::vector<ColorPhoto>& photos, bool legacy) {
  const double rss_before = peakRssMiB();
  const double cpu_before = processCpuSeconds();
  const auto t0 = std::chrono::steady_clock::now();
  RayScene scene(textured.mesh, RaySceneOptions{c.compact, 0});
  const double bvh = seconds(t0);
  ColorMappingOptions options = legacy ? thesisBlend() : ColorMappingOptions{};
  options.masks.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil,
                         ColorMask::kFocus};
  if (c.cache_mb >= 0) options.cache_bytes = static_cast<std::size_t>(c.cache_mb * 1024 * 1024);
  options.temp_dir = fs::path(PATINA_BINARY_DIR) / "bench-data";
  auto m = mapPhotoColors(scene, textured.mesh.origin, textured.mesh.positions, textured.mesh.normals, photos, options);
  if (!m.isOk()) {
    std::fprintf(stderr, "%s\n", m.status().toString().c_str());
    return 1;
  }
  const double total = seconds(t0);
  const double cpu_mapping = processCpuSeconds() - cpu_before;
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  const double megapixels = static_cast<double>(c.photos) * c.width * c.height / 1e6;
  std::printf(
      "| blend | triangles | photos | BVH s | masks s (decode / undistort / ray cast / masks) | blend s | samples s | report s | total s | covered | peak RSS MiB |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
  std::printf(
      "| %s | %zu | %d x %dx%d (%.0f MP) | %.2f | %.2f (%.2f / %.2f / %.2f / %.2f) | %.2f | %.2f | %.2f | %.2f | %llu / %zu | %.0f (%.0f before mapping) |\n",
      legacy ? "thesis" : "default", textured.mesh.triangleCount(), c.photos, c.width, c.height, megapixels, bvh,
      m->seconds_masks, m->seconds_decode, m->seconds_undistort, m->seconds_raycast, m->seconds_weights,
      m->seconds_blend, m->seconds_samples, m->seconds_report, total,
      static_cast<unsigned long long>(m->covered_points), textured.mesh.vertexCount(), peakRssMiB(), rss_before);
  std::printf("CPU time of BVH + mapping: %.1f s (wall %.1f s: %.2f cores busy)\n", cpu_mapping, total,
              cpu_mapping / total);
  std::printf("pack s %.2f; decoding itself %.2f s in the background thread (the pipeline waited %.2f s of it)\n",
              m->seconds_pack, m->seconds_decode_work, m->seconds_decode);
  std::printf("packed tiles: %s\n", m->cache.toJson().dump().c_str());
  std::printf("process CPU time (whole run incl. mesh generation): user %.1f s, sys %.1f s\n",
              usage.ru_utime.tv_sec + usage.ru_utime.tv_usec / 1e6,
              usage.ru_stime.tv_sec + usage.ru_stime.tv_usec / 1e6);
  return 0;
}

int speed(const SpeedCase& c) {
  const int side = static_cast<int>(std::lround(std::sqrt(c.triangles / 2.0))) + 1;
  const auto t_gen = std::chrono::steady_clock::now();
  TexturedMesh textured = makeTexturedRelief(side);
  std::fprintf(stderr, "relief %d^2: %zu triangles (%.1f s)\n", side, textured.mesh.triangleCount(), seconds(t_gen));
  const fs::path dir =
      fs::path(PATINA_BINARY_DIR) / "bench-data" /
      ("color-speed-" + std::to_string(side) + "-" + std::to_string(c.photos) + "x" + std::to_string(c.width) + "x" +
       std::to_string(c.height) + (c.supersample == 2 ? "" : "-ss" + std::to_string(c.supersample)));
  std::vector<ColorPhoto> photos;
  {
    RayScene scene(textured.mesh, RaySceneOptions{c.compact, 0});
    photos = photoSet(textured, scene, dir, c.photos, c.width, c.height, {0, 0, 1}, 50, c.supersample);
  }
  if (c.generate_only) return 0;
  // Only the mesh takes part in the mapping: drop the generator's ground truth before measuring.
  textured.truth = {};
  textured.truth.shrink_to_fit();
  const int rounds = std::max(1, c.compact ? 1 : c.compare);
  for (int round = 0; round < rounds; ++round) {
    for (int variant = 0; variant < (c.compare > 0 ? 2 : 1); ++variant) {
      const bool legacy = c.compare > 0 ? variant == 0 : c.legacy;
      if (int rc = speedRun(c, textured, photos, legacy); rc != 0) return rc;
    }
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  auto option = [&](const std::string& name, const std::string& fallback) {
    for (std::size_t i = 0; i + 1 < args.size(); ++i)
      if (args[i] == name) return args[i + 1];
    return fallback;
  };
  if (!args.empty() && args[0] == "accuracy") return accuracy(option("--out-svg", ""));
  if (!args.empty() && args[0] == "robust") return robust();
  auto has = [&](const std::string& name) { return std::find(args.begin(), args.end(), name) != args.end(); };
  if (!args.empty() && (args[0] == "speed" || args[0] == "david")) {
    SpeedCase c;
    if (args[0] == "david") {  // thesis Table 3.1: 18M triangles, 60 photos 1920x2560 (294 MP)
      c.triangles = 18000000;
      c.photos = 60;
      c.width = 1920;
      c.height = 2560;
      c.supersample = 1;
      c.compact = true;
    }
    c.triangles = std::stoll(option("--triangles", std::to_string(c.triangles)));
    c.photos = std::stoi(option("--photos", std::to_string(c.photos)));
    c.width = std::stoi(option("--width", std::to_string(c.width)));
    c.height = std::stoi(option("--height", std::to_string(c.height)));
    c.supersample = std::stoi(option("--supersample", std::to_string(c.supersample)));
    c.cache_mb = std::stod(option("--cache-mb", "-1"));
    c.compact = c.compact || has("--compact");
    c.generate_only = has("--generate-only");
    c.legacy = has("--legacy");
    c.compare = std::stoi(option("--compare", "0"));
    return speed(c);
  }
  std::fprintf(stderr,
               "usage: color_bench accuracy [--out-svg F]\n"
               "       color_bench robust   (issue 17: robust blend, harmonisation, depth normalisation)\n"
               "       color_bench speed [--triangles N --photos K --width W --height H --cache-mb M --compact]\n"
               "       color_bench david [same flags; defaults 18M triangles, 60 photos 1920x2560, compact BVH]\n"
               "       (--generate-only renders the photo set and stops; --supersample S for the renderer;\n"
               "        --legacy: the thesis blend; --compare R: R rounds of thesis then default blend)\n");
  return 64;
}
