// Technical-print benchmark (issue 14; docs/benchmarks.md "Technical prints"). Not a test:
// prints one JSON object per case.
//   print_bench --model M [--threads T] [--dir D] [--width-px N] [--style S] [--compression C] [--calibration]
//               [--no-single] [--rounds R]
// M is a published version (units mm).
// 1. rays/s: the same front print of the whole model (default window), N px wide (4000), in style S
//    (lambert; the model must have the attribute the style reads), traced
//    in packets of 16 (rtcIntersect16, what prints use) and with one rtcIntersect1 per ray in the
//    same coherent order (left out with --no-single: it takes 3-4 times the packets' time and is
//    not part of the ratio); and the bare Embree loop: the same number of parallel rays over the
//    same window, in the same 4 x 4 packets on the same threads, through the same OrthoScene,
//    with nothing else (no shading, no image, no file) — what the renderer's overhead is read against
//    (printBandsOverBareCpu: rays per CPU second of the print's bands — ray set-up, trace, shade,
//    encode, the tiles compressed and written — against the bare loop's; printOverBareCpu: the whole
//    print's CPU, its BVH build, preview PNG and sidecar too, against the bare loop without its
//    build; printOverBareCpuBothBuilds: the bare loop with its build);
//    each case also states its CPU seconds (every thread) and the print its TIFF's compression and
//    bytes (--compression C: what each zip level trades), and the ratio is given per wall second and
//    per CPU second; --rounds R alternates print and bare loop R times and ends with the least CPU
//    of each side over the rounds and their ratios (the single-ray print only in the first round);
// 2. with --calibration (M baked from `patina-bake generate --kind calibration`): samples 1/4/16:
//    seconds and the error of the step edges found in the image, subpixel, along rows crossing
//    the block's vertical edges at x = 0, 30, 60, 90 (four windows, shifted so the edges fall
//    0.123 .. 0.877 px into a pixel): edge = first pixel + the summed coverage of the lambert
//    shade (a face-on face has one value) against the paper, in linear light; error =
//    |edge - true| in pixels, mean and max over the rows.
// 3. print_bench --check-srgb: the sRGB byte table (print/srgb_byte.h) against the pow + lround code
//    it replaced, for every float in [0, 1] (1,065,353,217 of them); prints the mismatches (0).
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "generate/calibration.h"
#include "parallel_for.h"
#include "patina/protocol/print_request.h"
#include "print/ortho_scene.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"
#include "print/srgb_byte.h"
#include "process_cpu.h"
#include "raycast/ray_scene.h"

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
  double width_px = 4000;
  std::string style = "lambert";
  std::string compression = "zip";  // the print request's default
  bool calibration = false, single = true;
  int rounds = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--check-srgb") {
      const SrgbByteTable& table = srgbByteTable();
      const auto t0 = std::chrono::steady_clock::now();
      std::uint64_t floats = 0, mismatches = 0;
      for (std::uint32_t bits = 0; bits <= 0x3F800000u; ++bits, ++floats) {
        float c = std::bit_cast<float>(bits);
        const std::uint8_t table_byte = table.encode(c);
        c = std::clamp(c, 0.0f, 1.0f);
        const float srgb = c <= 0.0031308f ? c * 12.92f : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
        mismatches += table_byte != std::uint8_t(std::lround(std::clamp(srgb, 0.0f, 1.0f) * 255.0f)) ? 1 : 0;
      }
      std::cout << json{{"case", "sRGB byte table against pow + lround, every float in [0, 1]"},
                        {"floats", floats},
                        {"mismatches", mismatches},
                        {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}}
                       .dump()
                << std::endl;
      return mismatches == 0 ? 0 : 1;
    }
    if (a == "--calibration") {
      calibration = true;
      continue;
    }
    if (a == "--no-single") {
      single = false;
      continue;
    }
    if (i + 1 >= argc) break;
    if (a == "--model") model = argv[++i];
    else if (a == "--threads") threads = std::stoi(argv[++i]);
    else if (a == "--dir") dir = argv[++i];
    else if (a == "--width-px") width_px = std::stod(argv[++i]);
    else if (a == "--style") style = argv[++i];
    else if (a == "--compression") compression = argv[++i];
    else if (a == "--rounds") rounds = std::max(1, std::stoi(argv[++i]));
  }
  if (model.empty()) {
    std::cerr << "usage: print_bench --model M [--threads T] [--dir D] [--width-px N] [--style S] [--compression C] "
                 "[--calibration] [--no-single] [--rounds R]\n";
    return 64;
  }
  fs::create_directories(dir);
  auto surface = loadPrintSurface(model, threads);
  if (!surface.isOk()) {
    std::cerr << surface.status().message() << "\n";
    return 1;
  }
  const double w = 160, h = 50;
  int run = 0;
  // 1. packets vs single rays: the whole model, front, width_px wide.
  const double model_width = (surface->hi[0] - surface->lo[0]) * 1.02;
  const json whole = {
      {"view", "front"}, {"mmPerPixel", model_width / width_px}, {"style", style}, {"compression", compression}};
  const patina::protocol::PrintRequest whole_request = *patina::protocol::PrintRequest::fromJson(whole);
  // The least CPU seconds of each side over the rounds (a round's CPU scatters by up to 40 % on
  // the shared machine, and only what neither side's neighbours slowed down compares).
  struct Least {
    double print = 1e300, print_bands = 1e300, bare = 1e300, bare_build = 1e300;
  } least;
  std::uint64_t print_rays = 0, bare_rays = 0;
  for (int round = 0; round < rounds; ++round) {
    std::uint64_t whole_width = 0, whole_height = 0;
    double packet_rays_per_second = 0, packet_rays_per_cpu_second = 0, packet_rays_per_band_cpu_second = 0;
    for (bool packets : {true, false}) {
      if (!packets && (!single || round > 0)) break;
      PrintOptions options;
      options.threads = threads;
      options.packets = packets;
      const fs::path out = dir / ("rays-" + std::to_string(run++));
      const double cpu0 = processCpuSeconds();
      auto printed = renderPrint(*surface, whole_request, out, options);
      const double cpu = processCpuSeconds() - cpu0;
      if (!printed.isOk()) {
        std::cerr << printed.status().message() << "\n";
        return 1;
      }
      // The TIFF's bytes: what the compression level trades against the write's CPU.
      const auto tiff_bytes = fs::file_size(out / kPrintTiff);
      whole_width = printed->sidecar["image"]["width"];
      whole_height = printed->sidecar["image"]["height"];
      if (packets) {
        packet_rays_per_second = double(printed->rays) / printed->trace_seconds;
        packet_rays_per_cpu_second = double(printed->rays) / cpu;
        packet_rays_per_band_cpu_second = double(printed->rays) / printed->trace_cpu_seconds;
        print_rays = printed->rays;
        least.print = std::min(least.print, cpu);
        least.print_bands = std::min(least.print_bands, printed->trace_cpu_seconds);
      }
      std::cout << json{{"case", packets ? "print, rtcIntersect16 packets" : "print, rtcIntersect1 coherent loop"},
                        {"round", round},
                        {"width", printed->sidecar["image"]["width"]},
                        {"height", printed->sidecar["image"]["height"]},
                        {"triangles", surface->triangles.size()},
                        {"rays", printed->rays},
                        {"traceSeconds", printed->trace_seconds},
                        {"raysPerSecond", double(printed->rays) / printed->trace_seconds},
                        {"seconds", printed->seconds},
                        {"cpuSeconds", cpu},
                        {"bandsCpuSeconds", printed->trace_cpu_seconds},
                        {"compression", printed->sidecar["image"]["compression"]},
                        {"tiffBytes", tiff_bytes}}
                       .dump()
                << std::endl;
      fs::remove_all(out);
    }
    // 1b. The bare loop: rays from the front over the print's window (box centre, the print's
    // pixel and size), packets of 4 x 4 pixels, block rows across the threads.
    const std::uint64_t pw = whole_width, ph = whole_height;
    const double pixel = model_width / width_px;
    const double cx = 0.5 * (surface->lo[0] + surface->hi[0]), cy = 0.5 * (surface->lo[1] + surface->hi[1]);
    const float z0 = float(surface->hi[2] + 1.0);
    const auto t0 = std::chrono::steady_clock::now();
    const double build_cpu0 = processCpuSeconds();
    OrthoScene scene(*surface, threads);
    const auto t1 = std::chrono::steady_clock::now();
    const double cpu0 = processCpuSeconds();
    const double build_cpu = cpu0 - build_cpu0;
    std::atomic<std::uint64_t> hits{0};
    const std::size_t block_rows = (ph + 3) / 4;
    ParallelOptions parallel;
    parallel.threads = threads;
    parallelFor(block_rows, parallel, [&](const ParallelChunk& chunk) {
      ScopedFlushDenormals ftz;
      std::uint64_t local = 0;
      OrthoPacket packet;
      preparePacket(packet, {0.0f, 0.0f, -1.0f});
      RTCRay16& ray = packet.rays.ray;
      for (std::size_t br = chunk.begin; br < chunk.end; ++br) {
        for (std::uint64_t bc = 0; bc < (pw + 3) / 4; ++bc) {
          for (int i = 0; i < kPacketSize; ++i) {
            const std::uint64_t col = bc * 4 + std::uint64_t(i % 4), row = br * 4 + std::uint64_t(i / 4);
            packet.valid[i] = col < pw && row < ph ? -1 : 0;
            ray.org_x[i] = float(cx + (double(col) + 0.5 - 0.5 * double(pw)) * pixel);
            ray.org_y[i] = float(cy + (0.5 * double(ph) - double(row) - 0.5) * pixel);
            ray.org_z[i] = z0;
            ray.tnear[i] = 0.0f;
            ray.tfar[i] = 3.0e38f;
          }
          scene.intersect16(packet);
          for (int i = 0; i < kPacketSize; ++i) local += packet.rays.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID ? 1 : 0;
        }
      }
      hits += local;
    });
    const auto t2 = std::chrono::steady_clock::now();
    const double trace = std::chrono::duration<double>(t2 - t1).count(), cpu = processCpuSeconds() - cpu0;
    bare_rays = pw * ph;
    least.bare = std::min(least.bare, cpu);
    least.bare_build = std::min(least.bare_build, build_cpu);
    std::cout << json{{"case", "bare rtcIntersect16 loop (no shading, no image)"},
                      {"round", round},
                      {"width", pw},
                      {"height", ph},
                      {"rays", pw * ph},
                      {"hits", hits.load()},
                      {"traceSeconds", trace},
                      {"raysPerSecond", double(pw * ph) / trace},
                      {"buildSeconds", std::chrono::duration<double>(t1 - t0).count()},
                      {"buildCpuSeconds", build_cpu},
                      {"cpuSeconds", cpu}}
                     .dump()
              << std::endl;
    const double bare_per_cpu = double(pw * ph) / cpu;
    std::cout << json{{"case", "ratio"},
                      {"round", round},
                      {"printOverBare", packet_rays_per_second / (double(pw * ph) / trace)},
                      // The print's bands (set-up, trace, shade, encode, tiles written) against
                      // the bare loop: rays per CPU second of tracing on both sides.
                      {"printBandsOverBareCpu", packet_rays_per_band_cpu_second / bare_per_cpu},
                      // The whole print's CPU (its BVH build, bands, preview PNG, sidecar).
                      {"printOverBareCpu", packet_rays_per_cpu_second / bare_per_cpu},
                      // Both sides with their BVH build (the print's CPU has its own; the bare
                      // loop's cpuSeconds leave it out): the steadier reading on a large model,
                      // where the build is a large part of either.
                      {"printOverBareCpuBothBuilds",
                       packet_rays_per_cpu_second / (double(pw * ph) / (cpu + build_cpu))}}
                     .dump()
              << std::endl;
  }
  if (rounds > 1) {
    // Least against least: each side's cleanest round.
    const double bare_per_cpu = double(bare_rays) / least.bare;
    std::cout << json{{"case", "least of rounds"},
                      {"rounds", rounds},
                      {"style", style},
                      {"printCpuSeconds", least.print},
                      {"printBandsCpuSeconds", least.print_bands},
                      {"bareCpuSeconds", least.bare},
                      {"bareBuildCpuSeconds", least.bare_build},
                      {"printBandsOverBareCpu", (double(print_rays) / least.print_bands) / bare_per_cpu},
                      {"printOverBareCpu", (double(print_rays) / least.print) / bare_per_cpu},
                      {"printOverBareCpuBothBuilds",
                       (double(print_rays) / least.print) / (double(bare_rays) / (least.bare + least.bare_build))}}
                     .dump()
              << std::endl;
  }
  // 2. samples vs time and edge error, at 0.1 mm/px (the calibration print), the window
  // shifted so the edges fall 0.123, 0.371, 0.629 and 0.877 px into a pixel.
  for (int samples : {1, 4, 16}) {
    if (!calibration) break;
    double sum = 0, worst = 0, seconds = 0;
    int rows = 0;
    std::uint64_t rays = 0;
    for (double shift : {0.0123, 0.0371, 0.0629, 0.0877}) {
      PrintOptions options;
      options.threads = threads;
      const fs::path out = dir / ("samples-" + std::to_string(samples));
      const json body = {{"view", "front"},    {"center", {75.0 + shift, 20.0 + shift, 10}},
                         {"extent", {w, h}},   {"mmPerPixel", 0.1},
                         {"style", "lambert"}, {"samples", samples}};
      auto printed = renderPrint(*surface, *patina::protocol::PrintRequest::fromJson(body), out, options);
      if (!printed.isOk()) {
        std::cerr << printed.status().message() << "\n";
        return 1;
      }
      const EdgeError e = measureEdges(out / kPrintTiff, 75.0 + shift, 20.0 + shift, w, h, 0.1);
      sum += e.mean * e.rows;
      rows += e.rows;
      worst = std::max(worst, e.max);
      seconds += printed->trace_seconds;
      rays += printed->rays;
      fs::remove_all(out);
    }
    std::cout << json{{"case", "samples"},
                      {"samples", samples},
                      {"rays", rays},
                      {"traceSeconds", seconds},
                      {"edgeErrorMeanPx", sum / rows},
                      {"edgeErrorMaxPx", worst},
                      {"edgeRows", rows}}
                     .dump()
              << std::endl;
  }
  fs::remove_all(dir);
  return 0;
}
