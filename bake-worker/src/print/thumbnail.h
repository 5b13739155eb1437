// A published version's thumbnail (issue 19): a kThumbnailSide² PNG rendered by the print
// renderer (print_renderer.h: orthographic rays through Embree, 2x2 samples a pixel) from a
// three-quarter view — from the front, the right and above (the index's y is up, -z looks at the
// front) — of the version's full-resolution surface, framed on its silhouette with a margin, and
// shaded with what the version has: colour and AO, colour, or else Lambert of the normals (AO
// alone is near white on open surfaces at this size and shows little of the form).
#pragma once

#include <filesystem>
#include <string>

#include "patina/protocol/status.h"

namespace patina::bake {

struct ThumbnailResult {
  std::string style;  // the print style it was shaded with ("color+ao", "color", "lambert")
  int width = 0, height = 0;
  double seconds = 0;
};

// Renders the thumbnail of the patina-model/1 file or /2 folder `model` into the file `png`
// (replacing it). Errors: those of loadPrintSurface (naming the file), invalidArgument for a
// model whose silhouette has no area, ioError for writes.
protocol::StatusOr<ThumbnailResult> renderThumbnail(const std::filesystem::path& model,
                                                    const std::filesystem::path& png, int threads = 0);

}  // namespace patina::bake
