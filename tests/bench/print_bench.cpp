// Technical-print benchmark (issue 14; docs/benchmarks.md "Technical prints"). Not a test:
// prints one JSON object per case.
//   print_bench --model M [--threads T] [--dir D] [--mm-per-pixel P]
// M is a published version (patina-bake bake of `patina-bake generate --kind calibration`).
// 1. rays/s: the same front print traced in packets of 16 (rtcIntersect16, what prints use) and
//    with one rtcIntersect1 per ray in the same coherent order (the bare Embree loop);
// 2. samples 1/4/16: seconds and the error of the step edges found in the image, subpixel: along
//    rows crossing the block's vertical edges at x = 0, 30, 60, 90 (the window is offset by
//    0.0123 mm so no edge falls on a pixel boundary), edge = first pixel + the summed coverage
//    of the ao shade against the paper (in linear light), error = |edge - true| in pixels,
//    mean and max over 400 rows.
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "generate/calibration.h"
#include "patina/protocol/print_request.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"

namespace fs = std::filesystem;
using namespace patina::bake;
using nlohmann::json;

namespace {

float linear(float srgb) { return srgb <= 0.04045f ? srgb / 12.92f : std::pow((srgb + 0.055f) / 1.055f, 2.4f); }

struct EdgeError {
  double mean = 0, max = 0;
  int rows = 0;
};

// Rows through y in (1, 19) mm (every step), edges at x = 0 (entering) and 90 (leaving)... and
// the steps' right sides at x = 30, 60 for rows above the lower step.
EdgeError measureEdges(const fs::path& tiff, double center_x, double center_y, double window_w, double window_h,
                       double pixel) {
  auto in = OIIO::ImageInput::open(tiff.string());
  const OIIO::ImageSpec spec = in->spec();
  std::vector<float> v(std::size_t(spec.width) * std::size_t(spec.height));
  in->read_image(0, 0, 0, 1, OIIO::TypeDesc::FLOAT, v.data());
  auto at = [&](int c, int r) { return linear(v[std::size_t(r) * std::size_t(spec.width) + std::size_t(c)]); };
  const float paper = 1.0f;
  auto col_of = [&](double x) { return (x - center_x + 0.5 * window_w) / pixel; };
  auto row_of = [&](double y) { return (center_y + 0.5 * window_h - y) / pixel; };
  EdgeError e;
  double sum = 0;
  int count = 0;
  struct Edge {
    double x, y0, y1;
    bool entering;
  };
  // The block's left side (entering), the right sides of steps 1, 2 (leaving) between heights
  // where no hole is, and the block's right side.
  const std::vector<Edge> edges = {{0, 2, 38}, {30, 31, 39}, {60, 21, 29}, {90, 1, 9}};
  for (const Edge& edge : edges) {
    const int r0 = int(std::ceil(row_of(edge.y1))), r1 = int(std::floor(row_of(edge.y0)));
    const double truth = col_of(edge.x);
    const int c_lo = int(std::floor(truth)) - 6, c_hi = int(std::floor(truth)) + 6;
    for (int r = r0; r <= r1; r += std::max(1, (r1 - r0) / 100)) {
      // The surface's own shade: the median of the 3 pixels inside, 4-6 px from the edge.
      const bool entering = edge.x == 0;
      const float inside = entering ? at(c_hi - 1, r) : at(c_lo + 1, r);
      if (!(inside < paper - 0.02f)) continue;
      double covered = 0;  // pixels of surface between c_lo and c_hi
      for (int c = c_lo; c < c_hi; ++c) covered += std::clamp((paper - at(c, r)) / (paper - inside), 0.0f, 1.0f);
      const double found = entering ? c_hi - covered : c_lo + covered;
      const double error = std::fabs(found - truth);
      sum += error;
      e.max = std::max(e.max, error);
      ++count;
    }
  }
  e.rows = count;
  e.mean = count > 0 ? sum / count : 0;
  return e;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path model, dir = fs::temp_directory_path() / ("patina-print-bench-" + std::to_string(::getpid()));
  int threads = 0;
  double mm_per_pixel = 0.02;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--model") model = argv[i + 1];
    else if (a == "--threads") threads = std::stoi(argv[i + 1]);
    else if (a == "--dir") dir = argv[i + 1];
    else if (a == "--mm-per-pixel") mm_per_pixel = std::stod(argv[i + 1]);
  }
  if (model.empty()) {
    std::cerr << "usage: print_bench --model M [--threads T] [--dir D] [--mm-per-pixel P]\n";
    return 64;
  }
  fs::create_directories(dir);
  auto surface = loadPrintSurface(model);
  if (!surface.isOk()) {
    std::cerr << surface.status().message() << "\n";
    return 1;
  }
  const double cx = 75.0123, cy = 20.0123, w = 160, h = 50;
  auto request_for = [&](int samples, double pixel) {
    const json body = {{"view", "front"},     {"center", {cx, cy, 10}}, {"extent", {w, h}},
                       {"mmPerPixel", pixel}, {"style", "ao"},          {"samples", samples}};
    return *patina::protocol::PrintRequest::fromJson(body);
  };
  int run = 0;
  // 1. packets vs single rays.
  for (bool packets : {true, false}) {
    PrintOptions options;
    options.threads = threads;
    options.packets = packets;
    const fs::path out = dir / ("rays-" + std::to_string(run++));
    auto printed = renderPrint(*surface, request_for(1, mm_per_pixel), out, options);
    if (!printed.isOk()) {
      std::cerr << printed.status().message() << "\n";
      return 1;
    }
    std::cout << json{{"case", packets ? "rtcIntersect16 packets" : "rtcIntersect1 coherent loop"},
                      {"width", printed->sidecar["image"]["width"]},
                      {"height", printed->sidecar["image"]["height"]},
                      {"triangles", surface->triangles.size()},
                      {"rays", printed->rays},
                      {"traceSeconds", printed->trace_seconds},
                      {"raysPerSecond", double(printed->rays) / printed->trace_seconds},
                      {"seconds", printed->seconds}}
                     .dump()
              << std::endl;
    fs::remove_all(out);
  }
  // 2. samples vs time and edge error, at 0.1 mm/px (the calibration print).
  for (int samples : {1, 4, 16}) {
    PrintOptions options;
    options.threads = threads;
    const fs::path out = dir / ("samples-" + std::to_string(samples));
    auto printed = renderPrint(*surface, request_for(samples, 0.1), out, options);
    if (!printed.isOk()) {
      std::cerr << printed.status().message() << "\n";
      return 1;
    }
    const EdgeError e = measureEdges(out / kPrintTiff, cx, cy, 160.0, 50.0, 0.1);
    std::cout << json{{"case", "samples"},         {"samples", samples},
                      {"rays", printed->rays},     {"traceSeconds", printed->trace_seconds},
                      {"edgeErrorMeanPx", e.mean}, {"edgeErrorMaxPx", e.max},
                      {"edgeRows", e.rows}}
                     .dump()
              << std::endl;
    fs::remove_all(out);
  }
  fs::remove_all(dir);
  return 0;
}
