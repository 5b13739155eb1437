// Reading a camera registration upload from disk in any of the formats camera.h imports, and
// finding each camera's photo.
#pragma once

#include <filesystem>

#include "patina/protocol/camera.h"
#include "patina/protocol/status.h"

namespace patina::bake::color {

// `cameras` is one of:
//   a file                          Patina JSON, or the JSON envelope of a COLMAP or Bundler
//                                   registration (protocol::parseCameraUpload: what API uploads are)
//   a directory with cameras.txt + images.txt, or images.txt (cameras.txt beside it)   COLMAP
//   a directory with bundle.out + list.txt, or bundle.out (list.txt beside it)         Bundler
// Bundler image sizes are read from the photos' headers in `photos_dir`.
protocol::StatusOr<protocol::CameraRig> loadCameraRig(const std::filesystem::path& cameras,
                                                      const std::filesystem::path& photos_dir);

// The photo of a camera: photos_dir / image, or photos_dir / the file name of image.
std::filesystem::path photoPath(const std::filesystem::path& photos_dir, const protocol::Camera& camera);

}  // namespace patina::bake::color
