// A technical print (DESIGN.md "Inspection tools", issue 14): the body of
// `POST /api/models/{id}/prints`, stored with the print and handed to the worker that renders it.
//
//   {"version"?: v, "view": "front|back|left|right|top|bottom" | {"direction":[x,y,z],"up":[x,y,z]},
//    "center"?: [x,y,z], "extent"?: [w,h], "mmPerPixel": 0.1,
//    "style": "ao|color|color+ao|lambert|depth|normal",
//    "sections"?: [{"point":[x,y,z],"normal":[x,y,z]}], "samples"?: 1|4|16, "scaleBar"?: false,
//    "cutFace"?: "tint|hatch", "compression"?: "zip|zip:1..zip:9|none"}
//
// `compression` is the TIFF's: deflate at a level (zip = zip:3, the default: measured in
// docs/benchmarks.md "Print compression", it costs a quarter of the CPU of level 6 for 14 % more
// bytes) or none (the fastest to write, the largest file). The pixels are the same at any level.
//
// Frame: model coordinates relative to the index's `origin` (the frame every index coordinate is
// in), y up. A view looks along `direction` (the ray direction, toward the model) with `up` the
// image's upward direction (made orthogonal to `direction`); the named views are
//   front (0,0,-1) up (0,1,0)    back (0,0,1) up (0,1,0)     left (1,0,0) up (0,1,0)
//   right (-1,0,0) up (0,1,0)    top (0,-1,0) up (0,0,-1)    bottom (0,1,0) up (0,0,1)
// (front looks at the model's +z face). `center` (default: the centre of the model's bounds) is
// the point at the image centre; `extent` is the width and height of the printed window in model
// units (default: the model's silhouette + 2 %). `mmPerPixel` is millimetres of the object per
// pixel: a pixel is mmPerPixel / (mm per model unit) model units, so a site in metres prints at
// e.g. 5 mm/px; the image is ceil(extent / pixel) pixels a side (exactly extent / pixel when that
// is whole). A section removes the half-space its `normal` points into (the side toward the
// viewer, usually); with several planes what is kept is the intersection of their kept sides.
//
// fromJson is safe for untrusted input: unknown fields, wrong types, zero or non-finite vectors,
// `up` parallel to `direction`, an unknown style, extent <= 0, more than 4 sections, samples not
// 1, 4 or 16 are rejected naming the JSON path (`print.view.up: must not be parallel to
// print.view.direction`). The size limits need the model's units (and, without an extent, its
// bounds): imageSize() checks them.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

inline constexpr std::uint64_t kMaxPrintSide = 40000;             // pixels
inline constexpr std::uint64_t kMaxPrintSamples = 1600000000ULL;  // pixels x samples
inline constexpr std::size_t kMaxPrintSections = 4;

enum class PrintStyle { kAo, kColor, kColorAo, kLambert, kDepth, kNormal };

std::string_view printStyleName(PrintStyle style);
// The per-vertex attribute a style shades with that a model may lack ("ao", "color"); the
// normal-based styles use the always present `normal`. Empty when none.
std::vector<std::string> printStyleAttributes(PrintStyle style);

struct SectionPlane {
  std::array<double, 3> point{0, 0, 0};
  std::array<double, 3> normal{0, 0, 1};  // unit; points into the removed half-space
};

// How a section's cut face is filled: a flat tint, or the tint with 45-degree hatching (dark
// lines kHatchLinePixels wide every kHatchSpacingPixels along the image diagonal, the
// draughtsman's convention for cut material).
enum class CutFace { kTint, kHatch };
inline constexpr int kHatchSpacingPixels = 12;
inline constexpr int kHatchLinePixels = 2;

inline constexpr int kDefaultPrintZipLevel = 3;

// "zip:N" for a level 1..9, "none" for 0.
std::string printCompressionName(int zip_level);

struct PrintImageSize {
  std::uint64_t width = 0, height = 0;  // pixels
  double pixel = 0;                     // model units per pixel
};

struct PrintRequest {
  std::optional<int> version;                 // a published version number; absent: the current one
  std::optional<std::string> view_name;       // a named view, or absent for a direction/up pair
  std::array<double, 3> direction{0, 0, -1};  // unit
  std::array<double, 3> up{0, 1, 0};          // unit, orthogonal to direction
  std::optional<std::array<double, 3>> center;
  std::optional<std::array<double, 2>> extent;  // model units, > 0
  double mm_per_pixel = 0.1;
  PrintStyle style = PrintStyle::kAo;
  std::vector<SectionPlane> sections;
  int samples = 1;  // 1, 4 or 16 per pixel (stratified: 1x1, 2x2, 4x4)
  bool scale_bar = false;
  CutFace cut_face = CutFace::kTint;      // "cutFace": "tint" | "hatch"
  int zip_level = kDefaultPrintZipLevel;  // "compression": 1..9 = "zip:N", 0 = "none"

  // The request as posted, canonical: every default written (view by name when it has one),
  // unit vectors; center/extent/version only when given.
  nlohmann::json toJson() const;
  static StatusOr<PrintRequest> fromJson(const nlohmann::json& document, const std::string& path = "print");
  // Text form: "<path>: not valid JSON" when it does not parse.
  static StatusOr<PrintRequest> parse(std::string_view text, const std::string& path = "print");

  // The image of a window `extent` (model units) for a model whose unit is `mm_per_unit`
  // millimetres: invalidArgument naming "<path>.extent" past kMaxPrintSide pixels a side, and
  // "<path>.samples" past kMaxPrintSamples samples.
  StatusOr<PrintImageSize> imageSize(const std::array<double, 2>& window, double mm_per_unit,
                                     const std::string& path = "print") const;
};

// A print job's inputs (catalog jobs.inputs), written by the server when it queues the print:
//   {"print": {the request, canonical}, "version": {"model": m, "version": v, "file": "models/m/v"}}
// `version` is the published version resolved by the server (the request's, or the current one);
// `file` is relative to DATA, under "models/<model>/", without "." or ".." segments. fromJson is
// safe for untrusted input and names the path ("inputs.version.file: ...").
struct PrintJobInputs {
  PrintRequest request;
  std::int64_t model = 0;
  int version = 0;
  std::string file;

  nlohmann::json toJson() const;
  static StatusOr<PrintJobInputs> fromJson(const nlohmann::json& document, const std::string& path = "inputs");
  static StatusOr<PrintJobInputs> parse(std::string_view text, const std::string& path = "inputs");
  // True when the job inputs `text` are a print's (a JSON object with a "print" member).
  static bool isPrintJob(std::string_view text);
};

// A finished print's files (catalog prints.files), written by the worker when it completes the
// job, read by the server to list and serve them:
//   {"tiff": key, "preview": key, "json": key, "sections": [key, ...]}
// Each key is a blob-store key under "prints/<id>/" (the print's own folder) with a plain file
// name after it; fromJson refuses any other key, naming the path ("files.sections[1]: ...").
// An unfinished print's row holds "{}": parse("{}") gives empty keys.
struct PrintFiles {
  std::string tiff;
  std::string preview;
  std::string sidecar;  // "json": the print's JSON sidecar
  std::vector<std::string> sections;

  // The folder every key of print `id` lies in: "prints/<id>/".
  static std::string prefix(std::int64_t id);
  // The keys, in the order tiff, preview, sidecar, sections (empty ones left out).
  std::vector<std::string> keys() const;
  nlohmann::json toJson() const;
  static StatusOr<PrintFiles> fromJson(const nlohmann::json& document, std::int64_t id,
                                       const std::string& path = "files");
  static StatusOr<PrintFiles> parse(std::string_view text, std::int64_t id, const std::string& path = "files");
};

// Millimetres per model unit for a scene's `units` (mm, cm, m, km, in, ft); nullopt otherwise.
std::optional<double> millimetresPerUnit(std::string_view units);

}  // namespace patina::protocol
