// Photo input through OpenImageIO: 8/16-bit sRGB, float EXR (linear), alpha, EXIF orientation.
#include "color/photo_image.h"

#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <filesystem>
#include <vector>

namespace patina::bake::color {
namespace {

namespace fs = std::filesystem;

fs::path dataDir() {
  fs::path dir = fs::path(PATINA_BINARY_DIR) / "test-data" / "photo_image";
  fs::create_directories(dir);
  return dir;
}

// Writes a 3x2 image whose pixel (x, y) has value `values[y * 3 + x]` in every channel.
void writeRaw(const fs::path& file, const OIIO::TypeDesc& type, int channels, const std::vector<float>& values,
              int orientation = 1) {
  auto out = OIIO::ImageOutput::create(file.string());
  ASSERT_TRUE(out) << OIIO::geterror();
  OIIO::ImageSpec spec(3, 2, channels, type);
  if (orientation != 1) spec.attribute("Orientation", orientation);
  std::vector<float> pixels;
  for (float v : values)
    for (int c = 0; c < channels; ++c) pixels.push_back(c == 3 ? 0.5f : v);
  ASSERT_TRUE(out->open(file.string(), spec));
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()));
  ASSERT_TRUE(out->close());
}

const std::vector<float> kValues{0.0f, 0.2f, 0.4f, 0.6f, 0.8f, 1.0f};

TEST(PhotoImage, sixteenBitTiffIsDecodedFromSrgb) {
  const fs::path file = dataDir() / "grey16.tif";
  writeRaw(file, OIIO::TypeDesc::UINT16, 3, kValues);
  auto photo = readPhoto(file);
  ASSERT_TRUE(photo.isOk()) << photo.status().toString();
  EXPECT_EQ(photo->width, 3);
  EXPECT_EQ(photo->height, 2);
  EXPECT_FALSE(photo->hasAlpha());
  for (std::size_t i = 0; i < 6; ++i) EXPECT_NEAR(photo->rgb[i * 3 + 1], srgbToLinear(kValues[i]), 1e-4) << i;
}

TEST(PhotoImage, floatExrIsAlreadyLinear) {
  const fs::path file = dataDir() / "linear.exr";
  writeRaw(file, OIIO::TypeDesc::HALF, 4, kValues);
  auto photo = readPhoto(file);
  ASSERT_TRUE(photo.isOk()) << photo.status().toString();
  ASSERT_TRUE(photo->hasAlpha());
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_NEAR(photo->rgb[i * 3], kValues[i], 1e-3) << i;
    EXPECT_NEAR(photo->alpha[i], 0.5f, 1e-3);
  }
}

TEST(PhotoImage, pngAlphaStaysUnassociated) {
  PhotoImage photo;
  photo.width = 2;
  photo.height = 1;
  photo.rgb = {0.5f, 0.25f, 0.125f, 0.5f, 0.25f, 0.125f};
  photo.alpha = {0.0f, 1.0f};
  const fs::path file = dataDir() / "alpha.png";
  ASSERT_TRUE(writePhoto(photo, file).isOk());
  auto back = readPhoto(file);
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  ASSERT_TRUE(back->hasAlpha());
  EXPECT_EQ(back->alpha, (std::vector<float>{0.0f, 1.0f}));
  // The colour under alpha 0 survives (a stencilled pixel keeps its colour, it just gets no weight).
  EXPECT_NEAR(back->rgb[0], 0.5f, 0.01f);
  EXPECT_NEAR(back->rgb[3], 0.5f, 0.01f);
}

TEST(PhotoImage, exifOrientationIsApplied) {
  const fs::path file = dataDir() / "rotated.tif";
  writeRaw(file, OIIO::TypeDesc::UINT8, 3, kValues, /*orientation=*/6);  // rotate 90 clockwise to view
  auto size = readPhotoSize(file);
  ASSERT_TRUE(size.isOk()) << size.status().toString();
  EXPECT_EQ((*size), (std::array<int, 2>{2, 3}));
  auto photo = readPhoto(file);
  ASSERT_TRUE(photo.isOk()) << photo.status().toString();
  EXPECT_EQ(photo->width, 2);
  EXPECT_EQ(photo->height, 3);
  // Orientation 6: the stored image's first column, bottom to top, becomes the displayed first row.
  EXPECT_NEAR(photo->rgb[0], srgbToLinear(kValues[3]), 1e-3);
  EXPECT_NEAR(photo->rgb[3], srgbToLinear(kValues[0]), 1e-3);
}

TEST(PhotoImage, rejectsMissingAndUnreadableFiles) {
  auto missing = readPhoto(dataDir() / "nope.png");
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(missing.status().message(), (dataDir() / "nope.png").string() + ": photo not found");
  const fs::path junk = dataDir() / "junk.png";
  std::FILE* f = std::fopen(junk.c_str(), "wb");
  std::fputs("this is not an image", f);
  std::fclose(f);
  auto bad = readPhoto(junk);
  ASSERT_FALSE(bad.isOk());
  EXPECT_EQ(bad.status().code(), protocol::StatusCode::kUnsupported);
  EXPECT_EQ(bad.status().message().rfind(junk.string() + ": not a readable image", 0), 0u) << bad.status().message();
}

}  // namespace
}  // namespace patina::bake::color
