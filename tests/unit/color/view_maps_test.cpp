#include "color/view_maps.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace patina::bake::color {
namespace {

using protocol::ColorMask;

protocol::Camera frontCamera(int width, int height) {
  protocol::Camera c;
  c.image = "front.png";
  c.width = width;
  c.height = height;
  c.fx = c.fy = width;  // ~53 degree field of view
  c.cx = width / 2.0;
  c.cy = height / 2.0;
  c.translation = {0, 0, 5};  // world origin 5 units in front of the camera
  return c;
}

// A square of side 2 * half in the plane z = z0 (world), facing the camera at z = -5.
Mesh square(float half, float z0) {
  Mesh m;
  m.positions = {{-half, -half, z0}, {half, -half, z0}, {half, half, z0}, {-half, half, z0}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

TEST(MeshCamera, undistortInvertsTheLensModel) {
  protocol::Camera c = frontCamera(640, 480);
  c.k1 = -0.08;
  c.k2 = 0.02;
  c.k3 = -0.001;
  MeshCamera camera(c, {0, 0, 0});
  for (double u : {0.5, 100.25, 320.0, 639.5}) {
    for (double v : {0.5, 240.0, 479.5}) {
      double x = 0, y = 0;
      ASSERT_TRUE(camera.undistortPixel(u, v, x, y));
      const auto back = camera.photoPixel(x, y);
      EXPECT_NEAR(back[0], u, 1e-6);
      EXPECT_NEAR(back[1], v, 1e-6);
    }
  }
}

TEST(MeshCamera, meshOriginIsFoldedIntoTheTranslation) {
  protocol::Camera c = frontCamera(64, 48);
  const Vec3d origin{1e6, -2e6, 300};
  c.translation = {-1e6, 2e6, -300 + 5};  // the same camera, seeing the world around `origin`
  MeshCamera camera(c, origin);
  const auto pc = camera.toCamera({0.5f, 0.25f, 0.0f});
  EXPECT_NEAR(pc[0], 0.5, 1e-9);
  EXPECT_NEAR(pc[1], 0.25, 1e-9);
  EXPECT_NEAR(pc[2], 5.0, 1e-9);
}

TEST(ViewMaps, depthIsCameraZAndCosineFollowsTheTilt) {
  RayScene scene(square(10, 0));
  MeshCamera camera(frontCamera(64, 48), {0, 0, 0});
  ViewMaps maps = renderViewMaps(scene, camera, 2);
  ASSERT_EQ(maps.depth.size(), 64u * 48u);
  for (float z : maps.depth) EXPECT_NEAR(z, 5.0f, 1e-4f);  // a fronto-parallel plane: z = 5 everywhere
  // The centre pixel looks straight at the plane; a corner pixel at angle atan(r / f).
  const std::size_t centre = 24 * 64 + 32;
  EXPECT_NEAR(maps.cosine[centre], 1.0f, 1e-3f);
  const double x = (0.5 - 32) / 64.0, y = (0.5 - 24) / 64.0;
  EXPECT_NEAR(maps.cosine[0], 1.0 / std::sqrt(1 + x * x + y * y), 1e-4);
  EXPECT_NEAR(maps.min_depth, 5.0f, 1e-4f);
}

TEST(ViewMaps, missesAreInfiniteAndAPhotoOfNothingHasNoSurface) {
  RayScene scene(square(0.5f, 0));
  protocol::Camera away = frontCamera(32, 24);
  away.rotation = {-1, 0, 0, 0, 1, 0, 0, 0, -1};  // turned around at the same centre (0, 0, -5)
  away.translation = {0, 0, -5};
  MeshCamera camera(away, {0, 0, 0});
  ViewMaps maps = renderViewMaps(scene, camera, 1);
  for (float z : maps.depth) EXPECT_TRUE(std::isinf(z));
  EXPECT_TRUE(std::isinf(maps.min_depth));
  UndistortedPhoto photo;
  photo.width = 32;
  photo.height = 24;
  photo.rgb.assign(32 * 24 * 3, 0.5f);
  photo.valid.assign(32 * 24, 1);
  MaskOptions options;
  options.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kFocus, ColorMask::kStencil};
  for (double w : computeWeightMap(maps, photo, 1.0, options, 1)) EXPECT_EQ(w, 0.0);
}

TEST(ViewMaps, undistortionNearTheSurfaceEqualsTheFullOneWhereMasksRead) {
  // A small square in the middle of a 128x96 distorted view: far corners hold no surface.
  RayScene scene(square(0.3f, 0));
  protocol::Camera c = frontCamera(128, 96);
  c.k1 = -0.05;
  c.k2 = 0.01;
  MeshCamera camera(c, {0, 0, 0});
  PhotoImage photo;
  photo.width = 128;
  photo.height = 96;
  photo.rgb.resize(photo.pixelCount() * 3);
  photo.alpha.resize(photo.pixelCount());
  for (std::size_t i = 0; i < photo.rgb.size(); ++i) photo.rgb[i] = static_cast<float>((i * 7919) % 251) / 250.0f;
  for (std::size_t i = 0; i < photo.alpha.size(); ++i) photo.alpha[i] = static_cast<float>(i % 3) / 2.0f;
  const ViewMaps maps = renderViewMaps(scene, camera, 2);
  const UndistortedPhoto full = undistortPhoto(photo, camera, 2);
  const int margin = 5;
  const UndistortedPhoto near = undistortPhoto(photo, camera, 2, &maps, margin);
  std::size_t compared = 0, skipped = 0;
  for (int y = 0; y < 96; ++y) {
    for (int x = 0; x < 128; ++x) {
      bool close = false;  // a surface pixel within `margin` (Chebyshev)
      for (int dy = -margin; dy <= margin && !close; ++dy) {
        for (int dx = -margin; dx <= margin && !close; ++dx) {
          const int xx = x + dx, yy = y + dy;
          close = xx >= 0 && yy >= 0 && xx < 128 && yy < 96 &&
                  std::isfinite(maps.depth[static_cast<std::size_t>(yy * 128 + xx)]);
        }
      }
      const std::size_t i = static_cast<std::size_t>(y * 128 + x);
      if (close) {
        ++compared;
        ASSERT_EQ(near.valid[i], full.valid[i]) << x << "," << y;
        ASSERT_EQ(near.alpha[i], full.alpha[i]) << x << "," << y;
        for (int ch = 0; ch < 3; ++ch) ASSERT_EQ(near.rgb[i * 3 + ch], full.rgb[i * 3 + ch]) << x << "," << y;
      } else if (!near.valid[i]) {
        ++skipped;
      }
    }
  }
  EXPECT_GT(compared, 500u);
  EXPECT_GT(skipped, 2000u);  // the corners far from the square were not resampled
}

// Left half of the image sees depth 5, right half depth 10: a silhouette at column 32.
ViewMaps steppedDepth(int w, int h) {
  ViewMaps maps;
  maps.width = w;
  maps.height = h;
  maps.depth.resize(static_cast<std::size_t>(w * h));
  maps.cosine.assign(maps.depth.size(), 1.0f);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) maps.depth[static_cast<std::size_t>(y * w + x)] = x < w / 2 ? 5.0f : 10.0f;
  }
  maps.min_depth = 5;
  return maps;
}

UndistortedPhoto flatPhoto(int w, int h, float value) {
  UndistortedPhoto p;
  p.width = w;
  p.height = h;
  p.rgb.assign(static_cast<std::size_t>(w * h * 3), value);
  p.valid.assign(static_cast<std::size_t>(w * h), 1);
  return p;
}

TEST(Masks, borderIsMinimalAtSilhouettesAndEdgesAndRampsToOne) {
  const int w = 64, h = 200;
  ViewMaps maps = steppedDepth(w, h);
  UndistortedPhoto photo = flatPhoto(w, h, 0.5f);
  MaskOptions options;
  options.border_ramp = 0.125;  // ramp over 8 pixels (0.125 * min(64, 200))
  std::vector<float> mask = borderMask(maps, photo, options);
  auto at = [&](int x, int y) { return mask[static_cast<std::size_t>(y * w + x)]; };
  const float lo = static_cast<float>(kMinimumMask);
  EXPECT_FLOAT_EQ(at(31, 100), lo);  // both sides of the depth step are silhouette pixels
  EXPECT_FLOAT_EQ(at(32, 100), lo);
  EXPECT_NEAR(at(31 - 4, 100), lo + (1 - lo) * 4.0f / 8.0f, 1e-5);  // linear in the distance
  EXPECT_NEAR(at(0, 100), lo + (1 - lo) * 0.5f / 8.0f, 1e-5);       // image edge: 0.5 px away
  EXPECT_NEAR(at(36, 0), lo + (1 - lo) * 0.5f / 8.0f, 1e-5);        // top edge
  EXPECT_FLOAT_EQ(at(16, 100), 1.0f);                               // 15 px from the step
  for (float m : mask) {
    EXPECT_GE(m, lo);
    EXPECT_LE(m, 1.0f);
  }
}

TEST(Masks, focusRanksASharpImageAboveABlurredOne) {
  const int w = 96, h = 96;
  UndistortedPhoto sharp = flatPhoto(w, h, 0);
  UndistortedPhoto blurred = flatPhoto(w, h, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float s = ((x / 6 + y / 6) % 2) ? 0.8f : 0.1f;
      // A smooth version of the same checker: the blurred photo.
      const float b = 0.45f + 0.35f * std::sin(x * 3.14159f / 48) * std::sin(y * 3.14159f / 48);
      for (int c = 0; c < 3; ++c) {
        sharp.rgb[static_cast<std::size_t>((y * w + x) * 3 + c)] = s;
        blurred.rgb[static_cast<std::size_t>((y * w + x) * 3 + c)] = b;
      }
    }
  }
  MaskOptions options;
  std::vector<float> fs = focusMask(sharp, options), fb = focusMask(blurred, options);
  double ms = 0, mb = 0;
  for (std::size_t i = 0; i < fs.size(); ++i) {
    EXPECT_GE(fs[i], static_cast<float>(kMinimumMask));
    EXPECT_LE(fs[i], 1.0f);
    ms += fs[i];
    mb += fb[i];
  }
  EXPECT_GT(ms / fs.size(), 0.9);
  EXPECT_LT(mb / fb.size(), 0.6 * ms / fs.size());
  // A flat image has no detail: the lowest focus everywhere.
  for (float f : focusMask(flatPhoto(w, h, 0.3f), options)) EXPECT_FLOAT_EQ(f, static_cast<float>(kMinimumMask));
}

TEST(Masks, stencilReadsAlphaAndTheMarkerColour) {
  UndistortedPhoto photo = flatPhoto(4, 1, 0.5f);
  photo.alpha = {1.0f, 0.0f, 0.25f, 1.0f};
  photo.rgb[9] = 1.0f;  // pixel 3: magenta (255, 0, 255)
  photo.rgb[10] = 0.0f;
  photo.rgb[11] = 1.0f;
  MaskOptions options;
  std::vector<float> mask = stencilMask(photo, options);
  EXPECT_EQ(mask, (std::vector<float>{1.0f, 0.0f, 0.25f, 0.0f}));
}

TEST(Masks, weightIsTheProductOfTheSelectedMasks) {
  const int w = 64, h = 48;
  ViewMaps maps = steppedDepth(w, h);
  for (std::size_t i = 0; i < maps.cosine.size(); ++i) maps.cosine[i] = 0.5f;
  UndistortedPhoto photo = flatPhoto(w, h, 0.5f);
  photo.valid[5] = 0;  // no photo data there
  MaskOptions options;
  options.masks = {ColorMask::kAngle, ColorMask::kDepth};
  std::vector<double> weights = computeWeightMap(maps, photo, 2.5, options, 2);
  EXPECT_DOUBLE_EQ(weights[10], 0.5 * (2.5 / 5.0) * (2.5 / 5.0));
  EXPECT_DOUBLE_EQ(weights[static_cast<std::size_t>(w - 1)], 0.5 * (2.5 / 10.0) * (2.5 / 10.0));
  EXPECT_EQ(weights[5], 0.0);
  options.masks = {};
  for (std::size_t i = 0; i < weights.size(); ++i) {
    EXPECT_EQ(computeWeightMap(maps, photo, 2.5, options, 1)[i], i == 5 ? 0.0 : 1.0);
    if (i > 3) break;
  }
}

}  // namespace
}  // namespace patina::bake::color
