#include "color/color_mapping.h"

#include <malloc.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <mutex>

namespace patina::bake::color {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Every photo's buffers (maps, undistorted pixels, masks, weights: ~60 B per pixel) are large
// enough for glibc to mmap each one and unmap it on free, so every photo faulted in and zeroed
// fresh pages: 2.4 GB for 8 photos of 5 MP, about half of the stage's wall time on a VM (perf:
// exc_page_fault + clear_page). While a mapping runs, freed blocks stay in the heap for the next
// photo's buffers of the same sizes; at the end the defaults come back and malloc_trim returns
// the memory. Nested or concurrent mappings share one scope (the first in sets, the last out
// restores). Restoring is not exact: any mallopt call turns off glibc's dynamic mmap threshold,
// so after a mapping the process keeps the static 128 KiB threshold (glibc's starting value).
class HeapReuseScope {
 public:
  HeapReuseScope() {
    if (depth_.fetch_add(1) == 0) {
      mallopt(M_MMAP_MAX, 0);
      mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
    }
  }
  ~HeapReuseScope() {
    if (depth_.fetch_sub(1) == 1) {
      mallopt(M_MMAP_MAX, 65536);  // glibc's defaults
      mallopt(M_TRIM_THRESHOLD, 128 * 1024);
      malloc_trim(0);
    }
  }
  HeapReuseScope(const HeapReuseScope&) = delete;
  HeapReuseScope& operator=(const HeapReuseScope&) = delete;

 private:
  static inline std::atomic<int> depth_{0};
};

// One image's sample of one point: the bilinear colour over the visible pixels of its 2x2
// footprint, weighted by the packed weight mask.
struct Sample {
  double weight = 0;
  Rgb color{0, 0, 0};
};

// The points an image may see, grouped by the packed tile that holds their 2x2 footprint (a
// counting sort, so each tile is fetched once per pass and its points are visited in order).
// Projection of point i into camera: false when it is behind, outside the frame or (with
// normals) back-facing; else its undistorted pixel, depth and tan of its view angle.
struct Projection {
  double u, v, z, tan_theta;
};

struct TileGroups {
  std::vector<std::uint32_t> tile;  // tile index per group
  std::vector<std::size_t> begin;   // group g: points[begin[g] .. begin[g + 1])
  std::vector<std::uint32_t> points;
  std::vector<Projection> projections;  // of points[j], computed once
};
inline bool project(const MeshCamera& camera, const Vec3f& p, const Vec3f* normal, Projection& out) {
  const auto pc = camera.toCamera(p);
  const double z = pc[2];
  if (!(z > 0)) return false;
  const auto uv = camera.undistortedPixel(pc);
  if (!(uv[0] >= 0 && uv[1] >= 0 && uv[0] <= camera.width() && uv[1] <= camera.height())) return false;
  // View angle from the point's normal: back-facing points are not seen (§3.7).
  double tan_theta = 0;
  if (normal) {
    const Vec3f c = camera.center();
    const double vx = c[0] - p[0], vy = c[1] - p[1], vz = c[2] - p[2];
    const double len = std::sqrt(vx * vx + vy * vy + vz * vz);
    const Vec3f& nn = *normal;
    const double cosine = (nn[0] * vx + nn[1] * vy + nn[2] * vz) / len;
    if (!(cosine > 0)) return false;
    tan_theta = std::min(20.0, std::sqrt(std::max(0.0, 1 - cosine * cosine)) / cosine);
  }
  out = {uv[0], uv[1], z, tan_theta};
  return true;
}

inline void footprint(const Projection& pr, int w, int h, int& x0, int& y0, double& fu, double& fv) {
  fu = std::clamp(pr.u - 0.5, 0.0, w - 1.0);
  fv = std::clamp(pr.v - 0.5, 0.0, h - 1.0);
  x0 = static_cast<int>(fu);
  y0 = static_cast<int>(fv);
}

// fn(c) for every c in [0, count), each a sizeable piece of work, on up to `threads` threads
// (parallelFor gives a thread at least 64 items: chunk c is item c * 64).
void forEachChunk(std::size_t count, int threads, const std::function<void(std::size_t)>& fn) {
  parallelFor(count * 64, threads, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t c = (b0 + 63) / 64; c * 64 < b1; ++c) fn(c);
  });
}

TileGroups groupByTile(const MeshCamera& camera, std::span<const Vec3f> positions, std::span<const Vec3f> normals,
                       int tile_size, int tiles_x, int tiles_y, int threads) {
  const std::size_t n = positions.size();
  const bool have_normals = normals.size() == n;
  constexpr std::uint32_t kNone = 0xffffffffu;
  const int w = camera.width(), h = camera.height();
  auto tileOf = [&](const Projection& pr) {
    int x0, y0;
    double fu, fv;
    footprint(pr, w, h, x0, y0, fu, fv);
    return static_cast<std::uint32_t>((y0 / tile_size) * tiles_x + x0 / tile_size);
  };
  // Pass 1: the tile of every point (kNone when the image cannot see it).
  std::vector<std::uint32_t> slot(n);
  parallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      Projection pr;
      slot[i] = project(camera, positions[i], have_normals ? &normals[i] : nullptr, pr) ? tileOf(pr) : kNone;
    }
  });
  // Counting sort by tile over contiguous chunks of points (a histogram per chunk, so both
  // passes run on every thread and points keep their index order inside a tile).
  const std::size_t tiles = static_cast<std::size_t>(tiles_x) * static_cast<std::size_t>(tiles_y);
  const std::size_t chunks = std::clamp<std::size_t>(n / 8192, 1, 128);
  const std::size_t chunk_size = (n + chunks - 1) / chunks;
  std::vector<std::size_t> histogram(chunks * tiles, 0);  // [chunk][tile]
  forEachChunk(chunks, threads, [&](std::size_t c) {
    std::size_t* hist = &histogram[c * tiles];
    for (std::size_t i = c * chunk_size; i < std::min(n, (c + 1) * chunk_size); ++i) {
      if (slot[i] != kNone) ++hist[slot[i]];
    }
  });
  std::vector<std::size_t> start(tiles + 1, 0);
  {
    std::size_t running = 0;
    for (std::size_t t = 0; t < tiles; ++t) {
      start[t] = running;
      for (std::size_t c = 0; c < chunks; ++c) {
        const std::size_t count = histogram[c * tiles + t];
        histogram[c * tiles + t] = running;  // now: where chunk c's points of tile t begin
        running += count;
      }
    }
    start[tiles] = running;
  }
  TileGroups groups;
  for (std::size_t t = 0; t < tiles; ++t) {
    if (start[t + 1] == start[t]) continue;
    groups.tile.push_back(static_cast<std::uint32_t>(t));
    groups.begin.push_back(start[t]);
  }
  groups.begin.push_back(start[tiles]);
  // Each point's position in the sorted order, then pass 2 fills the groups in parallel,
  // projecting again rather than keeping n projections.
  forEachChunk(chunks, threads, [&](std::size_t c) {
    std::size_t* fill = &histogram[c * tiles];
    for (std::size_t i = c * chunk_size; i < std::min(n, (c + 1) * chunk_size); ++i) {
      if (slot[i] != kNone) slot[i] = static_cast<std::uint32_t>(fill[slot[i]]++);
    }
  });
  groups.points.resize(start[tiles]);
  groups.projections.resize(start[tiles]);
  parallelFor(n, threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      if (slot[i] == kNone) continue;
      groups.points[slot[i]] = static_cast<std::uint32_t>(i);
      project(camera, positions[i], have_normals ? &normals[i] : nullptr, groups.projections[slot[i]]);
    }
  });
  return groups;
}

// A projected point's 2x2 pixels (xs, ys) with their bilinear weights (bw), and the depth band
// around the point's depth z within which a pixel sees the same surface (tolerance, widened by
// the pixel's footprint at that depth): what samplePoint and samplePosePair read.
struct Footprint {
  std::array<int, 4> xs, ys;
  std::array<double, 4> bw;
  double z, tolerance;
};
Footprint bilinearFootprint(const Projection& pr, int w, int h, double f, double depth_tolerance) {
  int x0, y0;
  double fu, fv;
  footprint(pr, w, h, x0, y0, fu, fv);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const double ax = fu - x0, ay = fv - y0;
  return {{x0, x1, x0, x1},
          {y0, y0, y1, y1},
          {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay},
          pr.z,
          pr.z * (depth_tolerance + 2.0 * pr.tan_theta / f)};
}

// The sample of a projected point from its tile (which holds the whole 2x2 footprint): the
// 2x2 pixels around the point; any nearer surface hides it; pixels of a farther surface
// (across a silhouette) do not contribute to its sample.
bool samplePoint(const Projection& pr, const PackedTile& tile, int w, int h, double f, double depth_tolerance,
                 Sample& out) {
  const Footprint fp = bilinearFootprint(pr, w, h, f, depth_tolerance);
  const double z = fp.z, tolerance = fp.tolerance;
  double weight = 0, bsum = 0;
  std::array<double, 3> color{0, 0, 0};
  for (int q = 0; q < 4; ++q) {
    const PackedPixel& px = tile.at(fp.xs[q], fp.ys[q]);
    const double zq = px.depth;
    if (!std::isfinite(zq)) continue;
    if (zq < z - tolerance) return false;
    if (zq > z + tolerance) continue;
    const double wq = fp.bw[q] * px.weight();
    bsum += fp.bw[q];
    weight += wq;
    for (int ch = 0; ch < 3; ++ch) color[ch] += wq * px.rgb[ch];
  }
  if (!(weight > 0) || !(bsum > 0)) return false;
  out.color = {static_cast<float>(color[0] / weight), static_cast<float>(color[1] / weight),
               static_cast<float>(color[2] / weight)};
  out.weight = weight / bsum;  // bilinear weight, renormalised over used pixels
  return true;
}

// Depths of the points inside each camera's frustum (visibility not tested): the nearest, and
// the median of a subsample (at most ~20,000 points). The nearest over all cameras is the
// thesis's depth-mask normaliser, so that (z_near / z)^2 stays in (0, 1] (§3.4.2).
struct CameraDepth {
  double nearest = std::numeric_limits<double>::infinity();
  double median = std::numeric_limits<double>::infinity();
};
std::vector<CameraDepth> cameraDepths(std::span<const Vec3f> positions, const std::vector<MeshCamera>& cameras,
                                      int threads) {
  std::vector<CameraDepth> out(cameras.size());
  const std::size_t stride = std::max<std::size_t>(1, positions.size() / 20000);
  std::mutex mutex;
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    const MeshCamera& camera = cameras[k];
    std::vector<double> sampled;
    parallelFor(positions.size(), threads, [&](std::size_t begin, std::size_t end) {
      double local = std::numeric_limits<double>::infinity();
      std::vector<double> local_sampled;
      for (std::size_t i = begin; i < end; ++i) {
        const auto pc = camera.toCamera(positions[i]);
        if (!(pc[2] > 0)) continue;
        const auto uv = camera.undistortedPixel(pc);
        if (uv[0] < 0 || uv[1] < 0 || uv[0] > camera.width() || uv[1] > camera.height()) continue;
        local = std::min(local, pc[2]);
        if (i % stride == 0) local_sampled.push_back(pc[2]);
      }
      std::lock_guard<std::mutex> lock(mutex);
      out[k].nearest = std::min(out[k].nearest, local);
      sampled.insert(sampled.end(), local_sampled.begin(), local_sampled.end());
    });
    if (!sampled.empty()) {
      std::nth_element(sampled.begin(), sampled.begin() + static_cast<std::ptrdiff_t>(sampled.size() / 2),
                       sampled.end());
      out[k].median = sampled[sampled.size() / 2];
    }
  }
  return out;
}

// The robust blend's starting median: samples lighter than this fraction of a point's heaviest
// sample (a silhouette's border ramp, a grazing view) get no vote.
constexpr double kVoteWeight = 0.01;

// A linear channel at or above this is taken as clipped (an 8-bit 255 read through the bilinear
// footprint and noise: 0.98-1.0).
constexpr float kClippedLevel = 0.98f;

// One sample of one point, gathered for the robust blend (harmonised colour).
struct PointSample {
  double weight;
  Rgb color;
  std::uint32_t image;
};

double weightedMedianOf(std::array<std::pair<double, double>, 64>& v, std::size_t m) {  // (value, weight)
  std::sort(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(m));
  double total = 0;
  for (std::size_t j = 0; j < m; ++j) total += v[j].second;
  double running = 0;
  for (std::size_t j = 0; j < m; ++j) {
    running += v[j].second;
    if (running > 0.5 * total) return v[j].first;
    if (running == 0.5 * total && j + 1 < m) return 0.5 * (v[j].first + v[j + 1].first);
  }
  return v[m - 1].first;
}

// The colour of one point from its samples: the weighted mean, or the robust M-estimate
// (Tukey biweight IRLS on ΔE*ab, from the per-channel median in CIELAB). `rho`
// receives each sample's robust weight in [0, 1] (1 for the mean).
Rgb estimateColor(std::span<const PointSample> samples, const std::vector<Lab>& lab, const ColorMappingOptions& options,
                  std::vector<double>& rho) {
  const std::size_t m = samples.size();
  rho.assign(m, 1.0);
  auto mean = [&] {
    WeightedMean acc;
    for (std::size_t j = 0; j < m; ++j) acc.add(samples[j].weight * rho[j], samples[j].color);
    return acc;
  };
  if (options.estimator == BlendEstimator::kMean || m < 2) {
    const WeightedMean acc = mean();
    return {static_cast<float>(acc.mean[0]), static_cast<float>(acc.mean[1]), static_cast<float>(acc.mean[2])};
  }
  // Start: the median of L*, a*, b* separately over the samples (the first 64 at most), one vote
  // per photo among those weighing at least kVoteWeight of the heaviest: a weighted median lets
  // one heavy sample (a close, frontal photo with an occluder in front) outvote all the others.
  std::array<std::pair<double, double>, 64> v;
  const std::size_t mm = std::min<std::size_t>(m, v.size());
  double heaviest = 0;
  for (std::size_t j = 0; j < mm; ++j) heaviest = std::max(heaviest, samples[j].weight);
  auto vote = [&](std::size_t j) { return samples[j].weight >= kVoteWeight * heaviest ? 1.0 : 0.0; };
  Lab centre;
  for (int c = 0; c < 3; ++c) {
    for (std::size_t j = 0; j < mm; ++j) v[j] = {lab[j][static_cast<std::size_t>(c)], vote(j)};
    centre[static_cast<std::size_t>(c)] = weightedMedianOf(v, mm);
  }
  WeightedMean acc;
  for (int iteration = 0; iteration < std::max(1, options.robust_iterations); ++iteration) {
    std::array<double, 64> r{};
    for (std::size_t j = 0; j < mm; ++j) {
      r[j] = deltaE76(lab[j], centre);
      v[j] = {r[j], vote(j)};
    }
    const double mad = weightedMedianOf(v, mm);
    const double scale = std::clamp(4.685 * 1.4826 * mad, options.outlier_delta_e, 3 * options.outlier_delta_e);
    double kept = 0;
    for (std::size_t j = 0; j < m; ++j) {
      const double u = (j < mm ? r[j] : deltaE76(lab[j], centre)) / scale;
      rho[j] = u < 1 ? (1 - u * u) * (1 - u * u) : 0.0;
      kept += rho[j] * samples[j].weight;
    }
    if (!(kept > 0)) {  // every sample beyond the scale of the start: keep the plain mean
      rho.assign(m, 1.0);
      acc = mean();
      break;
    }
    acc = mean();
    centre = linearRgbToLab(
        {static_cast<float>(acc.mean[0]), static_cast<float>(acc.mean[1]), static_cast<float>(acc.mean[2])});
  }
  return {static_cast<float>(acc.mean[0]), static_cast<float>(acc.mean[1]), static_cast<float>(acc.mean[2])};
}

// Photo `color_tile`'s colour at the footprint of a point projected with another camera whose
// packed tile (`pose_tile`, same grid) gives the visibility and the weights: the misassignment
// test of the quality report. False when the point is hidden there or the photo has no data.
bool samplePosePair(const Projection& pr, const PackedTile& pose_tile, const PackedTile& color_tile, int w, int h,
                    double f, double depth_tolerance, Sample& out) {
  const Footprint fp = bilinearFootprint(pr, w, h, f, depth_tolerance);
  const double z = fp.z, tolerance = fp.tolerance;
  double weight = 0;
  std::array<double, 3> color{0, 0, 0};
  for (int q = 0; q < 4; ++q) {
    const PackedPixel& px = pose_tile.at(fp.xs[q], fp.ys[q]);
    if (!std::isfinite(px.depth)) continue;
    if (px.depth < z - tolerance) return false;
    if (px.depth > z + tolerance) continue;
    const PackedPixel& cp = color_tile.at(fp.xs[q], fp.ys[q]);
    if (!(cp.scaled_weight > 0)) continue;  // the photo holds no usable colour there
    const double wq = fp.bw[q] * std::max(px.weight(), 1e-30);
    weight += wq;
    for (int ch = 0; ch < 3; ++ch) color[ch] += wq * cp.rgb[ch];
  }
  if (!(weight > 0)) return false;
  out.color = {static_cast<float>(color[0] / weight), static_cast<float>(color[1] / weight),
               static_cast<float>(color[2] / weight)};
  out.weight = weight;
  return true;
}

// The misassignment test of the quality report (issue 17 item 4): each flagged photo's colours,
// projected with every other camera of the same size (visibility and weights of that camera's
// packed maps, colour from this photo's packed pixels at the same undistorted pixel), are
// compared with the blended colours on the sampled points. A photo that agrees at least twice as
// well at another camera's pose (over at least a quarter of its own sampled overlap) is named
// with that camera.
protocol::Status detectMisassignedPhotos(PackedViewStore& store, const std::vector<MeshCamera>& cameras,
                                         const std::vector<std::uint8_t>& packed, std::span<const Vec3f> positions,
                                         std::span<const Vec3f> normals, std::size_t stride,
                                         const std::vector<Lab>& blended_lab, ColorMapping& result,
                                         const ColorMappingOptions& options) {
  std::vector<std::size_t> flagged;
  for (std::size_t k = 0; k < result.images.size(); ++k) {
    if (packed[k] && result.images[k].flagged && result.images[k].points > 0) flagged.push_back(k);
  }
  if (flagged.empty()) return protocol::Status::ok();
  std::vector<Vec3f> sub_positions, sub_normals;
  std::vector<std::size_t> sub_index;
  const bool have_normals = normals.size() == positions.size();
  for (std::size_t i = 0; i < positions.size(); i += stride) {
    if (result.coverage[i] == 0) continue;
    sub_positions.push_back(positions[i]);
    if (have_normals) sub_normals.push_back(normals[i]);
    sub_index.push_back(i);
  }
  const int tile_size = store.tileSize();
  struct Agreement {
    double total = 0, error = 0;
  };
  auto agreement = [&](std::size_t photo, std::size_t pose) {
    Agreement out;
    const MeshCamera& camera = cameras[pose];
    const int w = camera.width(), h = camera.height();
    if (cameras[photo].width() != w || cameras[photo].height() != h) return out;
    const double f = 0.5 * (camera.fx() + camera.fy());
    const int tiles_x = store.tilesX(pose);
    const TileGroups groups =
        groupByTile(camera, sub_positions, sub_normals, tile_size, tiles_x, (h + tile_size - 1) / tile_size, 1);
    for (std::size_t g = 0; g + 1 < groups.begin.size(); ++g) {
      const int tx = static_cast<int>(groups.tile[g] % static_cast<std::uint32_t>(tiles_x));
      const int ty = static_cast<int>(groups.tile[g] / static_cast<std::uint32_t>(tiles_x));
      const std::shared_ptr<const PackedTile> pose_tile = store.tile(pose, tx, ty);
      const std::shared_ptr<const PackedTile> color_tile = photo == pose ? pose_tile : store.tile(photo, tx, ty);
      if (!pose_tile || !color_tile) continue;
      for (std::size_t j = groups.begin[g]; j < groups.begin[g + 1]; ++j) {
        Sample sample;
        if (!samplePosePair(groups.projections[j], *pose_tile, *color_tile, w, h, f, options.depth_tolerance, sample))
          continue;
        const auto& g = result.images[photo].gain;
        const Rgb harmonised{static_cast<float>(sample.color[0] * g[0]), static_cast<float>(sample.color[1] * g[1]),
                             static_cast<float>(sample.color[2] * g[2])};
        out.total += sample.weight;
        out.error += sample.weight * deltaE76(linearRgbToLab(harmonised), blended_lab[sub_index[groups.points[j]]]);
      }
    }
    return out;
  };
  std::vector<std::pair<std::size_t, Agreement>> best(flagged.size());
  parallelFor(flagged.size() * 64, options.threads, [&](std::size_t b0, std::size_t b1) {
    for (std::size_t c = (b0 + 63) / 64; c * 64 < b1; ++c) {
      const std::size_t k = flagged[c];
      const Agreement own = agreement(k, k);
      best[c] = {k, own};
      if (!(own.total > 0)) continue;
      double best_coherence = own.error / own.total;
      for (std::size_t l = 0; l < cameras.size(); ++l) {
        if (l == k || !packed[l]) continue;
        const Agreement there = agreement(k, l);
        if (!(there.total > 0.25 * own.total)) continue;
        if (there.error / there.total < best_coherence) {
          best_coherence = there.error / there.total;
          best[c] = {l, there};
        }
      }
      ImageQuality& q = result.images[k];
      q.own_coherence = own.error / own.total;
      if (best[c].first != k && best_coherence < 0.5 * q.own_coherence) {
        q.better_camera = result.images[best[c].first].image;
        q.better_coherence = best_coherence;
      }
    }
  });
  for (std::size_t k : flagged) {
    ImageQuality& q = result.images[k];
    if (!q.better_camera) continue;
    char buffer[64];
    std::snprintf(buffer, sizeof buffer, " (ΔE %.1f there vs %.1f at its own)", q.better_coherence, q.own_coherence);
    q.reasons.push_back("its colours agree far better with the pose of camera \"" + *q.better_camera + "\"" + buffer +
                        ": the photo is probably assigned to the wrong camera");
  }
  return store.ioStatus();
}

}  // namespace

nlohmann::json ImageQuality::toJson() const {
  nlohmann::json out = {{"image", image},
                        {"points", points},
                        {"meanWeight", mean_weight},
                        {"minWeight", min_weight},
                        {"maxWeight", max_weight},
                        {"weightScale", weight_scale},
                        {"coherenceDeltaE", coherence},
                        {"harmonisedCoherenceDeltaE", harmonised_coherence},
                        {"flagged", flagged},
                        {"reasons", reasons},
                        {"gain", gain},
                        {"outlierFraction", outlier_fraction},
                        {"depthReference", depth_reference},
                        {"seconds", seconds}};
  if (better_camera) {
    out["betterCamera"] = {
        {"camera", *better_camera}, {"coherenceDeltaE", better_coherence}, {"ownCoherenceDeltaE", own_coherence}};
  }
  if (correction) out["correction"] = correction->toJson();
  return out;
}

nlohmann::json ColorMapping::toJson() const {
  nlohmann::json images_json = nlohmann::json::array();
  for (const ImageQuality& q : images) images_json.push_back(q.toJson());
  nlohmann::json out = {{"points", colors.size()},
                        {"coveredPoints", covered_points},
                        {"uncoveredPoints", colors.size() - covered_points},
                        {"secondsMasks", seconds_masks},
                        {"secondsDecode", seconds_decode},
                        {"secondsUndistort", seconds_undistort},
                        {"secondsRaycast", seconds_raycast},
                        {"secondsWeights", seconds_weights},
                        {"secondsPack", seconds_pack},
                        {"secondsDecodeWork", seconds_decode_work},
                        {"secondsBlend", seconds_blend},
                        {"secondsReport", seconds_report},
                        {"secondsSamples", seconds_samples},
                        {"secondsHarmonize", seconds_harmonize},
                        {"packedTiles", cache.toJson()},
                        {"warnings", warnings},
                        {"images", images_json}};
  if (harmonization) out["harmonization"] = *harmonization;
  return out;
}

protocol::StatusOr<ColorMapping> mapPhotoColors(const RayScene& scene, const Vec3d& origin,
                                                std::span<const Vec3f> positions, std::span<const Vec3f> normals,
                                                const std::vector<ColorPhoto>& photos,
                                                const ColorMappingOptions& options) {
  const HeapReuseScope heap_reuse;
  const std::size_t n = positions.size();
  std::vector<MeshCamera> cameras;
  cameras.reserve(photos.size());
  for (const ColorPhoto& photo : photos) cameras.emplace_back(photo.camera, origin);

  ColorMapping result;
  const std::vector<CameraDepth> depths = cameraDepths(positions, cameras, options.threads);
  result.z_near = std::numeric_limits<double>::infinity();
  std::vector<double> medians;
  for (const CameraDepth& d : depths) {
    result.z_near = std::min(result.z_near, d.nearest);
    if (std::isfinite(d.median)) medians.push_back(d.median);
  }
  double z_typical = result.z_near;
  if (!medians.empty()) {
    std::nth_element(medians.begin(), medians.begin() + static_cast<std::ptrdiff_t>(medians.size() / 2), medians.end());
    z_typical = medians[medians.size() / 2];
  }
  auto depthReference = [&](std::size_t k) {
    switch (options.depth_normalization) {
      case DepthNormalization::kPhoto: return std::isfinite(depths[k].nearest) ? depths[k].nearest : result.z_near;
      case DepthNormalization::kCapped: return z_typical;
      case DepthNormalization::kSet: break;
    }
    return result.z_near;
  };
  // The second pass (robust blend, harmonisation) and the points whose samples the
  // harmonisation and the misassignment test use (at most ~20,000).
  const bool gather =
      options.mode == BlendMode::kWeightedMean && (options.estimator == BlendEstimator::kRobust || options.harmonize);
  const std::size_t sub_stride = std::max<std::size_t>(1, n / 20000);
  std::vector<std::vector<HarmonizationSample>> sub_samples;
  if (gather && options.harmonize) sub_samples.resize((n + sub_stride - 1) / sub_stride);
  std::vector<WeightedMean> blend(n);
  std::vector<double> best_weight;
  if (options.mode == BlendMode::kBestSingle) best_weight.assign(n, 0.0);
  result.colors.assign(n, Rgb{0, 0, 0});
  std::vector<std::uint16_t> count(n, 0);
  PackedViewStore store(options.temp_dir, options.cache_bytes, options.tile_size, photos.size());
  if (!store.status().isOk()) return store.status();
  std::vector<std::uint8_t> packed(photos.size(), 0);
  const int tile_size = store.tileSize();

  // Every sample of packed image k: fn(group, point, sample), the groups of one tile each,
  // spread over threads (parallel) or in order. A point belongs to one group, so fn may
  // update per-point state without locks.
  auto forEachSampleIn = [&](std::size_t k, std::size_t p0, std::size_t p1, bool parallel, auto&& fn) {
    const MeshCamera& camera = cameras[k];
    const int w = camera.width(), h = camera.height();
    const double f = 0.5 * (camera.fx() + camera.fy());
    const int tiles_x = store.tilesX(k);
    const TileGroups groups = groupByTile(camera, positions.subspan(p0, p1 - p0),
                                          normals.size() == n ? normals.subspan(p0, p1 - p0) : normals, tile_size,
                                          tiles_x, (h + tile_size - 1) / tile_size, options.threads);
    auto run = [&](std::size_t g0, std::size_t g1) {
      for (std::size_t g = g0; g < g1; ++g) {
        const int tx = static_cast<int>(groups.tile[g] % static_cast<std::uint32_t>(tiles_x));
        const int ty = static_cast<int>(groups.tile[g] / static_cast<std::uint32_t>(tiles_x));
        const std::shared_ptr<const PackedTile> tile = store.tile(k, tx, ty);
        if (!tile) continue;  // no surface there (or a read error: ioStatus() says)
        for (std::size_t j = groups.begin[g]; j < groups.begin[g + 1]; ++j) {
          const auto i = static_cast<std::uint32_t>(p0 + groups.points[j]);
          Sample sample;
          if (!samplePoint(groups.projections[j], *tile, w, h, f, options.depth_tolerance, sample)) continue;
          fn(g, i, sample);
        }
      }
    };
    if (parallel) {
      parallelFor(groups.tile.size(), options.threads, run);
    } else {
      run(0, groups.tile.size());
    }
    return groups.tile.size();
  };
  auto forEachSample = [&](std::size_t k, bool parallel, auto&& fn) {
    return forEachSampleIn(k, 0, n, parallel, std::forward<decltype(fn)>(fn));
  };

  // Photo k + 1 decodes (with its accepted correction) in the background while k is processed.
  auto skipped = [&](std::size_t k) { return photos[k].weight_scale <= 0 || !std::isfinite(result.z_near); };
  struct Decoded {
    protocol::StatusOr<PhotoImage> image;
    double seconds;
  };
  auto decode = [&photos](std::size_t k) {
    const auto t = Clock::now();
    protocol::StatusOr<PhotoImage> image = readPhoto(photos[k].file);
    if (image.isOk() && photos[k].correction) {
      ColorCorrection accepted;
      accepted.matrix = *photos[k].correction;
      PhotoImage& im = *image;
      for (std::size_t i = 0; i < im.pixelCount(); ++i) {
        const Rgb c = applyColorCorrection(accepted, {im.rgb[i * 3], im.rgb[i * 3 + 1], im.rgb[i * 3 + 2]});
        for (std::size_t ch = 0; ch < 3; ++ch) im.rgb[i * 3 + ch] = std::max(0.0f, c[ch]);
      }
    }
    return Decoded{std::move(image), secondsSince(t)};
  };
  auto nextToDecode = [&](std::size_t from) {
    while (from < photos.size() && skipped(from)) ++from;
    return from;
  };
  std::size_t pending_index = nextToDecode(0);
  std::future<Decoded> pending;
  if (pending_index < photos.size()) pending = std::async(std::launch::async, decode, pending_index);

  for (std::size_t k = 0; k < photos.size(); ++k) {
    if (options.cancelled && options.cancelled()) return protocol::failedPrecondition("bake cancelled");
    const ColorPhoto& photo = photos[k];
    const MeshCamera& camera = cameras[k];
    ImageQuality quality;
    quality.image = photo.camera.image;
    quality.weight_scale = photo.weight_scale;
    const auto t_image = Clock::now();
    if (skipped(k)) {
      result.images.push_back(quality);
      continue;
    }

    // --- masks: one photo, its maps and its weight mask (§3.4), packed into tiles (§3.7) ---
    auto t0 = Clock::now();
    Decoded decoded = pending.get();
    pending_index = nextToDecode(k + 1);
    if (pending_index < photos.size()) pending = std::async(std::launch::async, decode, pending_index);
    result.seconds_decode += secondsSince(t0);
    result.seconds_decode_work += decoded.seconds;
    if (!decoded.image.isOk()) return decoded.image.status();
    PhotoImage image = std::move(*decoded.image);
    if (image.width != photo.camera.width || image.height != photo.camera.height) {
      return protocol::invalidArgument(photo.file.filename().string() + ": photo is " + std::to_string(image.width) +
                                       "x" + std::to_string(image.height) + " but camera " + std::to_string(k) + " (" +
                                       photo.camera.image + ") is " + std::to_string(photo.camera.width) + "x" +
                                       std::to_string(photo.camera.height));
    }
    {  // the maps live only until they are packed
      auto t_phase = Clock::now();
      const ViewMaps maps = renderViewMaps(scene, camera, options.threads);
      result.seconds_raycast += secondsSince(t_phase);
      // Only the photo pixels a mask can read: near the surface, within the focus window.
      t_phase = Clock::now();
      const bool focus = std::find(options.masks.masks.begin(), options.masks.masks.end(),
                                   protocol::ColorMask::kFocus) != options.masks.masks.end();
      const int margin = focus ? focusRadius(options.masks, camera.width(), camera.height()) + 1 : 1;
      const UndistortedPhoto undistorted = undistortPhoto(image, camera, options.threads, &maps, margin);
      image = PhotoImage{};  // release the decoded photo early
      result.seconds_undistort += secondsSince(t_phase);
      t_phase = Clock::now();
      quality.depth_reference = depthReference(k);
      const std::vector<double> weights =
          computeWeightMap(maps, undistorted, quality.depth_reference, options.masks, options.threads);
      result.seconds_weights += secondsSince(t_phase);
      t_phase = Clock::now();
      PATINA_RETURN_IF_ERROR(store.addImage(k, maps, undistorted, weights, photo.weight_scale, options.threads));
      packed[k] = 1;
      result.seconds_pack += secondsSince(t_phase);
    }
    result.seconds_masks += secondsSince(t0);

    // --- blend: project every point, sort by tile, test visibility, sample, accumulate (§3.5) ---
    t0 = Clock::now();
    forEachSample(k, true, [&](std::size_t, std::uint32_t i, const Sample& sample) {
      if (options.mode == BlendMode::kBestSingle) {
        if (sample.weight > best_weight[i]) {
          best_weight[i] = sample.weight;
          result.colors[i] = sample.color;
        }
      } else {
        blend[i].add(sample.weight, sample.color);
      }
      if (!sub_samples.empty() && i % sub_stride == 0) {
        sub_samples[i / sub_stride].push_back({sample.weight, sample.color, static_cast<std::uint32_t>(k)});
      }
      if (count[i] < 0xffff) ++count[i];
    });
    PATINA_RETURN_IF_ERROR(store.ioStatus());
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
  blend = {};
  best_weight = {};
  struct GroupStats {
    std::uint64_t points = 0;
    double total = 0, weighted_error = 0, weighted_error_raw = 0, rejected = 0;
    double min_weight = std::numeric_limits<double>::infinity(), max_weight = 0;
    void merge(const GroupStats& s) {
      points += s.points;
      total += s.total;
      weighted_error += s.weighted_error;
      weighted_error_raw += s.weighted_error_raw;
      rejected += s.rejected;
      min_weight = std::min(min_weight, s.min_weight);
      max_weight = std::max(max_weight, s.max_weight);
    }
  };
  std::vector<GroupStats> image_stats(photos.size());
  double report_seconds = secondsSince(t_report);

  if (gather) {
    // --- second pass (issue 17): harmonise, gather every point's samples, estimate robustly ---
    const auto t_samples = Clock::now();
    std::vector<std::array<double, 3>> gains(photos.size(), {1.0, 1.0, 1.0});
    if (options.harmonize) {
      const HarmonizationResult h = solveHarmonization(sub_samples, photos.size());
      gains = h.gain;
      result.harmonization = h.toJson();
      for (std::size_t k = 0; k < photos.size(); ++k) result.images[k].gain = gains[k];
      result.seconds_harmonize = secondsSince(t_samples);
    }
    sub_samples = {};
    const std::size_t budget = std::max<std::size_t>(1, options.sample_bytes / sizeof(PointSample));
    std::mutex stats_mutex;
    for (std::size_t p0 = 0; p0 < n;) {
      std::size_t p1 = p0, total = 0;
      while (p1 < n && (p1 == p0 || total + count[p1] <= budget)) total += count[p1++];
      std::vector<std::size_t> offset(p1 - p0 + 1, 0);
      for (std::size_t i = p0; i < p1; ++i) offset[i - p0 + 1] = offset[i - p0] + count[i];
      std::vector<std::uint16_t> fill(p1 - p0, 0);
      std::vector<PointSample> samples(total);
      for (std::size_t k = 0; k < photos.size(); ++k) {
        if (!packed[k]) continue;
        if (options.cancelled && options.cancelled()) return protocol::failedPrecondition("bake cancelled");
        const std::array<float, 3> g{static_cast<float>(gains[k][0]), static_cast<float>(gains[k][1]),
                                     static_cast<float>(gains[k][2])};
        forEachSampleIn(k, p0, p1, true, [&](std::size_t, std::uint32_t i, const Sample& sample) {
          const std::size_t local = i - p0;
          if (offset[local] + fill[local] >= offset[local + 1]) return;
          // A clipped channel (at the sensor's maximum) only bounds the colour from below: a
          // gain < 1 would darken the highlight, so it keeps its value there.
          auto harmonise = [&](int c) {
            const float v = sample.color[c];
            return v >= kClippedLevel ? v * std::max(1.0f, g[c]) : v * g[c];
          };
          samples[offset[local] + fill[local]++] = {
              sample.weight, {harmonise(0), harmonise(1), harmonise(2)}, static_cast<std::uint32_t>(k)};
        });
        PATINA_RETURN_IF_ERROR(store.ioStatus());
      }
      parallelFor(p1 - p0, options.threads, [&](std::size_t b, std::size_t e) {
        std::vector<GroupStats> local(photos.size());
        std::vector<Lab> lab;
        std::vector<double> rho;
        for (std::size_t l = b; l < e; ++l) {
          const std::span<const PointSample> own(samples.data() + offset[l], fill[l]);
          if (own.empty()) continue;
          lab.resize(own.size());
          for (std::size_t j = 0; j < own.size(); ++j) lab[j] = linearRgbToLab(own[j].color);
          const Rgb color = estimateColor(own, lab, options, rho);
          result.colors[p0 + l] = color;
          const Lab blended = linearRgbToLab(color);
          for (std::size_t j = 0; j < own.size(); ++j) {
            GroupStats& st = local[own[j].image];
            const double w = own[j].weight;
            ++st.points;
            st.total += w;
            st.min_weight = std::min(st.min_weight, w);
            st.max_weight = std::max(st.max_weight, w);
            const double harmonised_error = deltaE76(lab[j], blended);
            st.weighted_error += w * harmonised_error;
            if (options.harmonize) {
              const auto& g = gains[own[j].image];
              const Rgb raw{static_cast<float>(own[j].color[0] / g[0]), static_cast<float>(own[j].color[1] / g[1]),
                            static_cast<float>(own[j].color[2] / g[2])};
              st.weighted_error_raw += w * deltaE76(linearRgbToLab(raw), blended);
            } else {
              st.weighted_error_raw += w * harmonised_error;
            }
            st.rejected += w * (1 - rho[j]);
          }
        }
        std::lock_guard<std::mutex> lock(stats_mutex);
        for (std::size_t k = 0; k < photos.size(); ++k) image_stats[k].merge(local[k]);
      });
      p0 = p1;
    }
    result.seconds_samples = secondsSince(t_samples);
  }

  const auto t_report2 = Clock::now();
  std::vector<Lab> blended_lab(n);
  parallelFor(n, options.threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      if (count[i]) blended_lab[i] = linearRgbToLab(result.colors[i]);
    }
  });
  if (!gather) {
    for (std::size_t k = 0; k < photos.size(); ++k) {
      if (!packed[k]) continue;
      if (options.cancelled && options.cancelled()) return protocol::failedPrecondition("bake cancelled");
      std::vector<GroupStats> per_group(static_cast<std::size_t>(store.tilesX(k)) *
                                        static_cast<std::size_t>((cameras[k].height() + tile_size - 1) / tile_size));
      forEachSample(k, true, [&](std::size_t g, std::uint32_t i, const Sample& sample) {
        GroupStats& st = per_group[g];
        ++st.points;
        st.total += sample.weight;
        st.min_weight = std::min(st.min_weight, sample.weight);
        st.max_weight = std::max(st.max_weight, sample.weight);
        st.weighted_error += sample.weight * deltaE76(linearRgbToLab(sample.color), blended_lab[i]);
      });
      for (GroupStats& st : per_group) st.weighted_error_raw = st.weighted_error;
      PATINA_RETURN_IF_ERROR(store.ioStatus());
      for (const GroupStats& st : per_group) image_stats[k].merge(st);
    }
  }
  std::vector<double> coherences;
  for (std::size_t k = 0; k < photos.size(); ++k) {
    const GroupStats& all = image_stats[k];
    if (!packed[k] || all.points == 0) continue;
    ImageQuality& q = result.images[k];
    q.points = all.points;
    q.min_weight = all.min_weight;
    q.max_weight = all.max_weight;
    q.mean_weight = all.total / static_cast<double>(q.points);
    q.coherence = all.total > 0 ? all.weighted_error_raw / all.total : 0;
    q.harmonised_coherence = all.total > 0 ? all.weighted_error / all.total : 0;
    q.outlier_fraction = all.total > 0 ? all.rejected / all.total : 0;
    coherences.push_back(q.coherence);
  }
  double median = 0;
  if (!coherences.empty()) {
    std::vector<double> sorted = coherences;
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(sorted.size() / 2), sorted.end());
    median = sorted[sorted.size() / 2];
  }
  auto number = [](double x) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.1f", x);
    return std::string(buffer);
  };
  std::size_t seeing = 0, absolute = 0;
  for (std::size_t k = 0; k < result.images.size(); ++k) {
    ImageQuality& q = result.images[k];
    if (photos[k].weight_scale <= 0) continue;  // excluded by staff
    if (q.points == 0) {
      q.reasons.push_back("sees none of the model's points: its camera (pose, axis convention, units) does not "
                          "match the mesh, or it shows another part of the site");
    } else {
      ++seeing;
      if (q.coherence > options.coherence_threshold && q.coherence > 2 * median) {
        q.reasons.push_back("coherence ΔE " + number(q.coherence) + " above twice the median " + number(median));
      }
      if (q.harmonised_coherence > options.flag_delta_e) {
        ++absolute;
        q.reasons.push_back((options.harmonize ? "coherence ΔE after harmonisation " : "coherence ΔE ") +
                            number(q.harmonised_coherence) + " above the threshold " + number(options.flag_delta_e));
      }
    }
    q.flagged = !q.reasons.empty();
    if (!q.flagged || q.points == 0) continue;
    // The flagged image's samples once more, in point order, for its proposed correction.
    std::vector<Rgb> source, target;
    std::vector<double> weight;
    forEachSample(k, false, [&](std::size_t, std::uint32_t i, const Sample& sample) {
      source.push_back(sample.color);
      target.push_back(result.colors[i]);
      weight.push_back(sample.weight);
    });
    PATINA_RETURN_IF_ERROR(store.ioStatus());
    q.correction = proposeColorCorrection(source, target, weight);
  }
  if (seeing >= 2 && absolute == seeing) {
    result.warnings.push_back("every photo disagrees with the blend (coherence ΔE above " +
                              number(options.flag_delta_e) +
                              "): the photos are probably assigned to the wrong cameras (names shifted or "
                              "swapped) or the registration belongs to another mesh");
  }
  PATINA_RETURN_IF_ERROR(
      detectMisassignedPhotos(store, cameras, packed, positions, normals, sub_stride, blended_lab, result, options));
  report_seconds += secondsSince(t_report2);
  result.cache = store.stats();
  result.seconds_report = report_seconds;
  return result;
}

}  // namespace patina::bake::color
