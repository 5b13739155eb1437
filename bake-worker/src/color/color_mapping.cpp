#include "color/color_mapping.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>

namespace patina::bake::color {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Sample {
  std::uint32_t point;
  float weight;  // for the report only (the blend itself uses the double weight)
  Rgb color;
};

// The nearest depth of any point inside any camera's frustum: the depth mask's normaliser, so
// that (z_near / z)^2 stays in (0, 1] over the whole image set (§3.4.2).
double nearestDepth(std::span<const Vec3f> positions, const std::vector<MeshCamera>& cameras, int threads) {
  double best = std::numeric_limits<double>::infinity();
  std::mutex mutex;
  for (const MeshCamera& camera : cameras) {
    parallelFor(positions.size(), threads, [&](std::size_t begin, std::size_t end) {
      double local = std::numeric_limits<double>::infinity();
      for (std::size_t i = begin; i < end; ++i) {
        const auto pc = camera.toCamera(positions[i]);
        if (!(pc[2] > 0)) continue;
        const auto uv = camera.undistortedPixel(pc);
        if (uv[0] < 0 || uv[1] < 0 || uv[0] > camera.width() || uv[1] > camera.height()) continue;
        local = std::min(local, pc[2]);
      }
      std::lock_guard<std::mutex> lock(mutex);
      best = std::min(best, local);
    });
  }
  return best;
}

}  // namespace

nlohmann::json ImageQuality::toJson() const {
  nlohmann::json out = {{"image", image},           {"points", points},
          {"meanWeight", mean_weight}, {"minWeight", min_weight},
          {"maxWeight", max_weight},   {"weightScale", weight_scale},
          {"coherenceDeltaE", coherence}, {"flagged", flagged},
          {"seconds", seconds}};
  if (correction) out["correction"] = correction->toJson();
  return out;
}

nlohmann::json ColorMapping::toJson() const {
  nlohmann::json images_json = nlohmann::json::array();
  for (const ImageQuality& q : images) images_json.push_back(q.toJson());
  return {{"points", colors.size()},
          {"coveredPoints", covered_points},
          {"uncoveredPoints", colors.size() - covered_points},
          {"secondsMasks", seconds_masks},
          {"secondsDecode", seconds_decode},
          {"secondsUndistort", seconds_undistort},
          {"secondsRaycast", seconds_raycast},
          {"secondsWeights", seconds_weights},
          {"secondsBlend", seconds_blend},
          {"secondsReport", seconds_report},
          {"images", images_json}};
}

protocol::StatusOr<ColorMapping> mapPhotoColors(const RayScene& scene, const Vec3d& origin,
                                                std::span<const Vec3f> positions,
                                                std::span<const Vec3f> normals,
                                                const std::vector<ColorPhoto>& photos,
                                                const ColorMappingOptions& options) {
  const std::size_t n = positions.size();
  const bool have_normals = normals.size() == n;
  std::vector<MeshCamera> cameras;
  for (const ColorPhoto& photo : photos) cameras.emplace_back(photo.camera, origin);

  ColorMapping result;
  result.z_near = nearestDepth(positions, cameras, options.threads);
  std::vector<WeightedMean> blend(n);
  std::vector<double> best_weight;
  if (options.mode == BlendMode::kBestSingle) best_weight.assign(n, 0.0);
  result.colors.assign(n, Rgb{0, 0, 0});
  std::vector<std::uint16_t> count(n, 0);
  std::vector<std::vector<Sample>> samples(photos.size());

  for (std::size_t k = 0; k < photos.size(); ++k) {
    if (options.cancelled && options.cancelled()) return protocol::failedPrecondition("bake cancelled");
    const ColorPhoto& photo = photos[k];
    const MeshCamera& camera = cameras[k];
    ImageQuality quality;
    quality.image = photo.camera.image;
    quality.weight_scale = photo.weight_scale;
    const auto t_image = Clock::now();
    if (photo.weight_scale <= 0 || !std::isfinite(result.z_near)) {
      result.images.push_back(quality);
      continue;
    }

    // --- masks: one photo, its maps and its weight mask (§3.4) ---
    auto t0 = Clock::now();
    PATINA_ASSIGN_OR_RETURN(PhotoImage image, readPhoto(photo.file));
    if (photo.correction) {
      ColorCorrection accepted;
      accepted.matrix = *photo.correction;
      for (std::size_t i = 0; i < image.pixelCount(); ++i) {
        const Rgb c = applyColorCorrection(accepted, {image.rgb[i * 3], image.rgb[i * 3 + 1], image.rgb[i * 3 + 2]});
        for (std::size_t ch = 0; ch < 3; ++ch) image.rgb[i * 3 + ch] = std::max(0.0f, c[ch]);
      }
    }
    result.seconds_decode += secondsSince(t0);
    if (image.width != photo.camera.width || image.height != photo.camera.height) {
      return protocol::invalidArgument(
          photo.file.filename().string() + ": photo is " + std::to_string(image.width) + "x" +
          std::to_string(image.height) + " but camera " + std::to_string(k) + " (" +
          photo.camera.image + ") is " + std::to_string(photo.camera.width) + "x" +
          std::to_string(photo.camera.height));
    }
    auto t_phase = Clock::now();
    const UndistortedPhoto undistorted = undistortPhoto(image, camera, options.threads);
    image = PhotoImage{};  // release the decoded photo early
    result.seconds_undistort += secondsSince(t_phase);
    t_phase = Clock::now();
    const ViewMaps maps = renderViewMaps(scene, camera, options.threads);
    result.seconds_raycast += secondsSince(t_phase);
    t_phase = Clock::now();
    std::vector<double> weights = computeWeightMap(maps, undistorted, result.z_near, options.masks, options.threads);
    result.seconds_weights += secondsSince(t_phase);
    if (photo.weight_scale != 1.0) {
      for (double& w : weights) w *= photo.weight_scale;
    }
    result.seconds_masks += secondsSince(t0);

    // --- blend: project every point, test visibility, sample, accumulate (§3.5) ---
    t0 = Clock::now();
    const int w = camera.width(), h = camera.height();
    const double f = 0.5 * (camera.fx() + camera.fy());
    const Vec3f c = camera.center();
    std::mutex samples_mutex;
    parallelFor(n, options.threads, [&](std::size_t begin, std::size_t end) {
      std::vector<Sample> local;
      for (std::size_t i = begin; i < end; ++i) {
        const Vec3f& p = positions[i];
        const auto pc = camera.toCamera(p);
        const double z = pc[2];
        if (!(z > 0)) continue;
        const auto uv = camera.undistortedPixel(pc);
        if (!(uv[0] >= 0 && uv[1] >= 0 && uv[0] <= w && uv[1] <= h)) continue;
        // View angle from the point's normal: back-facing points are not seen (§3.7).
        double tan_theta = 0;
        if (have_normals) {
          const double vx = c[0] - p[0], vy = c[1] - p[1], vz = c[2] - p[2];
          const double len = std::sqrt(vx * vx + vy * vy + vz * vz);
          const Vec3f& nn = normals[i];
          const double cosine = (nn[0] * vx + nn[1] * vy + nn[2] * vz) / len;
          if (!(cosine > 0)) continue;
          tan_theta = std::min(20.0, std::sqrt(std::max(0.0, 1 - cosine * cosine)) / cosine);
        }
        const double tolerance = z * (options.depth_tolerance + 2.0 * tan_theta / f);
        // The 2x2 pixels around the point: any nearer surface hides it; pixels of a farther
        // surface (across a silhouette) do not contribute to its sample.
        const double fu = std::clamp(uv[0] - 0.5, 0.0, w - 1.0), fv = std::clamp(uv[1] - 0.5, 0.0, h - 1.0);
        const int x0 = static_cast<int>(fu), y0 = static_cast<int>(fv);
        const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
        const double ax = fu - x0, ay = fv - y0;
        const int xs[4] = {x0, x1, x0, x1}, ys[4] = {y0, y0, y1, y1};
        const double bw[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
        bool hidden = false;
        double weight = 0, bsum = 0;
        std::array<double, 3> color{0, 0, 0};
        for (int q = 0; q < 4; ++q) {
          const std::size_t pix = static_cast<std::size_t>(ys[q]) * static_cast<std::size_t>(w) + static_cast<std::size_t>(xs[q]);
          const double zq = maps.depth[pix];
          if (!std::isfinite(zq)) continue;
          if (zq < z - tolerance) {
            hidden = true;
            break;
          }
          if (zq > z + tolerance) continue;
          const double wq = bw[q] * weights[pix];
          bsum += bw[q];
          weight += wq;
          for (int ch = 0; ch < 3; ++ch) color[ch] += wq * undistorted.rgb[pix * 3 + static_cast<std::size_t>(ch)];
        }
        if (hidden || !(weight > 0) || !(bsum > 0)) continue;
        const Rgb sample{static_cast<float>(color[0] / weight), static_cast<float>(color[1] / weight),
                         static_cast<float>(color[2] / weight)};
        const double sample_weight = weight / bsum;  // bilinear weight, renormalised over used pixels
        if (options.mode == BlendMode::kBestSingle) {
          if (sample_weight > best_weight[i]) {
            best_weight[i] = sample_weight;
            result.colors[i] = sample;
          }
        } else {
          blend[i].add(sample_weight, sample);
        }
        if (count[i] < 0xffff) ++count[i];
        local.push_back({static_cast<std::uint32_t>(i), static_cast<float>(sample_weight), sample});
      }
      std::lock_guard<std::mutex> lock(samples_mutex);
      samples[k].insert(samples[k].end(), local.begin(), local.end());
    });
    result.seconds_blend += secondsSince(t0);
    quality.seconds = secondsSince(t_image);
    result.images.push_back(quality);
    if (options.on_progress) options.on_progress(static_cast<double>(k + 1) / static_cast<double>(photos.size()));
  }

  // --- results and the per-image quality report (§3.6) ---
  const auto t_report = Clock::now();
  result.coverage.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    result.coverage[i] = static_cast<std::uint8_t>(std::min<std::uint16_t>(count[i], 255));
    if (count[i] == 0) {
      result.colors[i] = Rgb{0, 0, 0};
      continue;
    }
    ++result.covered_points;
    if (options.mode == BlendMode::kWeightedMean) {
      result.colors[i] = {static_cast<float>(blend[i].mean[0]), static_cast<float>(blend[i].mean[1]),
                          static_cast<float>(blend[i].mean[2])};
    }
  }
  std::vector<Lab> blended_lab(n);
  parallelFor(n, options.threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      if (count[i]) blended_lab[i] = linearRgbToLab(result.colors[i]);
    }
  });
  std::vector<double> coherences;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    ImageQuality& q = result.images[k];
    if (samples[k].empty()) continue;
    double total = 0, weighted_error = 0;
    q.min_weight = std::numeric_limits<double>::infinity();
    for (const Sample& s : samples[k]) {
      total += s.weight;
      q.min_weight = std::min(q.min_weight, static_cast<double>(s.weight));
      q.max_weight = std::max(q.max_weight, static_cast<double>(s.weight));
      weighted_error += s.weight * deltaE76(linearRgbToLab(s.color), blended_lab[s.point]);
    }
    q.points = samples[k].size();
    q.mean_weight = total / static_cast<double>(q.points);
    q.coherence = total > 0 ? weighted_error / total : 0;
    coherences.push_back(q.coherence);
  }
  if (!coherences.empty()) {
    std::vector<double> sorted = coherences;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    const double median = sorted[sorted.size() / 2];
    for (std::size_t k = 0; k < result.images.size(); ++k) {
      ImageQuality& q = result.images[k];
      q.flagged = q.points > 0 && q.coherence > options.coherence_threshold && q.coherence > 2 * median;
      if (!q.flagged) continue;
      std::vector<Rgb> source, target;
      std::vector<double> weight;
      for (const Sample& s : samples[k]) {
        source.push_back(s.color);
        target.push_back(result.colors[s.point]);
        weight.push_back(s.weight);
      }
      q.correction = proposeColorCorrection(source, target, weight);
    }
  }
  result.seconds_report = secondsSince(t_report);
  return result;
}

}  // namespace patina::bake::color
