// Camera uploads on disk: format detection (Patina JSON, COLMAP text, Bundler) and photo lookup.
#include "color/camera_files.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "color/photo_image.h"

namespace patina::bake::color {
namespace {

namespace fs = std::filesystem;

class CameraFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(PATINA_BINARY_DIR) / "test-data" / ("camera_files-" + std::to_string(::getpid()));
    fs::create_directories(dir_ / "photos");
    PhotoImage photo;
    photo.width = 40;
    photo.height = 30;
    photo.rgb.assign(40 * 30 * 3, 0.5f);
    ASSERT_TRUE(writePhoto(photo, dir_ / "photos" / "a.png").isOk());
  }
  void TearDown() override { fs::remove_all(dir_); }
  void write(const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    std::ofstream(file) << text;
  }
  fs::path dir_;
};

TEST_F(CameraFilesTest, detectsEachFormatAndAgrees) {
  // One camera, identity rotation, 5 units in front of the origin, f = 50, centred.
  write(dir_ / "json" / "rig.json",
        R"({"version":1,"cameras":[{"image":"a.png","width":40,"height":30,"fx":50,"fy":50,"cx":20,"cy":15,)"
        R"("k1":-0.01,"k2":0.002,"R":[[1,0,0],[0,1,0],[0,0,1]],"t":[0,0,5]}]})");
  write(dir_ / "colmap" / "cameras.txt", "# cameras\n1 RADIAL 40 30 50 20 15 -0.01 0.002\n");
  write(dir_ / "colmap" / "images.txt", "# images\n1 1 0 0 0 0 0 5 1 a.png\n\n");
  write(dir_ / "bundler" / "bundle.out", "# Bundle file v0.3\n1 0\n50 -0.01 0.002\n1 0 0\n0 -1 0\n0 0 -1\n0 0 -5\n");
  write(dir_ / "bundler" / "list.txt", "photos/a.png 0 50\n");
  const fs::path photos = dir_ / "photos";
  auto json = loadCameraRig(dir_ / "json" / "rig.json", photos);
  auto colmap_dir = loadCameraRig(dir_ / "colmap", photos);
  auto colmap_file = loadCameraRig(dir_ / "colmap" / "images.txt", photos);
  auto bundler_dir = loadCameraRig(dir_ / "bundler", photos);
  auto bundler_file = loadCameraRig(dir_ / "bundler" / "bundle.out", photos);
  for (auto* rig : {&json, &colmap_dir, &colmap_file, &bundler_dir, &bundler_file}) {
    ASSERT_TRUE(rig->isOk()) << rig->status().toString();
    ASSERT_EQ((*rig)->cameras.size(), 1u);
  }
  protocol::Camera expected = json->cameras[0];
  EXPECT_EQ(colmap_dir->cameras[0], expected);
  EXPECT_EQ(colmap_file->cameras[0], expected);
  protocol::Camera bundled = bundler_dir->cameras[0];
  EXPECT_EQ(bundled.image, "photos/a.png");  // Bundler lists paths; the photo is found by file name
  EXPECT_EQ(photoPath(photos, bundled), photos / "a.png");
  bundled.image = expected.image;
  EXPECT_EQ(bundled, expected);  // size read from the photo, centre at width/2, height/2
  EXPECT_EQ(bundler_file->cameras[0].width, 40);
}

TEST_F(CameraFilesTest, reportsWhatIsMissing) {
  fs::create_directories(dir_ / "empty");
  auto none = loadCameraRig(dir_ / "empty", dir_ / "photos");
  ASSERT_FALSE(none.isOk());
  EXPECT_EQ(none.status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(none.status().message(),
            (dir_ / "empty").string() + ": no bundle.out + list.txt or cameras.txt + images.txt here");
  write(dir_ / "half" / "images.txt", "1 1 0 0 0 0 0 5 1 a.png\n");
  auto half = loadCameraRig(dir_ / "half", dir_ / "photos");
  ASSERT_FALSE(half.isOk());
  EXPECT_EQ(half.status().message(), (dir_ / "half" / "cameras.txt").string() + ": not found");
  write(dir_ / "b2" / "bundle.out", "# Bundle file v0.3\n1 0\n50 0 0\n1 0 0\n0 -1 0\n0 0 -1\n0 0 -5\n");
  write(dir_ / "b2" / "list.txt", "missing.png\n");
  auto nophoto = loadCameraRig(dir_ / "b2", dir_ / "photos");
  ASSERT_FALSE(nophoto.isOk());
  EXPECT_EQ(nophoto.status().message(),
            "bundle.out: camera 0 (missing.png): image size unknown (the photo is missing)");
}

}  // namespace
}  // namespace patina::bake::color
