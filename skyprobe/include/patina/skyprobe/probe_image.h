// Sky probe files: an HDR latitude-longitude image (OpenEXR, Radiance .hdr, any floating-point
// format OpenImageIO reads), read and validated. One reader for both sides of the upload: the
// server refuses a bad probe when it arrives (PUT /api/models/{id}/probes/{name}, 400 naming the
// file), and the bake worker's encodeSky reads the same files before projecting them
// (bake-worker/src/sun/sky_probe.h: sun separation and SH projection; the probe frame is
// documented there and in protocol/README.md "sky").
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::skyprobe {

struct ProbeImage {
  int width = 0, height = 0;  // width == 2 * height
  std::vector<float> rgb;     // width * height * 3, row-major, top row first, linear radiance
  std::string source;         // the file, for messages
};

// The most pixels a probe may have: 8192 x 4096 (~400 MB of float RGB once read).
inline constexpr std::size_t kMaxProbePixels = std::size_t(8192) * 4096;

// Reads and validates a probe. Safe for untrusted input (an upload). Errors name the file
// (`name`, when given, instead of the path: the server names the upload, not its temporary
// file) and say why: kNotFound (no such file), kUnsupported (not an image OpenImageIO reads),
// kInvalidArgument (width != 2 x height, fewer than 8 rows, more than `max_pixels` pixels,
// 2 channels — expected 1 (grey) or >= 3 (RGB, further channels ignored) —, integer pixels (not
// HDR), or a pixel that is not finite or is negative: "pixel (x, y) channel c is NaN").
protocol::StatusOr<ProbeImage> readProbeImage(const std::filesystem::path& file,
                                              std::size_t max_pixels = kMaxProbePixels, const std::string& name = "");

}  // namespace patina::skyprobe
