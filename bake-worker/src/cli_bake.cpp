// `patina-bake bake --mesh F [--photos DIR --cameras F] --scene S.json --out DIR|model.sqlite
// [--cache DIR]`: the offline bake, the same runBake() pipeline the workers run. With --cache,
// stages whose inputs did not change since the last bake with the same DIR are loaded from it
// ("reused": true in their report). Prints the stage reports as JSON on stdout, stage progress
// on stderr; exit codes as in cli.h.
#include <fstream>
#include <iostream>
#include <mutex>
#include <set>
#include <sstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "cli_args.h"
#include "pipeline.h"

namespace patina::bake {
namespace {

constexpr const char* kBakeUsage =
    "usage: patina-bake bake --mesh F [--photos DIR --cameras F] --scene S.json --out DIR|model.sqlite\n"
    "       [--position-bits 10..30] [--normal-bits 4..30] [--draco-level 0..10] [--cell-triangles N]\n"
    "       [--threads N] [--cache DIR] [--reference REF] [--probes DIR] [--quiet]\n"
    "       [--block-triangles N] [--halo-factor X] [--far-triangles N]\n"
    "  --block-triangles N  AO / SH / sun / photo colour by blocks of N finest triangles (0: one BVH of the\n"
    "               whole mesh); --halo-factor X the near field's reach in far-level node errors;\n"
    "               --far-triangles N the far field's level budget (lighting/block_tracing.h)\n"
    "  --out DIR    a patina-model/2 folder (index.json + chunks.pack); a name ending in .sqlite\n"
    "               writes a patina-model/1 file\n"
    "  --cache DIR  bake cache folder: a re-bake reruns only the stages whose inputs changed\n"
    "  --reference REF  the published version (folder or .sqlite) a deviation map measures against\n"
    "  --probes DIR the captured sky probes of sky.probes \"upload\": the files and a probes.json\n"
    "               {\"probes\":[{\"file\":\"0630.exr\",\"time\":\"06:30\"},...]}\n"
    "               (every named input file a stage reads, stages/stage_table.h, is an option --<name> F)";

bool parseInt(const std::string& text, int lo, int hi, int& out) {
  try {
    std::size_t used = 0;
    long v = std::stol(text, &used);
    if (used != text.size() || v < lo || v > hi) return false;
    out = static_cast<int>(v);
    return true;
  } catch (...) {
    return false;
  }
}

}  // namespace

int runBakeCommand(const Args& args) {
  std::set<std::string> with_value = {"--mesh",           "--scene",         "--out",         "--photos",
                                      "--cameras",        "--position-bits", "--normal-bits", "--draco-level",
                                      "--cell-triangles", "--threads",       "--cache",       "--block-triangles",
                                      "--halo-factor",    "--far-triangles"};
  // The named input files of the stages (BakeInputs::files), e.g. --reference.
  const std::vector<std::string> input_files = stageInputFileNames();
  for (const std::string& name : input_files) with_value.insert("--" + name);
  const ParsedArgs a = parseArgs(args, with_value, {"--quiet"});
  auto usage = [](const std::string& why) {
    std::cerr << "patina-bake bake: " << why << "\n" << kBakeUsage << "\n";
    return kExitUsage;
  };
  if (!a.error.empty()) return usage(a.error);
  for (const char* required : {"--mesh", "--scene", "--out"})
    if (!a.values.count(required)) return usage(std::string(required) + " is required");
  if (a.values.count("--photos") != a.values.count("--cameras")) return usage("--photos and --cameras go together");

  BakeSettings settings;
  struct IntOption {
    const char* name;
    int lo, hi;
    int* target;
  };
  int cell_triangles = static_cast<int>(settings.hierarchy.max_cell_triangles);
  const IntOption int_options[] = {{"--position-bits", 10, 30, &settings.position_bits},
                                   {"--normal-bits", 4, 30, &settings.normal_bits},
                                   {"--draco-level", 0, 10, &settings.draco_level},
                                   {"--cell-triangles", 64, 1 << 20, &cell_triangles},
                                   {"--threads", 1, 1024, &settings.threads}};
  for (const IntOption& o : int_options) {
    auto it = a.values.find(o.name);
    if (it != a.values.end() && !parseInt(it->second, o.lo, o.hi, *o.target))
      return usage(std::string(o.name) + " must be an integer in [" + std::to_string(o.lo) + ", " +
                   std::to_string(o.hi) + "], got '" + it->second + "'");
  }
  settings.hierarchy.max_cell_triangles = static_cast<std::uint32_t>(cell_triangles);
  for (const char* name : {"--block-triangles", "--far-triangles"}) {
    const auto it = a.values.find(name);
    if (it == a.values.end()) continue;
    int value = 0;
    if (!parseInt(it->second, 0, 2'000'000'000, value))
      return usage(std::string(name) + " must be an integer in [0, 2000000000], got '" + it->second + "'");
    if (std::string(name) == "--block-triangles") settings.lighting_blocks.block_triangles = std::uint32_t(value);
    if (std::string(name) == "--far-triangles") settings.lighting_blocks.far_triangles = std::uint64_t(value);
  }
  if (const auto it = a.values.find("--halo-factor"); it != a.values.end()) {
    std::size_t used = 0;
    double value = 0;
    try {
      value = std::stod(it->second, &used);
    } catch (...) {
      used = 0;
    }
    if (used != it->second.size() || !(value > 0 && value <= 1e6))
      return usage("--halo-factor must be a number in (0, 1e6], got '" + it->second + "'");
    settings.lighting_blocks.halo_factor = value;
  }

  BakeInputs inputs;
  inputs.mesh = a.values.at("--mesh");
  inputs.out = a.values.at("--out");
  if (a.values.count("--cache")) inputs.cache_dir = a.values.at("--cache");
  for (const std::string& name : input_files) {
    const auto it = a.values.find("--" + name);
    if (it != a.values.end()) inputs.files[name] = it->second;
  }
  if (a.values.count("--photos")) {
    inputs.photos_dir = a.values.at("--photos");
    inputs.cameras = a.values.at("--cameras");
  }
  const std::string scene_path = a.values.at("--scene");
  std::ifstream scene_file(scene_path, std::ios::binary);
  if (!scene_file) return reportFailure(protocol::notFound(scene_path + ": cannot open scene"));
  std::stringstream scene_text;
  scene_text << scene_file.rdbuf();
  auto scene = protocol::parseScene(scene_text.str());
  if (!scene.isOk())
    return reportFailure(protocol::Status(scene.status().code(), scene_path + ": " + scene.status().message()));
  inputs.scene = std::move(scene).value();

  const bool quiet = a.flags.count("--quiet") > 0;
  std::mutex progress_mutex;
  int last_percent = -1;
  std::string last_stage;
  BakeObserver observer;
  observer.on_progress = [&](std::string_view stage, double fraction) {
    if (quiet) return;
    std::lock_guard<std::mutex> lock(progress_mutex);
    int percent = static_cast<int>(fraction * 100);
    if (stage == last_stage && percent / 10 == last_percent / 10) return;
    last_stage = std::string(stage);
    last_percent = percent;
    std::cerr << "patina-bake: " << stage << " " << percent << "%\n";
  };
  auto reports = runBake(inputs, observer, settings);
  if (!reports.isOk()) return reportFailure(reports.status());
  nlohmann::json out = nlohmann::json::array();
  for (const StageReport& r : *reports)
    out.push_back({{"name", r.name}, {"seconds", r.seconds}, {"reused", r.reused}, {"metrics", r.metrics}});
  std::cout << nlohmann::json({{"out", inputs.out.string()}, {"stages", out}}).dump(2) << "\n";
  return kExitOk;
}

}  // namespace patina::bake
