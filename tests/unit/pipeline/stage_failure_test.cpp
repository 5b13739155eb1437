// Issue 12: an exception on a worker thread of any stage's parallel loop fails the bake with its
// message (runBake's Status, which the job runner reports as the failed job's error) instead of
// terminating patina-bake. The exception is raised by parallel_for.h's test seam on the first
// worker thread the stage starts, after its stage has begun.
#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "color/synthetic_photos.h"
#include "color/view_maps.h"
#include "generate/generate.h"
#include "parallel_for.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

TEST(StageFailure, anExceptionOnAViewMapsWorkerThreadReachesTheCaller) {
  Mesh square;
  square.positions = {{-10, -10, 0}, {10, -10, 0}, {10, 10, 0}, {-10, 10, 0}};
  square.triangles = {{0, 1, 2}, {0, 2, 3}};
  const RayScene scene(square);
  protocol::Camera c;
  c.width = 640;  // 1,200 blocks of 16x16 rays: enough for two threads
  c.height = 480;
  c.fx = c.fy = 640;
  c.cx = 320;
  c.cy = 240;
  c.translation = {0, 0, 5};
  const color::MeshCamera camera(c, {0, 0, 0});
  failNextWorkerForTesting("view maps: worker thread failed");
  try {
    (void)color::renderViewMaps(scene, camera, 2);
    FAIL() << "no exception reached the caller";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "view maps: worker thread failed");
  }
  // The pool is usable again and gives the same maps as before.
  const color::ViewMaps maps = color::renderViewMaps(scene, camera, 2);
  for (float z : maps.depth) EXPECT_NEAR(z, 5.0f, 1e-4f);
}

class StageFailureTest : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_stage_failure_" + std::to_string(::getpid()) + "_" + GetParam());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const color::TexturedMesh relief = color::makeTexturedRelief(60);
    const RayScene scene(relief.mesh);
    auto shots = color::orbitShots(relief.mesh, 4, 160, 120, {0, 0, 1}, 50, 2.6, -0.03, 0.0, 3);
    auto rig = color::writePhotoSet(relief, scene, shots, dir_ / "photos", 2);
    ASSERT_TRUE(rig.isOk()) << rig.status().toString();
    ASSERT_TRUE(writePly(relief.mesh, dir_ / "relief.ply").isOk());
  }
  void TearDown() override {
    failNextWorkerForTesting("");
    fs::remove_all(dir_);
  }
  fs::path dir_;
};

TEST_P(StageFailureTest, anExceptionOnAWorkerThreadFailsTheBakeWithItsMessage) {
  const std::string stage = GetParam();
  BakeInputs in;
  in.mesh = dir_ / "relief.ply";
  in.out = dir_ / "model.sqlite";
  in.photos_dir = dir_ / "photos";
  in.cameras = dir_ / "photos" / "cameras.json";
  // Every effect with a parallel loop: colour from the photos, AO, SH, the sun (and sky).
  in.scene = protocol::scenePreset(protocol::SceneKind::kSite);
  in.scene.color = protocol::scenePreset(protocol::SceneKind::kObject).color;
  in.scene.ambient_occlusion = protocol::AmbientOcclusionEffect{};
  in.scene.ambient_occlusion->rays = 8;
  in.scene.sh_occlusion->rays = 8;
  in.scene.sun->steps = 8;
  BakeSettings settings;
  settings.threads = 2;
  settings.hierarchy.max_cell_triangles = 1024;  // several cells: the build runs on 2 threads
  settings.hierarchy.root_triangles = 256;
  bool armed = false;
  BakeObserver observer;
  observer.on_progress = [&](std::string_view name, double) {
    if (name == stage && !armed) {
      armed = true;
      failNextWorkerForTesting("worker thread of " + stage + " failed");
    }
  };
  auto result = runBake(in, observer, settings);
  ASSERT_TRUE(armed) << stage << " never ran";
  ASSERT_FALSE(result.isOk()) << stage << ": the bake succeeded";
  EXPECT_EQ(result.status().code(), protocol::StatusCode::kInternal);
  EXPECT_EQ(result.status().message(), stage + ": worker thread of " + stage + " failed");
  EXPECT_FALSE(fs::exists(in.out));
}

INSTANTIATE_TEST_SUITE_P(EveryParallelStage, StageFailureTest,
                         ::testing::Values("buildHierarchy", "bakeColor", "bakeAmbientOcclusion", "bakeShOcclusion",
                                           "bakeSunShadows", "encodePatches"),
                         [](const ::testing::TestParamInfo<const char*>& info) { return std::string(info.param); });

}  // namespace
}  // namespace patina::bake
