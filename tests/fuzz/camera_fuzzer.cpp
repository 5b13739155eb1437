// libFuzzer target for the camera registration importers (Patina JSON, COLMAP text, Bundler).
// The first byte picks the format; the rest is split at the first "\n@@\n" into the two files
// the text formats take; the whole text is also parsed as an API upload (parseCameraUpload).
// Any bytes must give a rig or a Status, never a crash, and every
// accepted camera must pass validateCamera and project without producing NaN.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "patina/protocol/camera.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace patina::protocol;
  if (size == 0) return 0;
  std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  std::string_view first = text, second;
  if (auto split = text.find("\n@@\n"); split != std::string_view::npos) {
    first = text.substr(0, split);
    second = text.substr(split + 4);
  }
  auto sizes = [](std::string_view name) -> std::optional<std::array<int, 2>> {
    if (name.size() % 3 == 0) return std::nullopt;
    return std::array<int, 2>{static_cast<int>(1 + name.size() * 97), 480};
  };
  // The whole text as an API upload too (Patina JSON or an envelope; the hint for a tool's file
  // sent alone reads any text).
  auto upload = parseCameraUpload(text, "cameras", sizes);
  if (!upload.isOk() && upload.status().message().empty()) std::abort();
  StatusOr<CameraRig> rig = data[0] % 3 == 0   ? parsePatinaCameras(text)
                            : data[0] % 3 == 1 ? parseColmapCameras(first, second)
                                               : parseBundlerCameras(first, second, sizes);
  if (!rig.isOk()) {
    if (rig.status().message().empty()) std::abort();
    return 0;
  }
  for (const Camera& c : rig->cameras) {
    if (!validateCamera(c, "fuzz").isOk()) std::abort();
    auto uv = c.project({0.25, -0.5, 1.0});
    // project() answers a point or nothing, never a NaN, whatever the (finite) parameters.
    if (uv && (std::isnan((*uv)[0]) || std::isnan((*uv)[1]))) std::abort();
  }
  return 0;
}
