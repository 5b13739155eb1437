#include "color/color_mapping.h"

#include <malloc.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "hierarchy/cell_spill.h"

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
// The nearest depth of `positions` in each camera's frustum (min into depths[k].nearest) and the
// depths of the points is_sampled(i) says (appended to sampled[k]); finishCameraDepths turns the
// latter into each camera's median. The single mapping gathers all points at once, the mapping
// by blocks one block at a time.
template <typename IsSampled>
void gatherCameraDepths(std::span<const Vec3f> positions, const std::vector<MeshCamera>& cameras, int threads,
                        IsSampled&& is_sampled, std::vector<CameraDepth>& depths,
                        std::vector<std::vector<double>>& sampled) {
  std::mutex mutex;
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    const MeshCamera& camera = cameras[k];
    parallelFor(positions.size(), threads, [&](std::size_t begin, std::size_t end) {
      double local = std::numeric_limits<double>::infinity();
      std::vector<double> local_sampled;
      for (std::size_t i = begin; i < end; ++i) {
        const auto pc = camera.toCamera(positions[i]);
        if (!(pc[2] > 0)) continue;
        const auto uv = camera.undistortedPixel(pc);
        if (uv[0] < 0 || uv[1] < 0 || uv[0] > camera.width() || uv[1] > camera.height()) continue;
        local = std::min(local, pc[2]);
        if (is_sampled(i)) local_sampled.push_back(pc[2]);
      }
      std::lock_guard<std::mutex> lock(mutex);
      depths[k].nearest = std::min(depths[k].nearest, local);
      sampled[k].insert(sampled[k].end(), local_sampled.begin(), local_sampled.end());
    });
  }
}

void finishCameraDepths(std::vector<std::vector<double>>& sampled, std::vector<CameraDepth>& depths) {
  for (std::size_t k = 0; k < depths.size(); ++k) {
    std::vector<double>& v = sampled[k];
    if (v.empty()) continue;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    depths[k].median = v[v.size() / 2];
  }
  sampled = {};
}

std::vector<CameraDepth> cameraDepths(std::span<const Vec3f> positions, const std::vector<MeshCamera>& cameras,
                                      int threads) {
  std::vector<CameraDepth> out(cameras.size());
  std::vector<std::vector<double>> sampled(cameras.size());
  const std::size_t stride = std::max<std::size_t>(1, positions.size() / 20000);
  gatherCameraDepths(
      positions, cameras, threads, [&](std::size_t i) { return i % stride == 0; }, out, sampled);
  finishCameraDepths(sampled, out);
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
// `sub_positions` / `sub_normals` (empty: no normals): the sampled points that have a colour,
// `sub_lab` their blended colours.
protocol::Status detectMisassignedPhotos(PackedViewStore& store, const std::vector<MeshCamera>& cameras,
                                         const std::vector<std::uint8_t>& packed,
                                         const std::vector<Vec3f>& sub_positions, const std::vector<Vec3f>& sub_normals,
                                         const std::vector<Lab>& sub_lab, ColorMapping& result,
                                         const ColorMappingOptions& options) {
  std::vector<std::size_t> flagged;
  for (std::size_t k = 0; k < result.images.size(); ++k) {
    if (packed[k] && result.images[k].flagged && result.images[k].points > 0) flagged.push_back(k);
  }
  if (flagged.empty()) return protocol::Status::ok();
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
        out.error += sample.weight * deltaE76(linearRgbToLab(harmonised), sub_lab[groups.points[j]]);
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
  nlohmann::json out = {{"points", points},
                        {"coveredPoints", covered_points},
                        {"uncoveredPoints", points - covered_points},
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

namespace {

// A sample's colour after its photo's harmonisation gain g. A clipped channel (at the sensor's
// maximum) only bounds the colour from below: a gain < 1 would darken the highlight, so it keeps
// its value there.
Rgb harmonised(const Rgb& color, const std::array<float, 3>& g) {
  auto channel = [&](int c) {
    const float v = color[c];
    return v >= kClippedLevel ? v * std::max(1.0f, g[c]) : v * g[c];
  };
  return {channel(0), channel(1), channel(2)};
}

// z_near and the depth reference of each photo's depth mask (DepthNormalization).
struct DepthSetup {
  std::vector<CameraDepth> depths;
  double z_near = std::numeric_limits<double>::infinity();
  double z_typical = std::numeric_limits<double>::infinity();
  double reference(std::size_t k, DepthNormalization mode) const {
    switch (mode) {
      case DepthNormalization::kPhoto: return std::isfinite(depths[k].nearest) ? depths[k].nearest : z_near;
      case DepthNormalization::kCapped: return z_typical;
      case DepthNormalization::kSet: break;
    }
    return z_near;
  }
};
DepthSetup depthSetup(std::vector<CameraDepth> depths) {
  DepthSetup out;
  out.depths = std::move(depths);
  std::vector<double> medians;
  for (const CameraDepth& d : out.depths) {
    out.z_near = std::min(out.z_near, d.nearest);
    if (std::isfinite(d.median)) medians.push_back(d.median);
  }
  out.z_typical = out.z_near;
  if (!medians.empty()) {
    std::nth_element(medians.begin(), medians.begin() + static_cast<std::ptrdiff_t>(medians.size() / 2), medians.end());
    out.z_typical = medians[medians.size() / 2];
  }
  return out;
}

// Every sample of packed image k among `positions` (normals of the same size, or empty): fn(group,
// index into positions, sample), the groups of one tile each, spread over threads (parallel) or
// in order. A point belongs to one group, so fn may update per-point state without locks.
template <typename Fn>
void forEachSampleOf(PackedViewStore& store, const MeshCamera& camera, std::size_t k, std::span<const Vec3f> positions,
                     std::span<const Vec3f> normals, const ColorMappingOptions& options, bool parallel, Fn&& fn) {
  const int w = camera.width(), h = camera.height();
  const double f = 0.5 * (camera.fx() + camera.fy());
  const int tile_size = store.tileSize();
  const int tiles_x = store.tilesX(k);
  const TileGroups groups =
      groupByTile(camera, positions, normals.size() == positions.size() ? normals : normals.first(0), tile_size,
                  tiles_x, (h + tile_size - 1) / tile_size, options.threads);
  auto run = [&](std::size_t g0, std::size_t g1) {
    for (std::size_t g = g0; g < g1; ++g) {
      const int tx = static_cast<int>(groups.tile[g] % static_cast<std::uint32_t>(tiles_x));
      const int ty = static_cast<int>(groups.tile[g] / static_cast<std::uint32_t>(tiles_x));
      const std::shared_ptr<const PackedTile> tile = store.tile(k, tx, ty);
      if (!tile) continue;  // no surface there (or a read error: ioStatus() says)
      for (std::size_t j = groups.begin[g]; j < groups.begin[g + 1]; ++j) {
        Sample sample;
        if (!samplePoint(groups.projections[j], *tile, w, h, f, options.depth_tolerance, sample)) continue;
        fn(g, groups.points[j], sample);
      }
    }
  };
  if (parallel) {
    parallelFor(groups.tile.size(), options.threads, run);
  } else {
    run(0, groups.tile.size());
  }
}

// Decodes (the next photo in the background while one is processed), undistorts, weights and
// packs every photo in order (§3.4, §3.7). maps_of(k) gives photo k's depth and angle maps;
// after(k) runs once it is packed (the single-BVH mapping blends it there); progress(f) after
// each photo. Appends one ImageQuality per photo to result.images.
protocol::Status packPhotos(const std::vector<ColorPhoto>& photos, const std::vector<MeshCamera>& cameras,
                            const ColorMappingOptions& options, const DepthSetup& depth, PackedViewStore& store,
                            std::vector<std::uint8_t>& packed, ColorMapping& result,
                            const std::function<protocol::StatusOr<ViewMaps>(std::size_t)>& maps_of,
                            const std::function<protocol::Status(std::size_t)>& after,
                            const std::function<void(double)>& progress) {
  auto skipped = [&](std::size_t k) { return photos[k].weight_scale <= 0 || !std::isfinite(depth.z_near); };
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
      protocol::StatusOr<ViewMaps> read = maps_of(k);
      if (!read.isOk()) return read.status();
      const ViewMaps maps = std::move(*read);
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
      quality.depth_reference = depth.reference(k, options.depth_normalization);
      const std::vector<double> weights =
          computeWeightMap(maps, undistorted, quality.depth_reference, options.masks, options.threads);
      result.seconds_weights += secondsSince(t_phase);
      t_phase = Clock::now();
      PATINA_RETURN_IF_ERROR(store.addImage(k, maps, undistorted, weights, photo.weight_scale, options.threads));
      packed[k] = 1;
      result.seconds_pack += secondsSince(t_phase);
    }
    result.seconds_masks += secondsSince(t0);
    PATINA_RETURN_IF_ERROR(after(k));
    quality.seconds = secondsSince(t_image);
    result.images.push_back(quality);
    if (progress) progress(static_cast<double>(k + 1) / static_cast<double>(photos.size()));
  }
  return protocol::Status::ok();
}

// What the quality report sums per image over its samples.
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

// The colour of one point from its gathered (harmonised) samples, with what the quality report
// sums of them per image (coherence before and after harmonisation, rejected weight).
Rgb estimatePoint(std::span<const PointSample> own, const std::vector<std::array<double, 3>>& gains,
                  const ColorMappingOptions& options, std::vector<Lab>& lab, std::vector<double>& rho,
                  std::vector<GroupStats>& stats) {
  lab.resize(own.size());
  for (std::size_t j = 0; j < own.size(); ++j) lab[j] = linearRgbToLab(own[j].color);
  const Rgb color = estimateColor(own, lab, options, rho);
  const Lab blended = linearRgbToLab(color);
  for (std::size_t j = 0; j < own.size(); ++j) {
    GroupStats& st = stats[own[j].image];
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
  return color;
}

// One sample of the weighted mean's quality report against its point's blended colour.
void addMeanSample(GroupStats& st, const Sample& sample, const Lab& blended) {
  ++st.points;
  st.total += sample.weight;
  st.min_weight = std::min(st.min_weight, sample.weight);
  st.max_weight = std::max(st.max_weight, sample.weight);
  st.weighted_error += sample.weight * deltaE76(linearRgbToLab(sample.color), blended);
}

// The per-image figures, the flags and their reasons, the set-wide warning (§3.6, issue 17);
// correction_of(k) proposes a flagged image's correction.
protocol::Status finishReport(const std::vector<ColorPhoto>& photos, const std::vector<std::uint8_t>& packed,
                              const std::vector<GroupStats>& image_stats, const ColorMappingOptions& options,
                              ColorMapping& result,
                              const std::function<protocol::StatusOr<ColorCorrection>(std::size_t)>& correction_of) {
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
    protocol::StatusOr<ColorCorrection> correction = correction_of(k);
    if (!correction.isOk()) return correction.status();
    q.correction = std::move(*correction);
  }
  if (seeing >= 2 && absolute == seeing) {
    result.warnings.push_back("every photo disagrees with the blend (coherence ΔE above " +
                              number(options.flag_delta_e) +
                              "): the photos are probably assigned to the wrong cameras (names shifted or "
                              "swapped) or the registration belongs to another mesh");
  }
  return protocol::Status::ok();
}

}  // namespace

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
  result.points = n;
  const DepthSetup depth = depthSetup(cameraDepths(positions, cameras, options.threads));
  result.z_near = depth.z_near;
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
  const std::span<const Vec3f> point_normals = normals.size() == n ? normals : normals.first(0);

  auto forEachSampleIn = [&](std::size_t k, std::size_t p0, std::size_t p1, bool parallel, auto&& fn) {
    forEachSampleOf(store, cameras[k], k, positions.subspan(p0, p1 - p0),
                    point_normals.empty() ? point_normals : point_normals.subspan(p0, p1 - p0), options, parallel,
                    [&](std::size_t g, std::uint32_t local, const Sample& sample) {
                      fn(g, static_cast<std::uint32_t>(p0 + local), sample);
                    });
  };
  auto forEachSample = [&](std::size_t k, bool parallel, auto&& fn) {
    return forEachSampleIn(k, 0, n, parallel, std::forward<decltype(fn)>(fn));
  };

  PATINA_RETURN_IF_ERROR(packPhotos(
      photos, cameras, options, depth, store, packed, result,
      [&](std::size_t k) -> protocol::StatusOr<ViewMaps> { return renderViewMaps(scene, cameras[k], options.threads); },
      [&](std::size_t k) {
        // --- blend: project every point, sort by tile, test visibility, sample, accumulate (§3.5) ---
        const auto t0 = Clock::now();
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
        result.seconds_blend += secondsSince(t0);
        return store.ioStatus();
      },
      options.on_progress));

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
          samples[offset[local] + fill[local]++] = {sample.weight, harmonised(sample.color, g),
                                                    static_cast<std::uint32_t>(k)};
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
          result.colors[p0 + l] = estimatePoint(own, gains, options, lab, rho, local);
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
        addMeanSample(per_group[g], sample, blended_lab[i]);
      });
      for (GroupStats& st : per_group) st.weighted_error_raw = st.weighted_error;
      PATINA_RETURN_IF_ERROR(store.ioStatus());
      for (const GroupStats& st : per_group) image_stats[k].merge(st);
    }
  }
  PATINA_RETURN_IF_ERROR(finishReport(
      photos, packed, image_stats, options, result, [&](std::size_t k) -> protocol::StatusOr<ColorCorrection> {
        // The flagged image's samples once more, in point order, for its proposed correction.
        std::vector<Rgb> source, target;
        std::vector<double> weight;
        forEachSample(k, false, [&](std::size_t, std::uint32_t i, const Sample& sample) {
          source.push_back(sample.color);
          target.push_back(result.colors[i]);
          weight.push_back(sample.weight);
        });
        PATINA_RETURN_IF_ERROR(store.ioStatus());
        return proposeColorCorrection(source, target, weight);
      }));
  std::vector<Vec3f> sub_positions, sub_normals;
  std::vector<Lab> sub_lab;
  for (std::size_t i = 0; i < n; i += sub_stride) {
    if (result.coverage[i] == 0) continue;
    sub_positions.push_back(positions[i]);
    if (!point_normals.empty()) sub_normals.push_back(point_normals[i]);
    sub_lab.push_back(blended_lab[i]);
  }
  PATINA_RETURN_IF_ERROR(
      detectMisassignedPhotos(store, cameras, packed, sub_positions, sub_normals, sub_lab, result, options));
  report_seconds += secondsSince(t_report2);
  result.cache = store.stats();
  result.seconds_report = report_seconds;
  return result;
}

namespace {

// One pixel of a depth/angle map file: the depth's bits XOR those of +inf (so a pixel no block
// wrote, a hole of the sparse file, reads as a miss: depth +inf, cosine 0) and the cosine.
struct MapPixel {
  std::uint32_t depth_bits;
  float cosine;
};
static_assert(sizeof(MapPixel) == 8);
constexpr std::uint32_t kInfBits = 0x7f800000u;
float depthOf(const MapPixel& p) { return std::bit_cast<float>(p.depth_bits ^ kInfBits); }

// The depth and angle maps of the photos on disk while the blocks are traced: one anonymous
// spill file (spill::File, as the hierarchy's and the packed store's: O_TMPFILE in the packed
// store's directory, or a unique name unlinked at once), so nothing is left on disk however the
// bake ends, a kill included. Photo k's map is the range at offset_[k], sparse until a block
// writes it; a rectangle of rows is read, updated and written back at a time, so the page cache
// holds them, not the process.
class MapFiles {
 public:
  MapFiles(const std::filesystem::path& dir, const std::vector<MeshCamera>& cameras,
           const std::vector<ColorPhoto>& photos)
      : cameras_(cameras), offset_(cameras.size() + 1, 0) {
    for (std::size_t k = 0; k < cameras.size(); ++k) {
      const std::uint64_t bytes = photos[k].weight_scale > 0 ? std::uint64_t(cameras[k].width()) *
                                                                   std::uint64_t(cameras[k].height()) * sizeof(MapPixel)
                                                             : 0;
      offset_[k + 1] = offset_[k] + bytes;
    }
    try {
      file_.emplace(dir, "maps", offset_.back());
    } catch (const std::runtime_error& e) {
      status_ = failure(e);
    }
  }
  const protocol::Status& status() const { return status_; }

  // Rows [y0, y1) x columns [x0, x1) of photo k, row-major; write = false reads.
  protocol::Status rect(std::size_t k, int x0, int x1, int y0, int y1, std::vector<MapPixel>& pixels, bool write) {
    const std::size_t w = static_cast<std::size_t>(x1 - x0);
    if (!write) pixels.resize(w * static_cast<std::size_t>(y1 - y0));
    const std::size_t width = static_cast<std::size_t>(cameras_[k].width());
    try {
      for (int y = y0; y < y1; ++y) {
        MapPixel* row = pixels.data() + static_cast<std::size_t>(y - y0) * w;
        const spill::Extent extent{
            offset_[k] + (static_cast<std::size_t>(y) * width + static_cast<std::size_t>(x0)) * sizeof(MapPixel),
            w * sizeof(MapPixel)};
        if (write) {
          file_->write(extent, row);
        } else {
          file_->read(extent, row);
        }
      }
    } catch (const std::runtime_error& e) {
      return failure(e);
    }
    return protocol::Status::ok();
  }
  // Photo k's whole maps (ViewMaps, as renderViewMaps gives them). Its range is not released
  // here: truncating pages the kernel is writing back waits for them (seconds per photo on a busy
  // disk); the file goes at once when the mapping ends.
  protocol::StatusOr<ViewMaps> take(std::size_t k) {
    ViewMaps maps;
    maps.width = cameras_[k].width();
    maps.height = cameras_[k].height();
    std::vector<MapPixel> pixels;
    PATINA_RETURN_IF_ERROR(rect(k, 0, maps.width, 0, maps.height, pixels, false));
    maps.depth.resize(pixels.size());
    maps.cosine.resize(pixels.size());
    maps.min_depth = std::numeric_limits<float>::infinity();
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      maps.depth[i] = depthOf(pixels[i]);
      maps.cosine[i] = pixels[i].cosine;
      maps.min_depth = std::min(maps.min_depth, maps.depth[i]);
    }
    return maps;
  }

 private:
  static protocol::Status failure(const std::runtime_error& e) {
    return protocol::ioError(std::string("depth-map file: ") + e.what());
  }
  const std::vector<MeshCamera>& cameras_;
  std::vector<std::uint64_t> offset_;  // photo k's maps: [offset_[k], offset_[k + 1])
  std::optional<spill::File> file_;
  protocol::Status status_ = protocol::Status::ok();
};

// The undistorted pixels [x0, x1) x [y0, y1) whose centre rays can meet `box` (mesh frame): the
// bounding rectangle of its corners' projections and a pixel more, or the whole image when a
// corner is not in front of the camera. False when it is empty.
bool boxPixels(const MeshCamera& camera, const std::array<Vec3f, 2>& box, int& x0, int& x1, int& y0, int& y1) {
  const int w = camera.width(), h = camera.height();
  double u0 = std::numeric_limits<double>::infinity(), u1 = -u0, v0 = u0, v1 = -u0;
  for (int c = 0; c < 8; ++c) {
    const Vec3f corner{box[c & 1][0], box[(c >> 1) & 1][1], box[(c >> 2) & 1][2]};
    const auto pc = camera.toCamera(corner);
    if (!(pc[2] > 0)) {
      x0 = 0, x1 = w, y0 = 0, y1 = h;
      return w > 0 && h > 0;
    }
    const auto uv = camera.undistortedPixel(pc);
    u0 = std::min(u0, uv[0]);
    u1 = std::max(u1, uv[0]);
    v0 = std::min(v0, uv[1]);
    v1 = std::max(v1, uv[1]);
  }
  // Pixel (col, row) has its centre at (col + 0.5, row + 0.5).
  auto clampTo = [](double x, int hi) { return static_cast<int>(std::clamp(x, 0.0, static_cast<double>(hi))); };
  x0 = clampTo(std::floor(u0 - 0.5) - 1, w);
  x1 = clampTo(std::ceil(u1 - 0.5) + 2, w);
  y0 = clampTo(std::floor(v0 - 0.5) - 1, h);
  y1 = clampTo(std::ceil(v1 - 0.5) + 2, h);
  return x0 < x1 && y0 < y1;
}

// Traces the pixels [x0, x1) x [y0, y1) of `camera` against one block's scene, keeping in
// `pixels` (that rectangle, row-major) the nearer of what they hold and the block's hit: the
// rays of renderViewMaps, in the same 16 x 16 blocks of the image. True when a pixel changed.
bool traceRect(const RayScene& scene, const MeshCamera& camera, int x0, int x1, int y0, int y1,
               std::vector<MapPixel>& pixels, int threads) {
  constexpr int kBlock = 16;
  const Vec3f origin = camera.center();
  const std::size_t rw = static_cast<std::size_t>(x1 - x0);
  const int bx0 = x0 / kBlock, bx1 = (x1 - 1) / kBlock + 1, by0 = y0 / kBlock, by1 = (y1 - 1) / kBlock + 1;
  const std::size_t blocks_x = static_cast<std::size_t>(bx1 - bx0);
  std::atomic<bool> changed{false};
  parallelFor(blocks_x * static_cast<std::size_t>(by1 - by0), threads, [&](std::size_t b0, std::size_t b1) {
    std::vector<Ray> rays(kBlock * kBlock);
    std::vector<RayHit> hits(kBlock * kBlock);
    std::vector<std::size_t> pixel(kBlock * kBlock);
    bool any = false;
    for (std::size_t b = b0; b < b1; ++b) {
      const int bx = (bx0 + static_cast<int>(b % blocks_x)) * kBlock;
      const int by = (by0 + static_cast<int>(b / blocks_x)) * kBlock;
      std::size_t m = 0;
      for (int row = std::max(by, y0); row < std::min(by + kBlock, y1); ++row) {
        const double y = (static_cast<double>(row) + 0.5 - camera.cy()) / camera.fy();
        for (int col = std::max(bx, x0); col < std::min(bx + kBlock, x1); ++col, ++m) {
          const double x = (static_cast<double>(col) + 0.5 - camera.cx()) / camera.fx();
          pixel[m] = static_cast<std::size_t>(row - y0) * rw + static_cast<std::size_t>(col - x0);
          rays[m].origin = origin;
          rays[m].direction = camera.rayDirection(x, y);
          rays[m].tnear = 0.0f;
          rays[m].tfar = depthOf(pixels[pixel[m]]);  // only a nearer hit can change the pixel
        }
      }
      if (m == 0) continue;
      scene.intersectBatch(std::span<const Ray>(rays.data(), m), std::span<RayHit>(hits.data(), m));
      for (std::size_t r = 0; r < m; ++r) {
        MapPixel& out = pixels[pixel[r]];
        if (!hits[r].hit || !(hits[r].distance < depthOf(out))) continue;
        const Vec3f& d = rays[r].direction;
        const Vec3f& n = hits[r].geometric_normal;
        const float len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        out.depth_bits = std::bit_cast<std::uint32_t>(hits[r].distance) ^ kInfBits;
        out.cosine = std::min(1.0f, std::abs(n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) / len);
        any = true;
      }
    }
    if (any) changed = true;
  });
  return changed;
}

// A point of the harmonisation / misassignment sample (every sub_stride-th point in rank order).
struct SubPoint {
  std::uint64_t rank;
  Vec3f position, normal;
};

}  // namespace

protocol::StatusOr<ColorMapping> mapPhotoColorsByBlocks(lighting::BlockTracer& tracer, const Vec3d& origin,
                                                        const std::vector<ColorPhoto>& photos,
                                                        const ColorMappingOptions& options, const BlockColors& sink) {
  const HeapReuseScope heap_reuse;
  const std::size_t n = tracer.pointCount();
  const std::size_t images = photos.size();
  std::vector<MeshCamera> cameras;
  cameras.reserve(images);
  for (const ColorPhoto& photo : photos) cameras.emplace_back(photo.camera, origin);
  auto cancelled = [&] { return options.cancelled && options.cancelled(); };
  auto progress = [&](double f) {
    if (options.on_progress) options.on_progress(f);
  };
  const double blocks = static_cast<double>(std::max<std::size_t>(1, tracer.blockCount()));

  ColorMapping result;
  result.points = n;
  PackedViewStore store(options.temp_dir, options.cache_bytes, options.tile_size, images);
  if (!store.status().isOk()) return store.status();
  MapFiles maps(store.directory(), cameras, photos);
  if (!maps.status().isOk()) return maps.status();

  // --- 1. blocks outer, photos inner: depth/angle maps, the cameras' depths, the sampled points ---
  const std::size_t sub_stride = std::max<std::size_t>(1, n / 20000);
  std::vector<SubPoint> sub;
  std::vector<CameraDepth> depths(images);
  std::vector<std::vector<double>> sampled_depths(images);
  protocol::Status failure = protocol::Status::ok();
  std::vector<MapPixel> rect;
  std::size_t visited = 0;
  const auto t_maps = Clock::now();
  const bool traced = tracer.forEachBlock(
      [&](const RayScene& scene, const lighting::BlockPoints& points, const std::function<bool(double)>&) {
        if (cancelled()) return false;
        std::vector<std::uint64_t> ranks(points.ids.size());
        for (std::size_t i = 0; i < ranks.size(); ++i) {
          ranks[i] = tracer.pointRank(points.ids[i]);
          if (ranks[i] % sub_stride == 0) sub.push_back({ranks[i], points.positions[i], points.normals[i]});
        }
        // The nearest depth in each camera's frustum and the sampled depths (cameraDepths).
        gatherCameraDepths(
            points.positions, cameras, options.threads, [&](std::size_t i) { return ranks[i] % sub_stride == 0; },
            depths, sampled_depths);
        for (std::size_t k = 0; k < images; ++k) {
          if (photos[k].weight_scale <= 0) continue;
          int x0, x1, y0, y1;
          if (!boxPixels(cameras[k], points.box, x0, x1, y0, y1)) continue;
          failure = maps.rect(k, x0, x1, y0, y1, rect, false);
          if (!failure.isOk()) return false;
          if (traceRect(scene, cameras[k], x0, x1, y0, y1, rect, options.threads)) {
            failure = maps.rect(k, x0, x1, y0, y1, rect, true);
            if (!failure.isOk()) return false;
          }
        }
        progress(0.4 * static_cast<double>(++visited) / blocks);
        return true;
      },
      {}, true);
  if (!failure.isOk()) return failure;
  if (!traced) return protocol::failedPrecondition("bake cancelled");
  rect = {};
  result.seconds_raycast = secondsSince(t_maps);
  finishCameraDepths(sampled_depths, depths);
  const DepthSetup depth = depthSetup(std::move(depths));
  result.z_near = depth.z_near;
  std::sort(sub.begin(), sub.end(), [](const SubPoint& a, const SubPoint& b) { return a.rank < b.rank; });
  std::vector<Vec3f> sub_positions(sub.size()), sub_normals(sub.size());
  for (std::size_t j = 0; j < sub.size(); ++j) {
    sub_positions[j] = sub[j].position;
    sub_normals[j] = sub[j].normal;
  }

  // --- 2. photos: decode, undistort, weight, pack (their maps from the files) ---
  std::vector<std::uint8_t> packed(images, 0);
  const double raycast_seconds = result.seconds_raycast;
  PATINA_RETURN_IF_ERROR(packPhotos(
      photos, cameras, options, depth, store, packed, result, [&](std::size_t k) { return maps.take(k); },
      [](std::size_t) { return protocol::Status::ok(); }, [&](double f) { progress(0.4 + 0.2 * f); }));
  result.seconds_raycast = raycast_seconds;  // reading the maps back counts as masks time
  std::size_t packed_count = 0;
  for (const std::uint8_t p : packed) packed_count += p;

  // --- 3. harmonisation: the sampled points' samples, then the global gain solve ---
  const bool gather =
      options.mode == BlendMode::kWeightedMean && (options.estimator == BlendEstimator::kRobust || options.harmonize);
  std::vector<std::array<double, 3>> gains(images, {1.0, 1.0, 1.0});
  if (gather && options.harmonize) {
    const auto t_harmonize = Clock::now();
    std::vector<std::vector<HarmonizationSample>> sub_samples(sub.size());
    for (std::size_t k = 0; k < images; ++k) {
      if (!packed[k]) continue;
      if (cancelled()) return protocol::failedPrecondition("bake cancelled");
      forEachSampleOf(store, cameras[k], k, sub_positions, sub_normals, options, true,
                      [&](std::size_t, std::uint32_t j, const Sample& sample) {
                        sub_samples[j].push_back({sample.weight, sample.color, static_cast<std::uint32_t>(k)});
                      });
      PATINA_RETURN_IF_ERROR(store.ioStatus());
    }
    const HarmonizationResult h = solveHarmonization(sub_samples, images);
    gains = h.gain;
    result.harmonization = h.toJson();
    for (std::size_t k = 0; k < images; ++k) result.images[k].gain = gains[k];
    result.seconds_harmonize = secondsSince(t_harmonize);
  }

  // --- 4. blocks outer, photos inner: sample, blend, report sums, correction moments ---
  const auto t_blend = Clock::now();
  std::vector<GroupStats> image_stats(images);
  std::vector<CorrectionMoments> moments(images);
  std::vector<Lab> sub_lab(sub.size());
  std::vector<std::uint8_t> sub_covered(sub.size(), 0);
  const int tile_size = store.tileSize();
  // A gathered sample: the harmonised one the estimate uses, and the photo's own colour.
  struct BlockSample {
    std::uint32_t local;
    PointSample sample;
    Rgb raw;
  };
  const std::size_t budget =
      std::max<std::size_t>(1, options.sample_bytes / (sizeof(BlockSample) + sizeof(PointSample) + sizeof(Rgb)) /
                                   std::max<std::size_t>(1, packed_count));
  visited = 0;
  const bool blended = tracer.forEachBlockPoints([&](const lighting::BlockPoints& points) {
    if (cancelled()) return false;
    const std::size_t m = points.positions.size();
    std::vector<Rgb> colors(m, Rgb{0, 0, 0});
    std::vector<std::uint16_t> count(m, 0);
    const std::size_t chunk = gather ? budget : std::max<std::size_t>(1, m);
    for (std::size_t c0 = 0; c0 < m; c0 += chunk) {
      const std::size_t c1 = std::min(m, c0 + chunk), cn = c1 - c0;
      const std::span<const Vec3f> pos(points.positions.data() + c0, cn), nrm(points.normals.data() + c0, cn);
      if (gather) {
        std::vector<BlockSample> flat;
        std::vector<Sample> slot(cn);
        std::vector<std::uint8_t> has(cn);
        for (std::size_t k = 0; k < images; ++k) {
          if (!packed[k]) continue;
          if (cancelled()) return false;
          std::fill(has.begin(), has.end(), 0);
          forEachSampleOf(store, cameras[k], k, pos, nrm, options, true,
                          [&](std::size_t, std::uint32_t l, const Sample& sample) {
                            slot[l] = sample;
                            has[l] = 1;
                          });
          failure = store.ioStatus();
          if (!failure.isOk()) return false;
          const std::array<float, 3> g{static_cast<float>(gains[k][0]), static_cast<float>(gains[k][1]),
                                       static_cast<float>(gains[k][2])};
          for (std::size_t l = 0; l < cn; ++l) {
            if (!has[l]) continue;
            flat.push_back({static_cast<std::uint32_t>(l),
                            {slot[l].weight, harmonised(slot[l].color, g), static_cast<std::uint32_t>(k)},
                            slot[l].color});
          }
        }
        // By point, keeping photo order within a point (a counting sort).
        std::vector<std::size_t> offset(cn + 1, 0);
        for (const BlockSample& b : flat) ++offset[b.local + 1];
        for (std::size_t l = 0; l < cn; ++l) offset[l + 1] += offset[l];
        std::vector<PointSample> samples(flat.size());
        std::vector<Rgb> raw(flat.size());
        {
          std::vector<std::size_t> fill(offset.begin(), offset.end() - 1);
          for (const BlockSample& b : flat) {
            samples[fill[b.local]] = b.sample;
            raw[fill[b.local]++] = b.raw;
          }
        }
        flat = {};
        // Per parallel chunk (fixed by cn alone), merged in chunk order: the sums do not depend
        // on the thread count.
        struct Partial {
          std::size_t begin;
          std::vector<GroupStats> stats;
          std::vector<CorrectionMoments> moments;
        };
        std::vector<Partial> partials;
        std::mutex mutex;
        parallelFor(cn, options.threads, [&](std::size_t b, std::size_t e) {
          Partial part{b, std::vector<GroupStats>(images), std::vector<CorrectionMoments>(images)};
          std::vector<Lab> lab;
          std::vector<double> rho;
          for (std::size_t l = b; l < e; ++l) {
            const std::span<const PointSample> own(samples.data() + offset[l], offset[l + 1] - offset[l]);
            if (own.empty()) continue;
            const Rgb color = estimatePoint(own, gains, options, lab, rho, part.stats);
            colors[c0 + l] = color;
            count[c0 + l] = static_cast<std::uint16_t>(std::min<std::size_t>(own.size(), 0xffff));
            for (std::size_t j = 0; j < own.size(); ++j)
              part.moments[own[j].image].add(raw[offset[l] + j], color, own[j].weight);
          }
          std::lock_guard<std::mutex> lock(mutex);
          partials.push_back(std::move(part));
        });
        std::sort(partials.begin(), partials.end(),
                  [](const Partial& a, const Partial& b) { return a.begin < b.begin; });
        for (const Partial& part : partials) {
          for (std::size_t k = 0; k < images; ++k) {
            image_stats[k].merge(part.stats[k]);
            moments[k].merge(part.moments[k]);
          }
        }
      } else {
        std::vector<WeightedMean> blend(cn);
        std::vector<double> best_weight(options.mode == BlendMode::kBestSingle ? cn : 0, 0.0);
        for (std::size_t k = 0; k < images; ++k) {
          if (!packed[k]) continue;
          if (cancelled()) return false;
          forEachSampleOf(store, cameras[k], k, pos, nrm, options, true,
                          [&](std::size_t, std::uint32_t l, const Sample& sample) {
                            if (options.mode == BlendMode::kBestSingle) {
                              if (sample.weight > best_weight[l]) {
                                best_weight[l] = sample.weight;
                                colors[c0 + l] = sample.color;
                              }
                            } else {
                              blend[l].add(sample.weight, sample.color);
                            }
                            if (count[c0 + l] < 0xffff) ++count[c0 + l];
                          });
          failure = store.ioStatus();
          if (!failure.isOk()) return false;
        }
        std::vector<Lab> lab(cn);
        for (std::size_t l = 0; l < cn; ++l) {
          if (!count[c0 + l]) continue;
          if (options.mode == BlendMode::kWeightedMean) {
            colors[c0 + l] = {static_cast<float>(blend[l].mean[0]), static_cast<float>(blend[l].mean[1]),
                              static_cast<float>(blend[l].mean[2])};
          }
          lab[l] = linearRgbToLab(colors[c0 + l]);
        }
        // The report's sums per tile group (fixed by the camera), merged in group order.
        for (std::size_t k = 0; k < images; ++k) {
          if (!packed[k]) continue;
          const std::size_t groups = static_cast<std::size_t>(store.tilesX(k)) *
                                     static_cast<std::size_t>((cameras[k].height() + tile_size - 1) / tile_size);
          std::vector<GroupStats> per_group(groups);
          std::vector<CorrectionMoments> per_group_moments(groups);
          forEachSampleOf(store, cameras[k], k, pos, nrm, options, true,
                          [&](std::size_t g, std::uint32_t l, const Sample& sample) {
                            addMeanSample(per_group[g], sample, lab[l]);
                            per_group_moments[g].add(sample.color, colors[c0 + l], sample.weight);
                          });
          failure = store.ioStatus();
          if (!failure.isOk()) return false;
          for (std::size_t g = 0; g < groups; ++g) {
            per_group[g].weighted_error_raw = per_group[g].weighted_error;
            image_stats[k].merge(per_group[g]);
            moments[k].merge(per_group_moments[g]);
          }
        }
      }
    }
    std::vector<std::uint8_t> coverage(m, 0);
    for (std::size_t i = 0; i < m; ++i) {
      coverage[i] = static_cast<std::uint8_t>(std::min<std::uint16_t>(count[i], 255));
      if (count[i] == 0) continue;
      ++result.covered_points;
      const std::uint64_t rank = tracer.pointRank(points.ids[i]);
      if (rank % sub_stride != 0) continue;
      const auto it =
          std::lower_bound(sub.begin(), sub.end(), rank, [](const SubPoint& s, std::uint64_t r) { return s.rank < r; });
      const std::size_t j = static_cast<std::size_t>(it - sub.begin());
      sub_lab[j] = linearRgbToLab(colors[i]);
      sub_covered[j] = 1;
    }
    sink(points, colors, coverage);
    progress(0.6 + 0.4 * static_cast<double>(++visited) / blocks);
    return true;
  });
  if (!failure.isOk()) return failure;
  if (!blended) return protocol::failedPrecondition("bake cancelled");
  result.seconds_blend = secondsSince(t_blend);

  // --- the quality report (§3.6) and the misassignment test on the sampled points ---
  const auto t_report = Clock::now();
  PATINA_RETURN_IF_ERROR(
      finishReport(photos, packed, image_stats, options, result,
                   [&](std::size_t k) -> protocol::StatusOr<ColorCorrection> { return moments[k].propose(); }));
  std::vector<Vec3f> covered_positions, covered_normals;
  std::vector<Lab> covered_lab;
  for (std::size_t j = 0; j < sub.size(); ++j) {
    if (!sub_covered[j]) continue;
    covered_positions.push_back(sub_positions[j]);
    covered_normals.push_back(sub_normals[j]);
    covered_lab.push_back(sub_lab[j]);
  }
  PATINA_RETURN_IF_ERROR(detectMisassignedPhotos(store, cameras, packed, covered_positions, covered_normals,
                                                 covered_lab, result, options));
  result.cache = store.stats();
  result.seconds_report = secondsSince(t_report);
  return result;
}

}  // namespace patina::bake::color
