// A photo in memory for the colour bake: linear RGB float pixels plus an optional alpha (the
// stencil source), row-major with the top row first. Read through OpenImageIO: JPEG, PNG, TIFF
// (8/16-bit: sRGB-encoded, decoded to linear) and EXR/float TIFF (already linear), with the EXIF
// orientation applied so that pixels match the camera registration.
#pragma once

#include <filesystem>
#include <vector>

#include "color/color_space.h"
#include "patina/protocol/status.h"

namespace patina::bake::color {

struct PhotoImage {
  int width = 0;
  int height = 0;
  std::vector<float> rgb;    // 3 * width * height, linear
  std::vector<float> alpha;  // width * height in [0, 1], or empty (no alpha channel)

  bool hasAlpha() const { return !alpha.empty(); }
  std::size_t pixelCount() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
};

// Reads a photo. Errors: kNotFound (no such file), kUnsupported (OpenImageIO cannot read it),
// kInvalidArgument (no pixels, or more than `max_pixels`). Safe for untrusted files as far as
// OpenImageIO's readers are.
protocol::StatusOr<PhotoImage> readPhoto(const std::filesystem::path& file,
                                         std::size_t max_pixels = std::size_t{1} << 28);

// Only the pixel size (after EXIF orientation), from the header: what Bundler imports need.
protocol::StatusOr<std::array<int, 2>> readPhotoSize(const std::filesystem::path& file);

// Writes an 8-bit sRGB PNG/JPEG/TIFF (by extension), RGBA when the photo has alpha.
protocol::Status writePhoto(const PhotoImage& photo, const std::filesystem::path& file);

}  // namespace patina::bake::color
