// Photo colour mapping (thesis ch. 3): masked weighted blending of registered photos onto a set
// of surface points (the vertices of every hierarchy node, each full-resolution vertex once).
//
// Photos are processed one at a time (§3.7): decode (the next photo decodes in the background
// while this one is processed), undistort, ray cast depth and angle maps, build the weight
// mask, and pack colour, depth and weight into tiles (packed_view_store.h: a bounded LRU that
// spills to per-image packed files). Then every point is projected into that image, the
// points are sorted by tile, and each tile's points are tested for visibility against the
// depth and fold their bilinear sample into the running weighted mean. The quality report is a
// second pass over the packed images (the samples are read again, not kept). Peak memory is
// two decoded photos and one photo's maps, the tile cache's limit, and per-point accumulators:
// it does not grow with the number or the size of the photos.
//
// Based on: Callieri 2008 (thesis) §3.3 (masked blending function), §3.4 (weighting masks),
// §3.5 (per-vertex application), §3.6 (per-image quality report). Issue 17: the robust blend is
// an M-estimate by iteratively reweighted least squares (Holland & Welsch 1977) with Tukey's
// biweight (Beaton & Tukey 1974), started from the per-channel median (one vote per photo);
// the harmonisation is the gain compensation of Brown & Lowe 2007 (IJCV, §6), solved in the
// log domain (harmonization.h).
// With the robust blend or the harmonisation on, a second pass over the packed images gathers
// every point's samples (in chunks of sample_bytes) and estimates its colour from them; the
// quality report is computed from those samples too.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "color/color_correction.h"
#include "color/color_space.h"
#include "color/harmonization.h"
#include "color/packed_view_store.h"
#include "color/view_maps.h"
#include "lighting/block_tracing.h"
#include "mesh/mesh.h"
#include "patina/protocol/camera.h"
#include "patina/protocol/status.h"
#include "raycast/ray_scene.h"

namespace patina::bake::color {

struct ColorPhoto {
  protocol::Camera camera;
  std::filesystem::path file;
  double weight_scale = 1.0;  // staff may scale an image's weights (x1/2, x1/4); 0 excludes it
  // A colour correction staff accepted from the report (XYZ, 4x4 row-major), applied to the
  // photo's pixels before anything else.
  std::optional<std::array<double, 16>> correction;
};

enum class BlendMode {
  kWeightedMean,  // the thesis's blend: weighted mean over every image that sees the point
  kBestSingle,    // baseline: the colour of the single highest-weight sample
};

// How the samples of one point are combined (kWeightedMean mode; issue 17 item 1).
enum class BlendEstimator {
  kMean,    // the thesis's weighted mean (§3.3)
  kRobust,  // weights re-computed against the consensus: Tukey biweight IRLS in CIELAB
};

// The depth mask is min(1, (z_ref / z)^2) (§3.4.2); the choice of z_ref (issue 17 item 3):
enum class DepthNormalization {
  kSet,     // the nearest depth over the whole image set (the thesis): close-ups weigh 10-20x more
  kPhoto,   // each photo's own nearest depth: every photo's nearest point has weight 1
  kCapped,  // the median over photos of each photo's median depth: photos nearer than a typical
            // one are capped at 1, farther ones fall off as (z_ref / z)^2
};

struct ColorMappingOptions {
  MaskOptions masks;
  BlendMode mode = BlendMode::kWeightedMean;
  // Visibility: a point is hidden when the depth map holds a surface nearer than
  // z (1 - depth_tolerance) - slope term, with the slope term 2 tan(theta) z / f for the
  // point's view angle theta (a grazing surface changes depth quickly across one pixel).
  double depth_tolerance = 1e-3;
  // Quality report: an image is flagged when its colour coherence (weighted mean ΔE*ab between
  // its samples and the blended colours) exceeds both this and twice the median over images,
  // or when its coherence after harmonisation exceeds flag_delta_e whatever the others do (a set
  // where every photo disagrees: misnamed photos, a registration of another mesh).
  double coherence_threshold = 5.0;
  double flag_delta_e = 10.0;
  // Photo-consistent blending: Tukey's biweight on the ΔE*ab between a sample and the point's
  // consensus, scale c = 4.685 * 1.4826 * MAD clamped to [outlier_delta_e, 3 outlier_delta_e];
  // samples beyond c get weight 0. Starts from the per-channel median in CIELAB with one vote
  // per photo (samples under 1% of the point's heaviest do not vote).
  BlendEstimator estimator = BlendEstimator::kRobust;
  double outlier_delta_e = 10.0;
  int robust_iterations = 3;
  // Global harmonisation (harmonization.h): one gain per photo and channel before blending.
  bool harmonize = true;
  DepthNormalization depth_normalization = DepthNormalization::kSet;
  // The robust blend and the harmonisation gather each point's samples: at most this many
  // bytes of them at once (24 B a sample; points are processed in chunks beyond it).
  std::size_t sample_bytes = std::size_t{256} << 20;
  int threads = 0;
  // Out-of-core (§3.7): the packed tiles kept in memory at most (the rest spill to per-image
  // files under temp_dir, default the system temporary directory), and their size in pixels.
  std::size_t cache_bytes = std::size_t{512} << 20;
  std::filesystem::path temp_dir;
  int tile_size = 64;
  std::function<void(double)> on_progress;
  std::function<bool()> cancelled;
};

struct ImageQuality {
  std::string image;
  std::uint64_t points = 0;                                // points this image contributes to (weight > 0)
  double mean_weight = 0, min_weight = 0, max_weight = 0;  // over those samples
  double weight_scale = 1.0;
  double coherence = 0;  // weighted mean ΔE*ab, image sample vs blended colour (flagged above twice the median)
  double harmonised_coherence = 0;  // the same after its harmonisation gain (flagged above flag_delta_e)
  bool flagged = false;
  std::vector<std::string> reasons;     // why flagged, one sentence each
  std::array<double, 3> gain{1, 1, 1};  // the harmonisation gain applied to its samples
  double outlier_fraction = 0;          // share of its sample weight the robust blend rejected
  double depth_reference = 0;           // z_ref of its depth mask
  // A flagged photo whose colours agree far better with another camera's pose: that camera's
  // image name, the coherence there and at its own pose (on the same sampled points).
  std::optional<std::string> better_camera;
  double better_coherence = 0, own_coherence = 0;
  // For a flagged image: the proposed correction toward the blended colours (§3.6), with its
  // condition number; never applied by the bake itself.
  std::optional<ColorCorrection> correction;
  double seconds = 0;  // decode + maps + masks + projection of this image
  nlohmann::json toJson() const;
};

struct ColorMapping {
  std::vector<Rgb> colors;             // linear RGB per point; {0,0,0} where uncovered
  std::vector<std::uint8_t> coverage;  // contributing images per point (<= 255); 0 = no data
  std::vector<ImageQuality> images;    // one per photo, in input order
  std::uint64_t points = 0;            // points mapped (by blocks: colors and coverage stay empty)
  std::uint64_t covered_points = 0;
  double seconds_masks = 0;        // decode, undistort, depth/angle maps, weight masks:
  double seconds_decode = 0;       //   of which waiting for photo decoding,
  double seconds_undistort = 0;    //   resampling through the lens model,
  double seconds_raycast = 0;      //   depth/angle maps (Embree),
  double seconds_weights = 0;      //   border/focus/stencil masks and their product,
  double seconds_pack = 0;         //   packing them into tiles
  double seconds_decode_work = 0;  // decoding itself (a background thread: overlaps the rest)
  double seconds_blend = 0;        // projection, visibility, sampling, accumulation
  double seconds_report = 0;
  double seconds_samples = 0;  // robust blend / harmonisation: gathering samples, estimating
  double seconds_harmonize = 0;
  double z_near = 0;                            // nearest depth over the image set (depth mask)
  std::optional<nlohmann::json> harmonization;  // HarmonizationResult::toJson() when it ran
  std::vector<std::string> warnings;            // set-wide trouble (every photo flagged ...)
  PackedViewStats cache;                        // the packed tiles' LRU: hits, misses, evictions, spills
  nlohmann::json toJson() const;                // stage metrics (no per-point data)
};

// Maps the photos onto the points (mesh frame: positions relative to `origin`, the same frame
// as `scene`; `normals` unit or empty). A photo whose pixel size differs from its camera's is
// an error naming both (kInvalidArgument); unreadable photos keep their readPhoto() status.
// Returns kFailedPrecondition("bake cancelled") when options.cancelled() says so.
protocol::StatusOr<ColorMapping> mapPhotoColors(const RayScene& scene, const Vec3d& origin,
                                                std::span<const Vec3f> positions, std::span<const Vec3f> normals,
                                                const std::vector<ColorPhoto>& photos,
                                                const ColorMappingOptions& options);

// Colour mapping by blocks (issue 20 item 3): the same mapping over the blocks of `tracer`
// (lighting/block_tracing.h, planned with max_distance 0: no halo, no far field), so neither the
// whole mesh, nor one BVH of it, nor per-point arrays of the whole model are held:
//   1. blocks outer, photos inner: each block's BVH is built once and every photo's rays through
//      the projection of the block's box are traced against it; a pixel keeps the nearest hit
//      over the blocks (exact: the depth map is the minimum over blocks of each block's nearest
//      surface) in one anonymous file (8 B a pixel per photo, read and written a rectangle at a
//      time through the page cache; nothing is left on disk however the bake ends, a kill too);
//   2. photos: decoded, undistorted, weighted and packed exactly as mapPhotoColors does, their
//      maps read back from that file;
//   3. the harmonisation's sampled points (every (n / 20,000)-th point in vertex order, as
//      mapPhotoColors samples them) against every packed photo, then the global gain solve;
//   4. blocks outer, photos inner: each block's points are projected, sampled and blended (the
//      robust estimate from their gathered samples, in chunks of sample_bytes); the quality
//      report's sums and every image's correction moments are accumulated per block.
// sink(points, colors, coverage) receives each block's result (colours linear, coverage <= 255).
// The colours equal mapPhotoColors' on the same points up to ties between equally near
// triangles in the depth maps; ColorMapping::colors and coverage stay empty.
using BlockColors = std::function<void(const lighting::BlockPoints& points, std::span<const Rgb> colors,
                                       std::span<const std::uint8_t> coverage)>;
protocol::StatusOr<ColorMapping> mapPhotoColorsByBlocks(lighting::BlockTracer& tracer, const Vec3d& origin,
                                                        const std::vector<ColorPhoto>& photos,
                                                        const ColorMappingOptions& options, const BlockColors& sink);

// The running weighted mean of one point, accurate over weights spanning 1e-30..1 and beyond:
// West's incremental update in double (mean += (w / W) (c - mean)); the result is a convex
// combination at every step, so nothing cancels and no sum of tiny products underflows.
struct WeightedMean {
  double total = 0;
  std::array<double, 3> mean{0, 0, 0};
  void add(double weight, const Rgb& color) {
    if (!(weight > 0)) return;
    total += weight;
    const double f = weight / total;
    for (int c = 0; c < 3; ++c) mean[c] += f * (color[c] - mean[c]);
  }
};

}  // namespace patina::bake::color
