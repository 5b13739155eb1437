// Per-image maps of the colour bake (thesis §3.4), all at photo resolution in the *undistorted*
// pinhole image of the camera: the photo is resampled once through the lens model, then depth,
// angle and every weight mask share one pixel grid with it.
//
// Based on: Callieri 2008 (thesis) ch. 3, §3.4 (weighting masks) and §3.4.2 (normalisation);
// MeshLab's colour projection filter for the silhouette (border) distance. Depth and normal
// maps are ray cast through RayScene (Embree) instead of rasterised.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "color/color_space.h"
#include "color/photo_image.h"
#include "mesh/mesh.h"
#include "patina/protocol/camera.h"
#include "patina/protocol/scene.h"
#include "raycast/ray_scene.h"

namespace patina::bake::color {

// A protocol::Camera expressed in a mesh's frame (positions relative to Mesh::origin), all in
// double: x_c = R p + t with t = R origin + t_world.
class MeshCamera {
 public:
  MeshCamera(const protocol::Camera& camera, const Vec3d& mesh_origin);

  int width() const { return width_; }
  int height() const { return height_; }
  double fx() const { return fx_; }
  double fy() const { return fy_; }
  double cx() const { return cx_; }
  double cy() const { return cy_; }
  Vec3f center() const { return center_; }  // mesh frame

  std::array<double, 3> toCamera(const Vec3f& p) const;
  // Undistorted pixel of camera-frame point (z > 0): (fx x + cx, fy y + cy).
  std::array<double, 2> undistortedPixel(const std::array<double, 3>& pc) const {
    return {fx_ * pc[0] / pc[2] + cx_, fy_ * pc[1] / pc[2] + cy_};
  }
  // Distorted (photo) pixel of normalised coordinates (x, y).
  std::array<double, 2> photoPixel(double x, double y) const;
  // Ray direction (mesh frame, camera z component 1, so t = camera depth) through normalised (x, y).
  Vec3f rayDirection(double x, double y) const;
  // Inverse of the lens model: normalised (x, y) whose photo pixel is (u, v). False when the
  // fixed-point iteration does not converge (outside the lens model's monotonic range).
  bool undistortPixel(double u, double v, double& x, double& y) const;
  bool hasDistortion() const { return k1_ != 0 || k2_ != 0 || k3_ != 0; }

 private:
  int width_, height_;
  double fx_, fy_, cx_, cy_, k1_, k2_, k3_;
  std::array<double, 9> r_;
  std::array<double, 3> t_;
  Vec3f center_;
};

// Depth (camera z, +inf where the ray misses) and |cos| of the angle between the view ray and the
// hit triangle's geometric normal, per undistorted pixel (centre at (i + 0.5, j + 0.5)).
struct ViewMaps {
  int width = 0, height = 0;
  std::vector<float> depth;
  std::vector<float> cosine;
  float min_depth = 0;  // over hit pixels (+inf when nothing is hit)
};
ViewMaps renderViewMaps(const RayScene& scene, const MeshCamera& camera, int threads);

// The photo resampled (bilinear) into the undistorted pixel grid. `valid` is 0 where the lens
// model maps a pixel outside the photo.
struct UndistortedPhoto {
  int width = 0, height = 0;
  std::vector<float> rgb;    // linear
  std::vector<float> alpha;  // empty when the photo has none
  std::vector<std::uint8_t> valid;
};
// With `near_surface`, only pixels within about `margin` pixels (Chebyshev, rounded up to
// blocks of 16) of a pixel with finite depth are resampled; the rest stay without data (valid
// 0): no mask reads them (the focus window reaches focusRadius() + 1 pixels).
UndistortedPhoto undistortPhoto(const PhotoImage& photo, const MeshCamera& camera, int threads,
                                const ViewMaps* near_surface = nullptr, int margin = 0);

struct MaskOptions {
  std::vector<protocol::ColorMask> masks{protocol::ColorMask::kAngle, protocol::ColorMask::kDepth,
                                         protocol::ColorMask::kBorder};
  // Border: weight ramps from kMinimum at a discontinuity or the image edge to 1 at this
  // fraction of the smaller image side.
  double border_ramp = 0.05;
  // A depth step between neighbours larger than this fraction of the depth is a silhouette.
  double discontinuity = 0.01;
  // Focus: energy of the Laplacian of sRGB luminance over a (2r+1)^2 window, r = max(2,
  // side * focus_window); focus = E / (E + focus_reference).
  double focus_window = 0.01;
  double focus_reference = 1e-3;
  // Stencil: alpha (when present) times 0 at the marker colour (sRGB8, within ±2 per channel).
  std::array<std::uint8_t, 3> stencil_marker{255, 0, 255};
};

// The smallest weight a border/focus mask gives a pixel that has data (weights stay > 0 so that
// a vertex seen only at a silhouette keeps a colour, at the lowest confidence).
inline constexpr double kMinimumMask = 1e-4;

// The focus mask's window radius in pixels for an image of this size.
int focusRadius(const MaskOptions& options, int width, int height);

// Combined weight per undistorted pixel, the product of the selected masks, each in [0, 1]:
// angle |cos|, depth (z_near / z)^2 with z_near the nearest depth over the whole image set,
// border, stencil, focus. 0 where there is no surface or no photo data. Double precision, so a
// product of five small masks (1e-40) neither underflows nor flushes to zero.
std::vector<double> computeWeightMap(const ViewMaps& maps, const UndistortedPhoto& photo, double z_near,
                                     const MaskOptions& options, int threads);

// The individual masks, for tests and the report (same definitions as above).
// Border distance is the exact Euclidean distance (in pixels) to the nearest seed; focus
// energy a separable box sum. Each runs on `threads` (0 = every hardware thread).
std::vector<float> borderMask(const ViewMaps& maps, const UndistortedPhoto& photo, const MaskOptions& options,
                              int threads = 0);
std::vector<float> focusMask(const UndistortedPhoto& photo, const MaskOptions& options, int threads = 0);
std::vector<float> stencilMask(const UndistortedPhoto& photo, const MaskOptions& options, int threads = 0);

// Runs fn(begin, end) over [0, n) split into contiguous chunks on up to `threads` threads
// (bake::parallelFor: an exception in any thread is rethrown here after all threads joined).
void parallelFor(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& fn);

}  // namespace patina::bake::color
