// Ground-truth tests of the colour bake: synthetic photo sets of a textured mesh with known
// cameras (synthetic_photos.h), mapped back, compared with the texture at each vertex in ΔE*ab.
#include "color/color_mapping.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>

#include <unistd.h>

#include "color/synthetic_photos.h"
#include "test_files.h"

namespace patina::bake::color {
namespace {

using protocol::ColorMask;
namespace fs = std::filesystem;
using testsupport::filesOpenIn;
using testsupport::readFile;

struct PhotoSet {
  TexturedMesh textured;
  std::unique_ptr<RayScene> scene;
  fs::path dir;
  std::vector<ColorPhoto> photos;  // read back from dir/cameras.json
};

std::vector<ColorPhoto> photosFrom(const fs::path& dir) {
  auto rig = protocol::parsePatinaCameras(readFile(dir / "cameras.json"));
  EXPECT_TRUE(rig.isOk()) << rig.status().toString();
  std::vector<ColorPhoto> photos;
  if (!rig.isOk()) return photos;
  for (const protocol::Camera& c : rig->cameras) photos.push_back({c, dir / c.image, 1.0, std::nullopt});
  return photos;
}

fs::path processDir();

PhotoSet makeSet(TexturedMesh textured, const std::string& name, const Vec3f& up, double elevation) {
  PhotoSet set;
  set.textured = std::move(textured);
  set.scene = std::make_unique<RayScene>(set.textured.mesh);
  set.dir = processDir() / name;
  auto shots = orbitShots(set.textured.mesh, 8, 320, 240, up, elevation, 2.6, -0.04, 0.01, 11);
  auto rig = writePhotoSet(set.textured, *set.scene, shots, set.dir, 2);
  EXPECT_TRUE(rig.isOk()) << rig.status().toString();
  set.photos = photosFrom(set.dir);
  return set;
}

// Each test process (ctest runs every TEST in its own) renders what it uses into its own folder,
// so parallel test processes never read each other's half-written photos.
fs::path processDir() { return fs::path(PATINA_BINARY_DIR) / "test-data" / ("color-" + std::to_string(::getpid())); }

class ColorMappingTest : public ::testing::Test {
 protected:
  static void TearDownTestSuite() {
    delete relief_;
    delete spot_;
    relief_ = spot_ = nullptr;
    std::error_code ec;
    fs::remove_all(processDir(), ec);
  }
  static PhotoSet& relief() {
    if (!relief_) relief_ = new PhotoSet(makeSet(makeTexturedRelief(140), "relief", {0, 0, 1}, 50));
    return *relief_;
  }
  static PhotoSet& spot() {
    if (!spot_) {
      const fs::path dir = fs::path(PATINA_SHARED_DATA) / "spot";
      if (!fs::exists(dir / "spot_triangulated.obj")) {
        ADD_FAILURE() << "../shared/data/spot is missing: the colour ground-truth tests need it";
      }
      auto textured = loadTexturedObj(dir / "spot_triangulated.obj", dir / "spot_texture.png");
      EXPECT_TRUE(textured.isOk()) << textured.status().toString();
      spot_ = new PhotoSet(makeSet(textured.isOk() ? std::move(*textured) : TexturedMesh{}, "spot", {0, 1, 0}, 15));
    }
    return *spot_;
  }
  static PhotoSet* relief_;
  static PhotoSet* spot_;
};
PhotoSet* ColorMappingTest::relief_ = nullptr;
PhotoSet* ColorMappingTest::spot_ = nullptr;

// The thesis's blend (weighted mean, no harmonisation, depth mask normalised over the set): these
// tests are about the masks and the report of ch. 3; the parts of issue 17 (on by default) are
// tested in robust_blend_test.cpp.
ColorMapping run(const PhotoSet& set, std::vector<ColorMask> masks, BlendMode mode = BlendMode::kWeightedMean,
                 const std::vector<ColorPhoto>& photos = {}) {
  ColorMappingOptions options;
  options.estimator = BlendEstimator::kMean;
  options.harmonize = false;
  options.depth_normalization = DepthNormalization::kSet;
  options.masks.masks = std::move(masks);
  options.mode = mode;
  options.threads = 2;
  const auto& mesh = set.textured.mesh;
  auto result = mapPhotoColors(*set.scene, mesh.origin, mesh.positions, mesh.normals,
                               photos.empty() ? set.photos : photos, options);
  EXPECT_TRUE(result.isOk()) << result.status().toString();
  return result.isOk() ? std::move(*result) : ColorMapping{};
}

struct Accuracy {
  double mean = 0, p95 = 0;
  std::size_t points = 0;
};

// ΔE*ab against the ground truth over the points every mapping in `all` covers.
Accuracy accuracy(const PhotoSet& set, const ColorMapping& mapping, const std::vector<const ColorMapping*>& all) {
  std::vector<double> errors;
  for (std::size_t i = 0; i < mapping.colors.size(); ++i) {
    bool everywhere = true;
    for (const ColorMapping* m : all) everywhere = everywhere && m->coverage[i] > 0;
    if (!everywhere) continue;
    errors.push_back(deltaE76(mapping.colors[i], set.textured.truth[i]));
  }
  Accuracy a;
  a.points = errors.size();
  if (errors.empty()) return a;
  for (double e : errors) a.mean += e;
  a.mean /= static_cast<double>(errors.size());
  std::sort(errors.begin(), errors.end());
  a.p95 = errors[static_cast<std::size_t>(0.95 * static_cast<double>(errors.size() - 1))];
  return a;
}

void expectMaskedBlendBeatsBaselines(const PhotoSet& set) {
  const std::vector<ColorMask> core{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder};
  const std::vector<ColorMask> full{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil,
                                    ColorMask::kFocus};
  ColorMapping best = run(set, core, BlendMode::kBestSingle);
  ColorMapping average = run(set, {});
  ColorMapping angle = run(set, {ColorMask::kAngle});
  ColorMapping masked_core = run(set, core);
  ColorMapping masked = run(set, full);
  const std::vector<const ColorMapping*> all{&best, &average, &angle, &masked_core, &masked};
  const Accuracy a_best = accuracy(set, best, all), a_avg = accuracy(set, average, all),
                 a_angle = accuracy(set, angle, all), a_core = accuracy(set, masked_core, all),
                 a_full = accuracy(set, masked, all);
  ASSERT_GT(a_full.points, set.textured.mesh.positions.size() / 3);
  std::printf("[ ΔE*ab  ] %s (%zu points): best single %.2f/%.2f, average %.2f/%.2f, angle %.2f/%.2f, "
              "core %.2f/%.2f, core+focus+stencil %.2f/%.2f (mean/p95)\n",
              set.dir.filename().c_str(), a_full.points, a_best.mean, a_best.p95, a_avg.mean, a_avg.p95, a_angle.mean,
              a_angle.p95, a_core.mean, a_core.p95, a_full.mean, a_full.p95);
  EXPECT_LT(a_full.mean, a_best.mean);
  EXPECT_LT(a_full.mean, a_avg.mean);
  EXPECT_LT(a_full.p95, a_avg.p95);
  EXPECT_LT(a_full.mean, a_angle.mean);
  for (const ColorMapping* m : all) {
    for (std::size_t i = 0; i < m->colors.size(); ++i) {
      for (float c : m->colors[i]) ASSERT_TRUE(std::isfinite(c));
    }
  }
}

TEST_F(ColorMappingTest, maskedBlendBeatsBestSingleAndPlainAverageOnRelief) {
  expectMaskedBlendBeatsBaselines(relief());
}

TEST_F(ColorMappingTest, maskedBlendBeatsBestSingleAndPlainAverageOnSpot) { expectMaskedBlendBeatsBaselines(spot()); }

TEST_F(ColorMappingTest, qualityReportFlagsTheBiasedImage) {
  ColorMapping m = run(relief(), {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil});
  ASSERT_EQ(m.images.size(), 8u);
  std::size_t worst = 0;
  for (std::size_t k = 0; k < m.images.size(); ++k) {
    const ImageQuality& q = m.images[k];
    EXPECT_GT(q.points, 0u) << q.image;
    EXPECT_GT(q.max_weight, 0.0);
    EXPECT_LE(q.max_weight, 1.0);
    EXPECT_LE(q.min_weight, q.mean_weight);
    EXPECT_LE(q.mean_weight, q.max_weight);
    if (q.coherence > m.images[worst].coherence) worst = k;
  }
  EXPECT_EQ(m.images[worst].image, "shot_1.png");  // exposure x1.45 and a warm white balance
  // Flagged: the biased image and the blurred one (this blend has no focus mask, so its soft
  // edges disagree with the others); the occluded one is stencilled and stays coherent.
  std::vector<std::string> flagged_names;
  std::size_t flagged = 0;
  for (const ImageQuality& q : m.images) {
    flagged += q.flagged;
    if (q.flagged) flagged_names.push_back(q.image);
    std::printf("[ quality ] %s: points %llu, weight %.3g..%.3g mean %.3g, coherence %.2f%s\n", q.image.c_str(),
                static_cast<unsigned long long>(q.points), q.min_weight, q.max_weight, q.mean_weight, q.coherence,
                q.flagged ? " FLAGGED" : "");
  }
  EXPECT_EQ(flagged, 2u);
  EXPECT_EQ(flagged_names, (std::vector<std::string>{"shot_1.png", "shot_2.png"}));
  // The proposed correction of the biased image undoes most of its bias (x1.45, white balance
  // 1.1 / 1.0 / 0.8): the blended target still carries that image's share of it.
  ASSERT_TRUE(m.images[1].correction.has_value());
  // Two hues of a checker: clustered colours, so the fit is regularised (or proposed), not refused.
  EXPECT_NE(m.images[1].correction->kind, ColorCorrection::Kind::kRefused) << m.images[1].correction->reason;
  EXPECT_GT(m.images[1].correction->condition, 1.0);
  const Rgb truth{0.30f, 0.20f, 0.10f};
  const Rgb biased{truth[0] * 1.45f * 1.10f, truth[1] * 1.45f, truth[2] * 1.45f * 0.80f};
  const Rgb corrected = applyColorCorrection(*m.images[1].correction, biased);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(corrected[c], truth[c], 0.15 * truth[c]) << c;
  EXPECT_FALSE(m.images[0].correction.has_value());  // only flagged images get one
  const nlohmann::json metrics = m.toJson();
  EXPECT_EQ(metrics["images"][1]["flagged"], true);
  EXPECT_NE(metrics["images"][1]["correction"]["status"], "refused");
  EXPECT_TRUE(metrics["images"][1]["correction"]["conditionNumber"].is_number());
  EXPECT_EQ(metrics["points"], relief().textured.mesh.positions.size());
}

TEST_F(ColorMappingTest, applyingTheProposedCorrectionMakesTheImageCoherent) {
  const std::vector<ColorMask> masks{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil};
  ColorMapping before = run(relief(), masks);
  ASSERT_TRUE(before.images[1].correction.has_value());
  std::vector<ColorPhoto> photos = relief().photos;
  photos[1].correction = before.images[1].correction->matrix;  // staff accept it; bakeColor re-runs
  ColorMapping after = run(relief(), masks, BlendMode::kWeightedMean, photos);
  EXPECT_LT(after.images[1].coherence, 0.5 * before.images[1].coherence);
  EXPECT_FALSE(after.images[1].flagged);
}

TEST_F(ColorMappingTest, excludingAnImageRemovesItsInfluence) {
  std::vector<ColorPhoto> photos = relief().photos;
  photos[1].weight_scale = 0;  // staff excluded the biased image
  ColorMapping without =
      run(relief(), {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder}, BlendMode::kWeightedMean, photos);
  EXPECT_EQ(without.images[1].points, 0u);
  photos[1].weight_scale = 0.25;
  ColorMapping quarter =
      run(relief(), {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder}, BlendMode::kWeightedMean, photos);
  EXPECT_NEAR(quarter.images[1].max_weight,
              0.25 * run(relief(), {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder}).images[1].max_weight,
              1e-6);
}

TEST_F(ColorMappingTest, uncoveredPointsGetNoColour) {
  // One camera: most of the spot's far side is seen by no photo.
  std::vector<ColorPhoto> one{spot().photos[0]};
  ColorMapping m =
      run(spot(), {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder}, BlendMode::kWeightedMean, one);
  std::size_t uncovered = 0;
  for (std::size_t i = 0; i < m.colors.size(); ++i) {
    if (m.coverage[i] != 0) continue;
    ++uncovered;
    EXPECT_EQ(m.colors[i], (Rgb{0, 0, 0}));
  }
  EXPECT_GT(uncovered, m.colors.size() / 3);
  EXPECT_EQ(m.covered_points + uncovered, m.colors.size());
  for (std::uint8_t c : m.coverage) EXPECT_LE(c, 1);
}

TEST_F(ColorMappingTest, resultDoesNotChangeWhenTheModelMovesFarFromTheOrigin) {
  // The same scan at UTM-size coordinates: origin moved by 1e6, cameras moved with it.
  const Vec3d origin{1.0e6, 2.0e6, 350.0};
  std::vector<ColorPhoto> moved = relief().photos;
  for (ColorPhoto& p : moved) {
    const auto& r = p.camera.rotation;
    for (int i = 0; i < 3; ++i) {
      p.camera.translation[static_cast<std::size_t>(i)] -=
          r[3 * i] * origin[0] + r[3 * i + 1] * origin[1] + r[3 * i + 2] * origin[2];
    }
  }
  ColorMappingOptions options;
  options.threads = 2;
  const auto& mesh = relief().textured.mesh;
  auto far = mapPhotoColors(*relief().scene, origin, mesh.positions, mesh.normals, moved, options);
  auto near = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, relief().photos, options);
  ASSERT_TRUE(far.isOk() && near.isOk());
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    ASSERT_EQ(far->coverage[i], near->coverage[i]);
    for (int c = 0; c < 3; ++c) ASSERT_NEAR(far->colors[i][c], near->colors[i][c], 1e-5);
  }
}

TEST_F(ColorMappingTest, rejectsAPhotoWhoseSizeDiffersFromItsCamera) {
  std::vector<ColorPhoto> photos{relief().photos[2]};
  photos[0].camera.width = 321;
  ColorMappingOptions options;
  const auto& mesh = relief().textured.mesh;
  auto result = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, photos, options);
  ASSERT_FALSE(result.isOk());
  EXPECT_EQ(result.status().message(), "shot_2.png: photo is 320x240 but camera 0 (shot_2.png) is 321x240");
  photos[0] = relief().photos[2];
  photos[0].file = relief().dir / "missing.png";
  auto missing = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, photos, options);
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().code(), protocol::StatusCode::kNotFound);
}

// --- out-of-core (§3.7): packed per-image tiles through a bounded LRU ------------------------

std::size_t entriesUnder(const fs::path& dir) {
  std::size_t count = 0;
  std::error_code ec;
  if (!fs::exists(dir, ec)) return 0;
  for (const auto& entry : fs::directory_iterator(dir, ec)) count += !entry.path().empty();
  return count;
}

TEST_F(ColorMappingTest, aTinyTileCacheGivesExactlyTheColoursOfAnUnboundedOne) {
  const auto& mesh = relief().textured.mesh;
  const fs::path temp = processDir() / "packed-tiny";
  fs::create_directories(temp);
  ColorMappingOptions unbounded;
  unbounded.masks.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kStencil,
                           ColorMask::kFocus};
  unbounded.threads = 2;
  unbounded.cache_bytes = std::numeric_limits<std::size_t>::max();
  unbounded.temp_dir = temp;
  ColorMappingOptions tiny = unbounded;
  tiny.cache_bytes = 1;  // one tile resident at a time: every other access goes to the packed files
  tiny.tile_size = 16;   // and a different tiling: the apron makes the footprint the same
  std::size_t files_seen = 0;
  tiny.on_progress = [&](double) { files_seen = std::max(files_seen, filesOpenIn(temp)); };
  auto a = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, relief().photos, unbounded);
  ASSERT_TRUE(a.isOk()) << a.status().toString();
  EXPECT_EQ(filesOpenIn(temp), 0u);
  auto b = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, relief().photos, tiny);
  ASSERT_TRUE(b.isOk()) << b.status().toString();
  ASSERT_EQ(a->colors.size(), b->colors.size());
  EXPECT_GT(a->covered_points, mesh.positions.size() / 2);
  for (std::size_t i = 0; i < a->colors.size(); ++i) {
    ASSERT_EQ(a->coverage[i], b->coverage[i]) << i;
    for (int c = 0; c < 3; ++c) ASSERT_EQ(a->colors[i][c], b->colors[i][c]) << i;
  }
  for (std::size_t k = 0; k < a->images.size(); ++k) {
    EXPECT_EQ(a->images[k].points, b->images[k].points);
    EXPECT_EQ(a->images[k].flagged, b->images[k].flagged);
    EXPECT_NEAR(a->images[k].coherence, b->images[k].coherence, 1e-9 * (1 + a->images[k].coherence));
  }
  // The unbounded cache never spills; the tiny one evicts, writes and reads back, and never
  // holds more than one tile (17 x 17 pixels with the apron, 20 bytes each).
  EXPECT_GT(a->cache.tiles, 0u);
  EXPECT_EQ(a->cache.evictions, 0u);
  EXPECT_EQ(a->cache.tiles_written, 0u);
  EXPECT_EQ(a->cache.misses, 0u);
  EXPECT_GT(a->cache.hits, 0u);
  EXPECT_GT(b->cache.evictions, b->cache.tiles / 2);
  EXPECT_GT(b->cache.tiles_written, 0u);
  EXPECT_GT(b->cache.misses, 0u);
  EXPECT_GT(b->cache.bytes_read, 0u);
  EXPECT_LE(b->cache.peak_resident_bytes, 17u * 17u * sizeof(PackedPixel));
  EXPECT_GT(b->cache.empty_tiles, 0u);  // the sky around the relief is not stored
  EXPECT_GT(files_seen, 0u);            // packed files were open while mapping...
  EXPECT_EQ(filesOpenIn(temp), 0u);     // ...and are closed on success,
  EXPECT_EQ(entriesUnder(temp), 0u);    // with never a name in the folder
  const nlohmann::json metrics = b->toJson();
  EXPECT_EQ(metrics["packedTiles"]["evictions"], b->cache.evictions);
  EXPECT_EQ(metrics["packedTiles"]["limitBytes"], 1);
}

TEST_F(ColorMappingTest, packedFilesAreRemovedOnFailureAndCancellation) {
  const auto& mesh = relief().textured.mesh;
  const fs::path temp = processDir() / "packed-abort";
  fs::create_directories(temp);
  ColorMappingOptions options;
  options.threads = 2;
  options.cache_bytes = 1;
  options.tile_size = 16;
  options.temp_dir = temp;
  std::size_t files_seen = 0, progress_calls = 0;
  options.on_progress = [&](double) {
    ++progress_calls;
    files_seen = std::max(files_seen, filesOpenIn(temp));
  };
  options.cancelled = [&] { return progress_calls >= 3; };
  auto cancelled = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, relief().photos, options);
  ASSERT_FALSE(cancelled.isOk());
  EXPECT_EQ(cancelled.status().message(), "bake cancelled");
  EXPECT_GT(files_seen, 0u);
  EXPECT_EQ(entriesUnder(temp), 0u);

  // A photo that cannot be read after three have been packed (and spilled).
  std::vector<ColorPhoto> photos = relief().photos;
  photos[3].file = relief().dir / "missing.png";
  options.cancelled = nullptr;
  files_seen = progress_calls = 0;
  auto failed = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, photos, options);
  ASSERT_FALSE(failed.isOk());
  EXPECT_EQ(failed.status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(failed.status().message(), (relief().dir / "missing.png").string() + ": photo not found");
  EXPECT_EQ(progress_calls, 3u);
  EXPECT_GT(files_seen, 0u);
  EXPECT_EQ(entriesUnder(temp), 0u);
}

TEST(PackedViewStore, reportsAnUnusableDirectory) {
  const fs::path file = processDir() / "not-a-directory";
  fs::create_directories(processDir());
  std::ofstream(file) << "x";
  PackedViewStore store(file, 1, 16, 1);
  EXPECT_EQ(store.status().code(), protocol::StatusCode::kIoError);
  EXPECT_EQ(store.status().message(), file.string() + ": cannot hold the packed images (not a directory)");
  std::error_code ec;
  fs::remove(file, ec);
}

// --- stability: grazing views, silhouettes, photos that see nothing ---------------------------

TEST_F(ColorMappingTest, grazingCamerasAndBlindPhotosLeaveNoNaN) {
  const auto& mesh = relief().textured.mesh;
  // A camera 0.3 degrees above the relief's mean plane, looking across it, and one looking away.
  std::vector<SyntheticShot> shots = orbitShots(mesh, 4, 160, 120, {0, 0, 1}, 0.3 + 18, 2.6, 0, 0, 5);
  SyntheticShot grazing = shots[0];  // elevation 0.3 degrees (the orbit alternates -18, 0, +18)
  SyntheticShot away = shots[1];
  away.camera.image = "away.png";
  // Turn around on the spot: R' = diag(-1, 1, -1) R, t' = diag(-1, 1, -1) t keeps the centre.
  for (int k = 0; k < 3; ++k) {
    away.camera.rotation[static_cast<std::size_t>(k)] *= -1;
    away.camera.rotation[static_cast<std::size_t>(6 + k)] *= -1;
  }
  away.camera.translation = {-away.camera.translation[0], away.camera.translation[1], -away.camera.translation[2]};
  const fs::path dir = processDir() / "grazing";
  auto rig = writePhotoSet(relief().textured, *relief().scene, {grazing, away}, dir, 2);
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  ColorMappingOptions options;
  options.masks.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kFocus,
                         ColorMask::kStencil};
  options.threads = 2;
  auto m = mapPhotoColors(*relief().scene, mesh.origin, mesh.positions, mesh.normals, photosFrom(dir), options);
  ASSERT_TRUE(m.isOk()) << m.status().toString();
  for (std::size_t i = 0; i < m->colors.size(); ++i) {
    for (float c : m->colors[i]) ASSERT_TRUE(std::isfinite(c)) << i;
  }
  EXPECT_GT(m->images[0].points, 0u);
  EXPECT_EQ(m->images[1].points, 0u);  // sees nothing
  for (const ImageQuality& q : m->images) {
    EXPECT_TRUE(std::isfinite(q.mean_weight) && std::isfinite(q.coherence));
  }
}

TEST(ColorMappingSilhouette, pointsExactlyOnADepthDiscontinuityStayFinite) {
  // A small square in front of a large one: the small square's corners and edges lie exactly
  // on the silhouette seen by a camera straight in front.
  Mesh mesh;
  mesh.positions = {{-0.25f, -0.25f, 0}, {0.25f, -0.25f, 0}, {0.25f, 0.25f, 0}, {-0.25f, 0.25f, 0},
                    {-2, -2, 1},         {2, -2, 1},         {2, 2, 1},         {-2, 2, 1}};
  mesh.normals.assign(8, Vec3f{0, 0, -1});
  mesh.triangles = {{0, 2, 1}, {0, 3, 2}, {4, 6, 5}, {4, 7, 6}};
  RayScene scene(mesh);
  protocol::Camera camera;
  camera.image = "front.png";
  camera.width = 64;
  camera.height = 64;
  camera.fx = camera.fy = 64;
  camera.cx = camera.cy = 32;  // pixel edges fall exactly on the square's edges
  camera.translation = {0, 0, 2};
  PhotoImage photo;
  photo.width = photo.height = 64;
  photo.rgb.assign(64 * 64 * 3, 0.0f);
  for (std::size_t i = 0; i < photo.pixelCount(); ++i) photo.rgb[i * 3] = (i % 64 >= 24 && i % 64 < 40) ? 1.0f : 0.2f;
  const fs::path dir = processDir() / "silhouette";
  fs::create_directories(dir);
  ASSERT_TRUE(writePhoto(photo, dir / "front.png").isOk());
  ColorMappingOptions options;
  options.masks.masks = {ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kFocus};
  auto m = mapPhotoColors(scene, mesh.origin, mesh.positions, mesh.normals,
                          {{camera, dir / "front.png", 1.0, std::nullopt}}, options);
  ASSERT_TRUE(m.isOk()) << m.status().toString();
  for (std::size_t i = 0; i < 8; ++i) {
    for (float c : m->colors[i]) EXPECT_TRUE(std::isfinite(c));
    EXPECT_LE(m->colors[i][0], 1.0f + 1e-6f);
  }
  EXPECT_GT(m->coverage[0], 0);  // the front square's corners are seen
  EXPECT_EQ(m->coverage[4], 0);  // the back square's corners are outside the image
  std::error_code ec;
  fs::remove_all(processDir(), ec);
}

}  // namespace
}  // namespace patina::bake::color
