#include "color/color_mapping.h"

#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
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

// The sample of a projected point from its tile (which holds the whole 2x2 footprint): the
// 2x2 pixels around the point; any nearer surface hides it; pixels of a farther surface
// (across a silhouette) do not contribute to its sample.
bool samplePoint(const Projection& pr, const PackedTile& tile, int w, int h, double f, double depth_tolerance,
                 Sample& out) {
  int x0, y0;
  double fu, fv;
  footprint(pr, w, h, x0, y0, fu, fv);
  const double z = pr.z;
  const double tolerance = z * (depth_tolerance + 2.0 * pr.tan_theta / f);
  const int x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const double ax = fu - x0, ay = fv - y0;
  const int xs[4] = {x0, x1, x0, x1}, ys[4] = {y0, y0, y1, y1};
  const double bw[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
  double weight = 0, bsum = 0;
  std::array<double, 3> color{0, 0, 0};
  for (int q = 0; q < 4; ++q) {
    const PackedPixel& px = tile.at(xs[q], ys[q]);
    const double zq = px.depth;
    if (!std::isfinite(zq)) continue;
    if (zq < z - tolerance) return false;
    if (zq > z + tolerance) continue;
    const double wq = bw[q] * px.weight();
    bsum += bw[q];
    weight += wq;
    for (int ch = 0; ch < 3; ++ch) color[ch] += wq * px.rgb[ch];
  }
  if (!(weight > 0) || !(bsum > 0)) return false;
  out.color = {static_cast<float>(color[0] / weight), static_cast<float>(color[1] / weight),
               static_cast<float>(color[2] / weight)};
  out.weight = weight / bsum;  // bilinear weight, renormalised over used pixels
  return true;
}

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
  nlohmann::json out = {{"image", image},
                        {"points", points},
                        {"meanWeight", mean_weight},
                        {"minWeight", min_weight},
                        {"maxWeight", max_weight},
                        {"weightScale", weight_scale},
                        {"coherenceDeltaE", coherence},
                        {"flagged", flagged},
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
          {"secondsPack", seconds_pack},
          {"secondsDecodeWork", seconds_decode_work},
          {"secondsBlend", seconds_blend},
          {"secondsReport", seconds_report},
          {"packedTiles", cache.toJson()},
          {"images", images_json}};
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
  result.z_near = nearestDepth(positions, cameras, options.threads);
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
  auto forEachSample = [&](std::size_t k, bool parallel, auto&& fn) {
    const MeshCamera& camera = cameras[k];
    const int w = camera.width(), h = camera.height();
    const double f = 0.5 * (camera.fx() + camera.fy());
    const int tiles_x = store.tilesX(k);
    const TileGroups groups =
        groupByTile(camera, positions, normals, tile_size, tiles_x, (h + tile_size - 1) / tile_size, options.threads);
    auto run = [&](std::size_t g0, std::size_t g1) {
      for (std::size_t g = g0; g < g1; ++g) {
        const int tx = static_cast<int>(groups.tile[g] % static_cast<std::uint32_t>(tiles_x));
        const int ty = static_cast<int>(groups.tile[g] / static_cast<std::uint32_t>(tiles_x));
        const std::shared_ptr<const PackedTile> tile = store.tile(k, tx, ty);
        if (!tile) continue;  // no surface there (or a read error: ioStatus() says)
        for (std::size_t j = groups.begin[g]; j < groups.begin[g + 1]; ++j) {
          const std::uint32_t i = groups.points[j];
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
      const std::vector<double> weights =
          computeWeightMap(maps, undistorted, result.z_near, options.masks, options.threads);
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
  std::vector<Lab> blended_lab(n);
  parallelFor(n, options.threads, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      if (count[i]) blended_lab[i] = linearRgbToLab(result.colors[i]);
    }
  });
  struct GroupStats {
    std::uint64_t points = 0;
    double total = 0, weighted_error = 0;
    double min_weight = std::numeric_limits<double>::infinity(), max_weight = 0;
  };
  std::vector<double> coherences;
  for (std::size_t k = 0; k < photos.size(); ++k) {
    if (!packed[k]) continue;
    if (options.cancelled && options.cancelled()) return protocol::failedPrecondition("bake cancelled");
    std::vector<GroupStats> per_group(static_cast<std::size_t>(store.tilesX(k)) *
                                      static_cast<std::size_t>((cameras[k].height() + tile_size - 1) / tile_size));
    forEachSample(k, true, [&](std::size_t g, std::uint32_t i, const Sample& sample) {
      GroupStats& s = per_group[g];
      ++s.points;
      s.total += sample.weight;
      s.min_weight = std::min(s.min_weight, sample.weight);
      s.max_weight = std::max(s.max_weight, sample.weight);
      s.weighted_error += sample.weight * deltaE76(linearRgbToLab(sample.color), blended_lab[i]);
    });
    PATINA_RETURN_IF_ERROR(store.ioStatus());
    ImageQuality& q = result.images[k];
    GroupStats all;
    for (const GroupStats& s : per_group) {
      all.points += s.points;
      all.total += s.total;
      all.weighted_error += s.weighted_error;
      all.min_weight = std::min(all.min_weight, s.min_weight);
      all.max_weight = std::max(all.max_weight, s.max_weight);
    }
    if (all.points == 0) continue;
    q.points = all.points;
    q.min_weight = all.min_weight;
    q.max_weight = all.max_weight;
    q.mean_weight = all.total / static_cast<double>(q.points);
    q.coherence = all.total > 0 ? all.weighted_error / all.total : 0;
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
  }
  result.cache = store.stats();
  result.seconds_report = secondsSince(t_report);
  return result;
}

}  // namespace patina::bake::color
