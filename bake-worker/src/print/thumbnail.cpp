// Version thumbnails: see thumbnail.h.
#include "print/thumbnail.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <system_error>

#include "patina/protocol/model_file_format.h"
#include "patina/protocol/print_request.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"

namespace patina::bake {

namespace fs = std::filesystem;
using protocol::StatusOr;

namespace {

using V3 = std::array<double, 3>;

V3 normalized(V3 v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / n, v[1] / n, v[2] / n};
}
double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

// Room around the silhouette, as a share of its larger side.
constexpr double kMargin = 1.06;

}  // namespace

StatusOr<ThumbnailResult> renderThumbnail(const fs::path& model, const fs::path& png, int threads) {
  const auto started = std::chrono::steady_clock::now();
  PATINA_ASSIGN_OR_RETURN(PrintSurface surface, loadPrintSurface(model, threads));
  const std::optional<double> mm_per_unit = protocol::millimetresPerUnit(surface.units);
  if (!mm_per_unit) return protocol::unsupported("thumbnail: the model's units '" + surface.units + "' are not known");

  // Looking at the front from the right and above: down -z, turned a third towards -x and -y.
  const V3 direction = normalized({-0.55, -0.45, -1.0});
  const V3 world_up = {0, 1, 0};
  const double along_up = dot(world_up, direction);
  const V3 up = normalized({world_up[0] - along_up * direction[0], world_up[1] - along_up * direction[1],
                            world_up[2] - along_up * direction[2]});
  const V3 right = cross(direction, up);
  double r0 = std::numeric_limits<double>::infinity(), r1 = -r0, u0 = r0, u1 = -r0;
  for (const Vec3f& p : surface.positions) {
    const V3 q = {p[0], p[1], p[2]};
    r0 = std::min(r0, dot(q, right));
    r1 = std::max(r1, dot(q, right));
    u0 = std::min(u0, dot(q, up));
    u1 = std::max(u1, dot(q, up));
  }
  const double side = std::max(r1 - r0, u1 - u0) * kMargin;
  if (!(side > 0) || !std::isfinite(side)) {
    return protocol::invalidArgument("thumbnail: " + model.string() + ": the model's silhouette has no area");
  }
  const V3 box_centre = {0.5 * (surface.lo[0] + surface.hi[0]), 0.5 * (surface.lo[1] + surface.hi[1]),
                         0.5 * (surface.lo[2] + surface.hi[2])};
  const double along = dot(box_centre, direction), x = 0.5 * (r0 + r1), y = 0.5 * (u0 + u1);

  protocol::PrintRequest request;
  request.direction = direction;
  request.up = up;
  request.center = V3{along * direction[0] + x * right[0] + y * up[0], along * direction[1] + x * right[1] + y * up[1],
                      along * direction[2] + x * right[2] + y * up[2]};
  request.extent = std::array<double, 2>{side, side};
  request.mm_per_pixel = side / double(protocol::kThumbnailSide) * *mm_per_unit;
  request.samples = 4;
  // Without colour, Lambert of the normals: AO alone is near white on open surfaces at this size
  // and shows little of the form.
  const bool color = surface.hasAttribute("color"), ao = surface.hasAttribute("ao");
  request.style = color && ao ? protocol::PrintStyle::kColorAo
                  : color     ? protocol::PrintStyle::kColor
                              : protocol::PrintStyle::kLambert;

  // The renderer writes a folder (print TIFF, preview PNG, sidecar); at this size its preview
  // is the image itself, and it becomes the thumbnail.
  const fs::path folder = png.parent_path() / (".thumbnail-" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(folder, ec);
  PrintOptions options;
  options.threads = threads;
  StatusOr<PrintResult> printed = renderPrint(surface, request, folder, options);
  if (!printed.isOk()) return printed.status();
  ThumbnailResult result;
  result.style = std::string(protocol::printStyleName(request.style));
  result.width = printed->sidecar["preview"].value("width", 0);
  result.height = printed->sidecar["preview"].value("height", 0);
  fs::rename(folder / kPrintPreview, png, ec);
  std::error_code removed;
  fs::remove_all(folder, removed);
  if (ec) return protocol::ioError("thumbnail: cannot move the preview to " + png.string() + ": " + ec.message());
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return result;
}

}  // namespace patina::bake
