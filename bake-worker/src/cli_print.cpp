// `patina-bake print --model M --request R.json --out DIR [--threads N] [--single-rays]`: a
// technical print (print/print_renderer.h) of the published version M (a patina-model/1 file or
// /2 folder) as the worker renders it, offline: DIR (which must not exist) receives print.tif,
// preview.png, print.json and section-<i>.svg; stdout gets {"out", "rays", "loadSeconds" (decoding
// the surface), "sceneSeconds" (the BVH), "seconds" (the print, BVH included), "traceSeconds",
// "raysPerSecond", "width", "height"}. `--single-rays` traces with one
// rtcIntersect1 per ray instead of packets of 16 (the benchmark's baseline).
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "cli_args.h"
#include "patina/protocol/print_request.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"

namespace patina::bake {

int runPrintCommand(const Args& args) {
  const ParsedArgs a = parseArgs(args, {"--model", "--request", "--out", "--threads"}, {"--single-rays"});
  auto usage = [](const std::string& why) {
    std::cerr << "patina-bake print: " << why
              << "\nusage: patina-bake print --model M --request R.json --out DIR [--threads N] [--single-rays]\n";
    return kExitUsage;
  };
  if (!a.error.empty()) return usage(a.error);
  for (const char* required : {"--model", "--request", "--out"}) {
    if (!a.values.count(required)) return usage(std::string(required) + " is required");
  }
  PrintOptions options;
  options.packets = !a.flags.count("--single-rays");
  if (a.values.count("--threads")) {
    try {
      options.threads = std::stoi(a.values.at("--threads"));
    } catch (const std::exception&) {
      return usage("--threads must be a number");
    }
  }
  const std::string request_file = a.values.at("--request");
  std::ifstream in(request_file, std::ios::binary);
  if (!in) return reportFailure(protocol::notFound(request_file + ": no such file"));
  std::stringstream text;
  text << in.rdbuf();
  auto request = protocol::PrintRequest::parse(text.str());
  if (!request.isOk())
    return reportFailure(protocol::Status(request.status().code(), request_file + ": " + request.status().message()));
  const auto load_started = std::chrono::steady_clock::now();
  auto surface = loadPrintSurface(a.values.at("--model"), options.threads);
  const double load_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - load_started).count();
  if (!surface.isOk()) return reportFailure(surface.status());
  auto printed = renderPrint(*surface, *request, a.values.at("--out"), options,
                             {{"file", a.values.at("--model")}, {"units", surface->units}});
  if (!printed.isOk()) return reportFailure(printed.status());
  const nlohmann::json summary = {
      {"out", a.values.at("--out")},
      {"width", printed->sidecar["image"]["width"]},
      {"height", printed->sidecar["image"]["height"]},
      {"triangles", surface->triangles.size()},
      {"rays", printed->rays},
      {"loadSeconds", load_seconds},
      {"sceneSeconds", printed->scene_seconds},
      {"seconds", printed->seconds},
      {"traceSeconds", printed->trace_seconds},
      {"traceCpuSeconds", printed->trace_cpu_seconds},
      {"raysPerSecond", printed->trace_seconds > 0 ? double(printed->rays) / printed->trace_seconds : 0.0},
  };
  std::cout << summary.dump(2) << "\n";
  return kExitOk;
}

}  // namespace patina::bake
