// Issue 17: photo sets of a textured object that real campaigns make hard — lighting that
// changes between shots (with dark close-ups), an occluder in front of the object that is not
// in the mesh, misnamed photos, cameras in another axis convention — rendered by the synthetic
// generator (synthetic_photos.h) and by Blender, mapped with the robust blend and the
// harmonisation (the defaults) against the thesis's blend (legacy()) and the baselines.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <sstream>

#include <unistd.h>

#include "color/color_mapping.h"
#include "color/harmonization.h"
#include "color/synthetic_photos.h"

namespace patina::bake::color {
namespace {

using protocol::ColorMask;
namespace fs = std::filesystem;

fs::path processDir() { return fs::path(PATINA_BINARY_DIR) / "test-data" / ("robust-" + std::to_string(::getpid())); }

struct PhotoSet {
  std::vector<SyntheticShot> shots;
  fs::path dir;
  std::vector<ColorPhoto> photos;
};

struct Relief {
  TexturedMesh textured = makeTexturedRelief(140);
  RayScene scene{textured.mesh};
};

std::vector<ColorPhoto> photosFrom(const fs::path& dir) {
  std::ifstream in(dir / "cameras.json");
  std::stringstream s;
  s << in.rdbuf();
  auto rig = protocol::parsePatinaCameras(s.str());
  EXPECT_TRUE(rig.isOk()) << rig.status().toString();
  std::vector<ColorPhoto> photos;
  if (!rig.isOk()) return photos;
  for (const protocol::Camera& c : rig->cameras) photos.push_back({c, dir / c.image, 1.0, std::nullopt});
  return photos;
}

class RobustBlendTest : public ::testing::Test {
 public:
  static void TearDownTestSuite() {
    delete relief_;
    relief_ = nullptr;
    std::error_code ec;
    fs::remove_all(processDir(), ec);
  }
  static Relief& relief() {
    if (!relief_) relief_ = new Relief;
    return *relief_;
  }
  static std::vector<SyntheticShot> orbit() {
    return orbitShots(relief().textured.mesh, 8, 320, 240, {0, 0, 1}, 50, 2.6, -0.04, 0.01, 11);
  }
  static PhotoSet render(const std::string& name, std::vector<SyntheticShot> shots) {
    PhotoSet set;
    set.shots = std::move(shots);
    set.dir = processDir() / name;
    auto rig = writePhotoSet(relief().textured, relief().scene, set.shots, set.dir, 2);
    EXPECT_TRUE(rig.isOk()) << rig.status().toString();
    set.photos = photosFrom(set.dir);
    return set;
  }
  static Relief* relief_;
};
Relief* RobustBlendTest::relief_ = nullptr;

const std::vector<ColorMask> kCore{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder};

// The thesis's blend: weighted mean, no harmonisation, depth mask normalised over the set.
ColorMappingOptions legacy(std::vector<ColorMask> masks = kCore) {
  ColorMappingOptions o;
  o.masks.masks = std::move(masks);
  o.estimator = BlendEstimator::kMean;
  o.harmonize = false;
  o.depth_normalization = DepthNormalization::kSet;
  o.threads = 2;
  return o;
}

ColorMappingOptions defaults(std::vector<ColorMask> masks = kCore) {
  ColorMappingOptions o;
  o.masks.masks = std::move(masks);
  o.threads = 2;
  return o;
}

ColorMapping map(const std::vector<ColorPhoto>& photos, const ColorMappingOptions& options) {
  const Mesh& mesh = RobustBlendTest::relief_->textured.mesh;
  auto m = mapPhotoColors(RobustBlendTest::relief_->scene, mesh.origin, mesh.positions, mesh.normals, photos, options);
  EXPECT_TRUE(m.isOk()) << m.status().toString();
  return m.isOk() ? std::move(*m) : ColorMapping{};
}

// Mean ΔE*ab against the ground truth over the points `keep` selects and every mapping covers.
double meanError(const std::vector<const ColorMapping*>& all, const ColorMapping& m,
                 const std::function<bool(std::size_t)>& keep = nullptr) {
  const auto& truth = RobustBlendTest::relief_->textured.truth;
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < m.colors.size(); ++i) {
    bool covered = true;
    for (const ColorMapping* other : all) covered = covered && other->coverage[i] > 0;
    if (!covered || (keep && !keep(i))) continue;
    sum += deltaE76(m.colors[i], truth[i]);
    ++count;
  }
  EXPECT_GT(count, 50u);
  return count ? sum / static_cast<double>(count) : 0;
}

TEST_F(RobustBlendTest, underChangingLightTheBlendBeatsThePlainAverageAndTheMostFrontalPhoto) {
  std::vector<SyntheticShot> shots = orbit();
  lightUnevenly(shots, relief().textured.mesh, {1, 4}, 0.55, 7);
  const PhotoSet set = render("uneven", shots);
  // The most frontal photo: its optical axis closest to straight down onto the relief.
  std::size_t frontal = 0;
  for (std::size_t k = 0; k < set.photos.size(); ++k) {
    if (set.photos[k].camera.rotation[8] < set.photos[frontal].camera.rotation[8]) frontal = k;
  }
  const ColorMapping average = map(set.photos, legacy({}));
  const ColorMapping thesis = map(set.photos, legacy());
  const ColorMapping blend = map(set.photos, defaults());
  const ColorMapping single = map({set.photos[frontal]}, legacy());
  const std::vector<const ColorMapping*> all{&average, &thesis, &blend, &single};
  const double e_average = meanError(all, average), e_thesis = meanError(all, thesis), e_blend = meanError(all, blend),
               e_single = meanError(all, single);
  std::printf("[ uneven  ] plain average %.2f, thesis blend %.2f, most frontal photo (%s) %.2f, "
              "robust + harmonised %.2f\n",
              e_average, e_thesis, set.photos[frontal].camera.image.c_str(), e_single, e_blend);
  EXPECT_LT(e_blend, e_average);
  EXPECT_LT(e_blend, e_single);
  EXPECT_LT(e_blend, e_thesis);
  ASSERT_TRUE(blend.harmonization.has_value());
  EXPECT_TRUE((*blend.harmonization)["conditionNumber"].is_number());
  EXPECT_GE((*blend.harmonization)["conditionNumber"].get<double>(), 1.0);
  // Every photo's gain undoes its exposure, its cast and its mean shading up to one common factor
  // per channel (the median photo keeps its colours). The shading is grey: the chromatic part of
  // the gains (channel ratios) is the inverse of each photo's colour cast.
  for (std::size_t k = 1; k < set.shots.size(); ++k) {
    for (int c : {0, 2}) {
      auto chroma = [&](std::size_t j) { return set.shots[j].white_balance[c] / set.shots[j].white_balance[1]; };
      const double truth = chroma(0) / chroma(k);
      const double found =
          (blend.images[k].gain[c] / blend.images[k].gain[1]) / (blend.images[0].gain[c] / blend.images[0].gain[1]);
      EXPECT_NEAR(std::log(found), std::log(truth), 0.05) << "photo " << k << " channel " << c;
    }
  }
}

TEST_F(RobustBlendTest, theDepthMaskNoLongerLetsCloseUpsDominate) {
  std::vector<SyntheticShot> shots = orbit();
  lightUnevenly(shots, relief().textured.mesh, {1, 4}, 0.55, 7);
  const PhotoSet set = render("uneven-depth", shots);
  ColorMappingOptions set_wide = defaults(), photo = defaults(), capped = defaults();
  set_wide.depth_normalization = DepthNormalization::kSet;
  photo.depth_normalization = DepthNormalization::kPhoto;
  capped.depth_normalization = DepthNormalization::kCapped;
  const ColorMapping a = map(set.photos, set_wide), b = map(set.photos, photo), c = map(set.photos, capped);
  // Normalised over the set, a far photo's nearest point weighs (z_close / z_far)^2 of a
  // close-up's; capped, both reach 1.
  EXPECT_LT(a.images[0].max_weight, 0.5 * a.images[1].max_weight);
  EXPECT_GT(c.images[0].max_weight, 0.7 * c.images[1].max_weight);
  EXPECT_GT(c.images[1].depth_reference, 1.5 * c.z_near);
  EXPECT_DOUBLE_EQ(a.images[1].depth_reference, a.z_near);
  const std::vector<const ColorMapping*> all{&a, &b, &c};
  std::printf("[ depth   ] set %.2f, photo %.2f, capped %.2f\n", meanError(all, a), meanError(all, b),
              meanError(all, c));
}

TEST_F(RobustBlendTest, anOccluderThatIsNotInTheMeshIsVotedOut) {
  std::vector<SyntheticShot> clean_shots = orbit();
  clean_shots[3].occluder = false;
  std::vector<SyntheticShot> occluded_shots = orbit();
  occluded_shots[3].occluder = true;
  occluded_shots[3].occluder_stencil = false;  // nobody painted a stencil: no alpha at all
  const PhotoSet clean = render("clean", clean_shots), occluded = render("occluded", occluded_shots);
  // The region: points whose line of sight to camera 3 passes through the occluding sphere.
  const Sphere sphere = occluderSphere(relief().textured, occluded_shots[3]);
  const MeshCamera camera(occluded_shots[3].camera, relief().textured.mesh.origin);
  const Vec3f eye = camera.center();
  std::vector<std::uint8_t> region(relief().textured.mesh.positions.size(), 0);
  std::size_t in_region = 0;
  for (std::size_t i = 0; i < region.size(); ++i) {
    const Vec3f& p = relief().textured.mesh.positions[i];
    double d[3], oc[3];
    for (int c = 0; c < 3; ++c) {
      d[c] = p[c] - eye[c];
      oc[c] = sphere.centre[c] - eye[c];
    }
    const double len2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    const double t = std::clamp((oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2]) / len2, 0.0, 1.0);
    double dist2 = 0;
    for (int c = 0; c < 3; ++c)
      dist2 += (eye[c] + t * d[c] - sphere.centre[c]) * (eye[c] + t * d[c] - sphere.centre[c]);
    region[i] = dist2 < 0.9 * sphere.radius * sphere.radius;  // well inside (the rim mixes)
    in_region += region[i];
  }
  ASSERT_GT(in_region, 200u);
  auto inRegion = [&](std::size_t i) { return region[i] != 0; };
  const std::vector<ColorMask> masks{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder, ColorMask::kFocus};
  const ColorMapping clean_new = map(clean.photos, defaults(masks)),
                     occluded_new = map(occluded.photos, defaults(masks));
  const ColorMapping clean_old = map(clean.photos, legacy(masks)), occluded_old = map(occluded.photos, legacy(masks));
  const std::vector<const ColorMapping*> all{&clean_new, &occluded_new, &clean_old, &occluded_old};
  const double e_clean = meanError(all, clean_new, inRegion), e_occluded = meanError(all, occluded_new, inRegion);
  const double e_clean_old = meanError(all, clean_old, inRegion),
               e_occluded_old = meanError(all, occluded_old, inRegion);
  std::printf("[ occluder] region of %zu points: robust %.2f occluded vs %.2f without the occluder; thesis blend "
              "%.2f vs %.2f; photo 3 outlier fraction %.3f, coherence %.2f\n",
              in_region, e_occluded, e_clean, e_occluded_old, e_clean_old, occluded_new.images[3].outlier_fraction,
              occluded_new.images[3].harmonised_coherence);
  EXPECT_LE(e_occluded, 1.5 * e_clean);
  EXPECT_GT(e_occluded_old, 1.5 * e_clean_old);  // what the thesis's blend does with it
  // The robust blend sets aside a larger share of the occluded photo's samples than of the same
  // photo without the occluder.
  EXPECT_GT(occluded_new.images[3].outlier_fraction, clean_new.images[3].outlier_fraction + 0.1);
}

TEST_F(RobustBlendTest, misnamedPhotosAreFlaggedAndASwappedPairIsNamed) {
  std::vector<SyntheticShot> shots = orbit();
  shots[1].exposure = 1;  // an even set: only the names are wrong
  shots[1].white_balance = {1, 1, 1};
  shots[2].blur_sigma = 0;
  shots[3].occluder = false;
  const PhotoSet set = render("names", shots);
  const std::size_t n = set.photos.size();
  std::vector<ColorPhoto> rotated = set.photos, swapped = set.photos;
  for (std::size_t k = 0; k < n; ++k) rotated[k].file = set.photos[(k + 1) % n].file;
  std::swap(swapped[0].file, swapped[4].file);
  const ColorMapping good = map(set.photos, defaults());
  for (const ImageQuality& q : good.images) EXPECT_FALSE(q.flagged) << q.image << " " << q.harmonised_coherence;
  EXPECT_TRUE(good.warnings.empty());

  const ColorMapping r = map(rotated, defaults());
  for (const ImageQuality& q : r.images) {
    std::printf("[ rotated ] %s: coherence %.1f / %.1f harmonised%s%s\n", q.image.c_str(), q.coherence,
                q.harmonised_coherence, q.flagged ? " FLAGGED" : "",
                q.better_camera ? (" better at " + *q.better_camera).c_str() : "");
    EXPECT_TRUE(q.flagged) << q.image;
  }
  ASSERT_EQ(r.warnings.size(), 1u);
  EXPECT_NE(r.warnings[0].find("assigned to the wrong cameras"), std::string::npos) << r.warnings[0];
  EXPECT_EQ(r.toJson()["images"][0]["flagged"], true);

  const ColorMapping s = map(swapped, defaults());
  for (const ImageQuality& q : s.images) {
    std::printf("[ swapped ] %s: coherence %.1f%s%s\n", q.image.c_str(), q.harmonised_coherence,
                q.flagged ? " FLAGGED" : "", q.better_camera ? (" better at " + *q.better_camera).c_str() : "");
  }
  ASSERT_TRUE(s.images[0].better_camera.has_value());
  ASSERT_TRUE(s.images[4].better_camera.has_value());
  EXPECT_EQ(*s.images[0].better_camera, "shot_4.png");
  EXPECT_EQ(*s.images[4].better_camera, "shot_0.png");
  EXPECT_LT(s.images[0].better_coherence, 0.5 * s.images[0].own_coherence);
  EXPECT_NE(s.images[0].reasons.back().find("assigned to the wrong camera"), std::string::npos);
  for (std::size_t k : {1, 2, 3, 5, 6, 7}) EXPECT_FALSE(s.images[k].better_camera.has_value()) << k;
  const nlohmann::json j = s.toJson();
  EXPECT_EQ(j["images"][0]["betterCamera"]["camera"], "shot_4.png");
}

TEST_F(RobustBlendTest, camerasInAnotherAxisConventionSeeNothingAndAreFlagged) {
  std::vector<SyntheticShot> shots = orbit();
  const PhotoSet set = render("flipped", shots);
  std::vector<ColorPhoto> flipped = set.photos;
  for (ColorPhoto& p : flipped) {  // y and z flipped: R' = diag(1, -1, -1) R, t' = diag(1, -1, -1) t
    for (std::size_t c = 3; c < 9; ++c) p.camera.rotation[c] = -p.camera.rotation[c];
    p.camera.translation[1] = -p.camera.translation[1];
    p.camera.translation[2] = -p.camera.translation[2];
  }
  const ColorMapping m = map(flipped, defaults());
  EXPECT_EQ(m.covered_points, 0u);
  for (const ImageQuality& q : m.images) {
    EXPECT_EQ(q.points, 0u);
    EXPECT_TRUE(q.flagged);
    ASSERT_FALSE(q.reasons.empty());
    EXPECT_NE(q.reasons[0].find("axis convention"), std::string::npos) << q.reasons[0];
  }
}

TEST_F(RobustBlendTest, theLegacyKnobsGiveTheThesisBlendExactly) {
  // With the new parts off the second pass does not run: colours are West's running mean.
  std::vector<SyntheticShot> shots = orbit();
  const PhotoSet set = render("legacy", shots);
  const ColorMapping a = map(set.photos, legacy());
  ColorMappingOptions harmonised_off = defaults();
  harmonised_off.harmonize = false;
  harmonised_off.estimator = BlendEstimator::kMean;
  harmonised_off.depth_normalization = DepthNormalization::kSet;
  harmonised_off.sample_bytes = 1;  // irrelevant when nothing is gathered
  const ColorMapping b = map(set.photos, harmonised_off);
  ASSERT_EQ(a.colors.size(), b.colors.size());
  for (std::size_t i = 0; i < a.colors.size(); ++i) ASSERT_EQ(a.colors[i], b.colors[i]) << i;
  EXPECT_FALSE(a.harmonization.has_value());
  // Gathering in chunks of a few points gives the same colours as one chunk.
  ColorMappingOptions small = defaults(), large = defaults();
  small.sample_bytes = 24 * 50;
  const ColorMapping c = map(set.photos, small), d = map(set.photos, large);
  for (std::size_t i = 0; i < c.colors.size(); ++i) ASSERT_EQ(c.colors[i], d.colors[i]) << i;
  for (std::size_t k = 0; k < c.images.size(); ++k) {
    EXPECT_EQ(c.images[k].points, d.images[k].points);
    EXPECT_NEAR(c.images[k].coherence, d.images[k].coherence, 1e-9 * (1 + d.images[k].coherence));
  }
}

// --- the harmonisation solve on its own --------------------------------------------------------

TEST(Harmonization, recoversRelativeGainsDespiteOutliersAndReportsWhatItFixed) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0, 1);
  const std::vector<std::array<double, 3>> gains{
      {1.0, 1.0, 1.0}, {0.5, 0.6, 0.7}, {1.4, 1.2, 1.1}, {0.8, 0.8, 0.9}, {1.1, 0.9, 1.3}};
  std::vector<std::vector<HarmonizationSample>> points;
  for (int i = 0; i < 3000; ++i) {
    const Rgb truth{static_cast<float>(0.05 + 0.5 * unit(rng)), static_cast<float>(0.05 + 0.5 * unit(rng)),
                    static_cast<float>(0.05 + 0.5 * unit(rng))};
    std::vector<HarmonizationSample> samples;
    for (std::uint32_t k = 0; k < 5; ++k) {
      if (unit(rng) < 0.3) continue;
      HarmonizationSample s;
      s.image = k;
      s.weight = 0.2 + unit(rng);
      for (int c = 0; c < 3; ++c)
        s.color[c] = static_cast<float>(truth[c] * gains[k][c] * (1 + 0.02 * (unit(rng) - 0.5)));
      if (k == 2 && unit(rng) < 0.1) s.color = {0.9f, 0.05f, 0.05f};  // an occluder in 10% of photo 2
      samples.push_back(s);
    }
    points.push_back(samples);
  }
  points.push_back({{1.0, {0.3f, 0.3f, 0.3f}, 5}});  // photo 5 overlaps nothing
  const HarmonizationResult h = solveHarmonization(points, 6);
  for (std::size_t k = 0; k < 5; ++k) {
    for (int c = 0; c < 3; ++c) {
      // harmonised = gain * sample: gain_k * g_k is the same for every photo
      EXPECT_NEAR(h.gain[k][c] * gains[k][c] / (h.gain[0][c] * gains[0][c]), 1.0, 0.01) << k << " " << c;
    }
    EXPECT_EQ(h.solved[k], 1);
  }
  EXPECT_EQ(h.solved[5], 0);
  EXPECT_EQ(h.gain[5], (std::array<double, 3>{1, 1, 1}));
  EXPECT_GT(h.condition, 1.0);
  EXPECT_LT(h.condition, 1e8);  // the ridge keeps the isolated photo from making it singular
  const nlohmann::json j = h.toJson();
  EXPECT_EQ(j["photosWithoutOverlap"], 1);
  EXPECT_NE(j["fixed"].get<std::string>().find("median photo"), std::string::npos);
}

// --- photos rendered by an outside renderer: Blender (Cycles), headless -------------------------

TEST(BlenderPhotos, spotRenderedByCyclesUnderChangingLightAndWithAnOccluder) {
  if (std::system("blender --version > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "blender is not installed (deploy/install-deps.sh installs it)";
  }
  const fs::path data = fs::path(PATINA_SHARED_DATA) / "spot";
  auto loaded = loadTexturedObj(data / "spot_triangulated.obj", data / "spot_texture.png");
  ASSERT_TRUE(loaded.isOk()) << loaded.status().toString();
  const TexturedMesh& spot = *loaded;
  RayScene scene(spot.mesh);
  // 12 cameras around the cow (no lens distortion: Blender's pinhole), each lit differently:
  // the gains of lightUnevenly (exposure x colour cast); shot 3 has a red sphere in front.
  std::vector<SyntheticShot> shots = orbitShots(spot.mesh, 12, 320, 240, {0, 1, 0}, 15, 2.6, 0, 0, 11);
  lightUnevenly(shots, spot.mesh, {}, 1.0, 5);
  nlohmann::json spec = {{"cameras", nlohmann::json::array()}, {"shots", nlohmann::json::array()}};
  protocol::CameraRig all_cameras;
  for (const char* variant : {"clean_", "occluded_"}) {
    protocol::CameraRig& rig = all_cameras;
    for (std::size_t k = 0; k < shots.size(); ++k) {
      protocol::Camera camera = shots[k].camera;
      camera.image = variant + camera.image;
      rig.cameras.push_back(camera);
      nlohmann::json shot = {
          {"gain",
           {shots[k].exposure * shots[k].white_balance[0], shots[k].exposure * shots[k].white_balance[1],
            shots[k].exposure * shots[k].white_balance[2]}},
          {"occluder", nullptr}};
      if (k == 3 && std::string(variant) == "occluded_") {
        const Sphere s = occluderSphere(spot, shots[k]);
        shot["occluder"] = {{"centre", {s.centre[0], s.centre[1], s.centre[2]}}, {"radius", s.radius}};
      }
      spec["shots"].push_back(shot);
    }
  }
  spec["cameras"] = protocol::cameraRigToJson(all_cameras)["cameras"];
  const fs::path dir = processDir() / "blender";
  fs::create_directories(dir);
  std::ofstream(dir / "shots.json") << spec.dump();
  const std::string command = "blender -b --python-exit-code 1 -P '" +
                              (fs::path(PATINA_SOURCE_DIR) / "tests/unit/color/blender_photos.py").string() + "' -- '" +
                              (data / "spot_triangulated.obj").string() + "' '" + (data / "spot_texture.png").string() +
                              "' '" + (dir / "shots.json").string() + "' '" + dir.string() + "' > '" +
                              (dir / "blender.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << "blender failed: see " << (dir / "blender.log");
  auto rig = protocol::parsePatinaCameras(protocol::cameraRigToJson(all_cameras).dump());
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  std::vector<ColorPhoto> clean, occluded;
  for (std::size_t k = 0; k < rig->cameras.size(); ++k) {
    (k < shots.size() ? clean : occluded).push_back({rig->cameras[k], dir / rig->cameras[k].image, 1.0, std::nullopt});
  }
  auto mapWith = [&](const std::vector<ColorPhoto>& photos, const ColorMappingOptions& options) {
    auto m = mapPhotoColors(scene, spot.mesh.origin, spot.mesh.positions, spot.mesh.normals, photos, options);
    EXPECT_TRUE(m.isOk()) << m.status().toString();
    return m.isOk() ? std::move(*m) : ColorMapping{};
  };
  ColorMappingOptions best = legacy();
  best.mode = BlendMode::kBestSingle;
  const ColorMapping average = mapWith(clean, legacy({})), single = mapWith(clean, best),
                     thesis = mapWith(clean, legacy()), blend = mapWith(clean, defaults());
  const ColorMapping occluded_blend = mapWith(occluded, defaults()), occluded_thesis = mapWith(occluded, legacy());
  const std::vector<const ColorMapping*> all{&average, &single, &thesis, &blend, &occluded_blend, &occluded_thesis};
  // The occluder's region (lines of sight to camera 3 through the sphere).
  const Sphere sphere = occluderSphere(spot, shots[3]);
  const Vec3f eye = MeshCamera(shots[3].camera, spot.mesh.origin).center();
  auto inRegion = [&](std::size_t i) {
    const Vec3f& p = spot.mesh.positions[i];
    double len2 = 0, dot = 0, dist2 = 0;
    for (int c = 0; c < 3; ++c) {
      len2 += (p[c] - eye[c]) * (p[c] - eye[c]);
      dot += (sphere.centre[c] - eye[c]) * (p[c] - eye[c]);
    }
    const double t = std::clamp(dot / len2, 0.0, 1.0);
    for (int c = 0; c < 3; ++c) {
      const double x = eye[c] + t * (p[c] - eye[c]) - sphere.centre[c];
      dist2 += x * x;
    }
    // A consensus needs a majority: where only one other photo sees the point besides the
    // occluded one, no blend can tell which of the two is right.
    return dist2 < 0.9 * sphere.radius * sphere.radius && blend.coverage[i] >= 3;
  };
  auto error = [&](const ColorMapping& m, bool region) {
    double sum = 0;
    std::size_t count = 0;
    for (std::size_t i = 0; i < m.colors.size(); ++i) {
      bool covered = true;
      for (const ColorMapping* other : all) covered = covered && other->coverage[i] > 0;
      if (!covered || (region && !inRegion(i))) continue;
      sum += deltaE76(m.colors[i], spot.truth[i]);
      ++count;
    }
    EXPECT_GT(count, region ? 30u : 1000u);
    return count ? sum / static_cast<double>(count) : 0;
  };
  std::printf("[ blender ] changing light: plain average %.2f, best single photo %.2f, thesis blend %.2f, "
              "robust + harmonised %.2f; occluder region: robust %.2f vs %.2f without it, thesis blend %.2f\n",
              error(average, false), error(single, false), error(thesis, false), error(blend, false),
              error(occluded_blend, true), error(blend, true), error(occluded_thesis, true));
  EXPECT_LT(error(blend, false), error(average, false));
  EXPECT_LT(error(blend, false), error(single, false));
  EXPECT_LT(error(blend, false), error(thesis, false));
  EXPECT_LE(error(occluded_blend, true), 1.5 * error(blend, true));
}

}  // namespace
}  // namespace patina::bake::color
