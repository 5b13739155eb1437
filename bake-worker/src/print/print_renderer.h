// Technical prints (thesis §6.1, the "Cavalieri" tool; issue 14; DESIGN.md "Inspection tools"):
// an orthographic view of a published version's full-resolution surface at a stated scale,
// rendered by one parallel ray per sample (Embree packets of 16, print/ortho_scene.h) and written
// as a tiled TIFF through OpenImageIO one band of tiles at a time, so memory does not grow with
// the print's size; plus a PNG preview (<= 2048 px), one SVG profile per section plane
// (print/section_profile.h) and a sidecar JSON that states the view matrix, the scale, the units,
// the sections and the model version.
//
// Image conventions: pixel (col, row) covers the window's [col, col+1) x [row, row+1) pixels from
// its upper-left corner; the window is width x pixel by height x pixel model units centred on
// `center`. Samples per pixel: 1 at the pixel centre, 4 or 16 stratified (2x2 / 4x4 strata, one
// jittered sample each, deterministic). A section's cut face — a sample whose ray starts on a
// plane and whose first hit beyond it is a back face (inside the solid) — is filled with a flat
// tint, outlined in dark over kOutlinePixels pixels where the cut meets anything else.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>

#include <nlohmann/json.hpp>

#include "patina/protocol/print_request.h"
#include "patina/protocol/status.h"
#include "print/print_surface.h"

namespace patina::bake {

inline constexpr int kPrintTile = 256;    // TIFF tile side (pixels)
inline constexpr int kOutlinePixels = 2;  // width of a cut face's dark outline
inline constexpr int kMaxPreviewSide = 2048;

// File names inside a print's folder.
inline constexpr const char* kPrintTiff = "print.tif";
inline constexpr const char* kPrintPreview = "preview.png";
inline constexpr const char* kPrintSidecar = "print.json";
std::string sectionSvgName(std::size_t plane);  // "section-<i>.svg"

struct PrintOptions {
  // 0: every core. With more than one, each finished band is written (zip + libtiff) on a thread
  // of its own while the next band is traced; one thread writes in line.
  int threads = 0;
  bool packets = true;  // false: one rtcIntersect1 per ray (the benchmark's baseline)
  // Uncompressed TIFF size past which the file is BigTIFF (64-bit offsets): a classic TIFF
  // cannot address past 4 GB, and zip compression does not bound the size. Below it the file is
  // classic TIFF, which more readers open.
  double bigtiff_bytes = 3.5e9;
  // Polled between bands and inside them; true stops the print (renderPrint then fails with
  // failedPrecondition "print cancelled" and leaves no files).
  std::function<bool()> cancelled;
  std::function<void(double)> progress;  // fraction in [0, 1], from the calling thread
};

struct PrintResult {
  nlohmann::json sidecar;  // what print.json holds
  std::uint64_t rays = 0;
  double scene_seconds = 0;  // building the BVH
  double trace_seconds = 0;  // tracing and shading (the bands), without the scene build
  // The bands' CPU seconds (the process's, every thread: user + system): the print's rays per
  // second of work, steadier than trace_seconds on a shared machine (print_bench's ratio).
  double trace_cpu_seconds = 0;
  double seconds = 0;  // all of it
};

// Renders `request` of `surface` into the folder `out`, which must not exist: the files are
// written into a sibling `.<name>.partial-<pid>` folder that is renamed to `out` only when every
// file is complete, and removed on any failure or cancellation (no partial files). Errors:
// failedPrecondition when the style needs an attribute the model lacks ("style color needs the
// model's color attribute, which version 3 does not have"), invalidArgument for the size limits
// (PrintRequest::imageSize) or a window the default could not make, ioError for writes.
// `model_version` and `units` (the scene's) go into the sidecar.
protocol::StatusOr<PrintResult> renderPrint(const PrintSurface& surface, const protocol::PrintRequest& request,
                                            const std::filesystem::path& out, const PrintOptions& options,
                                            const nlohmann::json& model_description = nlohmann::json::object());

}  // namespace patina::bake
