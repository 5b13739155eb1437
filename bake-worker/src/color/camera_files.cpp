#include "color/camera_files.h"

#include <fstream>
#include <sstream>

#include "color/photo_image.h"

namespace patina::bake::color {
namespace {

namespace fs = std::filesystem;

protocol::StatusOr<std::string> readText(const fs::path& file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) return protocol::notFound(file.string() + ": not found");
  const auto size = fs::file_size(file, ec);
  if (ec) return protocol::ioError(file.string() + ": " + ec.message());
  if (size > (std::uintmax_t{256} << 20)) {
    return protocol::resourceExhausted(file.string() + ": camera file over 256 MiB");
  }
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  if (!in && !in.eof()) return protocol::ioError(file.string() + ": cannot read");
  return s.str();
}

}  // namespace

fs::path photoPath(const fs::path& photos_dir, const protocol::Camera& camera) {
  fs::path direct = photos_dir / camera.image;
  std::error_code ec;
  if (fs::exists(direct, ec)) return direct;
  return photos_dir / fs::path(camera.image).filename();
}

protocol::StatusOr<protocol::CameraRig> loadCameraRig(const fs::path& cameras, const fs::path& photos_dir) {
  std::error_code ec;
  fs::path dir = fs::is_directory(cameras, ec) ? cameras : cameras.parent_path();
  const std::string name = fs::is_directory(cameras, ec) ? "" : cameras.filename().string();
  // Bundler stores no image sizes: the photos' headers have them.
  const protocol::ImageSizeLookup photo_size = [&](std::string_view image) -> std::optional<std::array<int, 2>> {
    protocol::Camera probe;
    probe.image = std::string(image);
    auto size = readPhotoSize(photoPath(photos_dir, probe));
    if (!size.isOk()) return std::nullopt;
    return *size;
  };
  if (name.empty() ? fs::exists(dir / "bundle.out", ec) : name == "bundle.out") {
    PATINA_ASSIGN_OR_RETURN(std::string bundle, readText(dir / "bundle.out"));
    PATINA_ASSIGN_OR_RETURN(std::string list, readText(dir / "list.txt"));
    return protocol::parseBundlerCameras(bundle, list, photo_size);
  }
  if (name.empty() ? fs::exists(dir / "images.txt", ec) : (name == "images.txt" || name == "cameras.txt")) {
    PATINA_ASSIGN_OR_RETURN(std::string cameras_txt, readText(dir / "cameras.txt"));
    PATINA_ASSIGN_OR_RETURN(std::string images_txt, readText(dir / "images.txt"));
    return protocol::parseColmapCameras(cameras_txt, images_txt);
  }
  if (name.empty()) {
    return protocol::notFound(cameras.string() + ": no bundle.out + list.txt or cameras.txt + images.txt here");
  }
  // One file: Patina JSON, or the JSON envelope of a COLMAP / Bundler registration (what an
  // upload through the API is; protocol::parseCameraUpload).
  PATINA_ASSIGN_OR_RETURN(std::string text, readText(cameras));
  PATINA_ASSIGN_OR_RETURN(protocol::CameraUpload upload, protocol::parseCameraUpload(text, name, photo_size));
  return std::move(upload.rig);
}

}  // namespace patina::bake::color
