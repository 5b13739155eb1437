// Deviation-map benchmark (issue 15 item 2; docs/benchmarks.md "Deviation maps"). Not a test:
// prints one JSON object per case.
//   deviation_bench [--triangles N] [--threads T] [--dir D]
// 1. a generated relief of N triangles (default 1M) baked as the reference, then the same relief
//    with a 0.5 mm bump of radius 10 mm baked with effects.deviation against it: the
//    bakeDeviation stage's seconds (reference decode + BVH + point queries) and its split;
// 2. igea (../shared/data) moved by 2 degrees and 3 mm, baked with align "icp" against igea:
//    the ICP seconds and iterations and the error of the recovered motion.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <numbers>
#include <string>

#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "ingest/ingest.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"

namespace fs = std::filesystem;
using namespace patina::bake;
using nlohmann::json;

namespace {

json bake(const Mesh& mesh, const fs::path& dir, const std::string& name, const std::string& scene_json,
          const std::optional<fs::path>& reference, int threads) {
  const fs::path ply = dir / (name + ".ply");
  if (!writePly(mesh, ply).isOk()) throw std::runtime_error("cannot write " + ply.string());
  BakeInputs inputs;
  inputs.mesh = ply;
  inputs.out = dir / (name + ".sqlite");
  if (reference) inputs.files["reference"] = *reference;
  auto scene = patina::protocol::parseScene(scene_json);
  if (!scene.isOk()) throw std::runtime_error(scene.status().message());
  inputs.scene = *scene;
  BakeSettings settings;
  settings.threads = threads;
  const auto t0 = std::chrono::steady_clock::now();
  auto reports = runBake(inputs, {}, settings);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!reports.isOk()) throw std::runtime_error(reports.status().message());
  json out = {{"bakeSeconds", seconds}};
  for (const StageReport& r : *reports) {
    if (r.name == "bakeDeviation") out["stage"] = {{"seconds", r.seconds}, {"metrics", r.metrics}};
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t triangles = 1000000;
  int threads = 0;
  fs::path dir = fs::temp_directory_path() / ("patina_deviation_bench_" + std::to_string(::getpid()));
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--triangles") triangles = std::stoull(argv[i + 1]);
    else if (flag == "--threads") threads = std::stoi(argv[i + 1]);
    else if (flag == "--dir") dir = argv[i + 1];
  }
  fs::create_directories(dir);
  try {
    // 1. relief vs bumped relief, N vs N triangles.
    auto relief = generateMesh({"relief", triangles, 1});
    if (!relief.isOk()) throw std::runtime_error(relief.status().message());
    bake(*relief, dir, "reference", R"({"effects":{}})", std::nullopt, threads);
    Mesh bumped = *relief;
    for (Vec3f& p : bumped.positions) {
      const double r = std::hypot(p[0], p[1]);
      if (r < 10.0) p[2] += static_cast<float>(0.25 * (1.0 + std::cos(std::numbers::pi * r / 10.0)));
    }
    json measured =
        bake(bumped, dir, "bumped", R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":2}}})",
             dir / "reference.sqlite", threads);
    json& m = measured["stage"]["metrics"];
    std::cout << json({{"case", "relief " + std::to_string(relief->triangleCount()) + " vs " +
                                    std::to_string(relief->triangleCount()) + " triangles"},
                       {"stageSeconds", measured["stage"]["seconds"]},
                       {"loadSeconds", m["loadSeconds"]},
                       {"bvhSeconds", m["bvhSeconds"]},
                       {"querySeconds", m["querySeconds"]},
                       {"vertices", m["vertices"]},
                       {"max", m["max"]},
                       {"rms", m["rms"]},
                       {"bakeSeconds", measured["bakeSeconds"]}})
                     .dump()
              << std::endl;

    // 2. ICP on igea.
    const fs::path igea = fs::path(PATINA_SHARED_DATA) / "igea.ply";
    auto ingested = ingestMesh(igea);
    if (!ingested.isOk()) throw std::runtime_error(ingested.status().message());
    const Mesh& scan = ingested->mesh;
    bake(scan, dir, "igea", R"({"units":"m","effects":{}})", std::nullopt, threads);
    // 2 degrees about (1,2,3), 3 mm in the xy plane (igea is in metres).
    const double angle = 2.0 * std::numbers::pi / 180.0, c = std::cos(angle), s = std::sin(angle), v = 1 - c;
    const double n = std::sqrt(14.0), k0 = 1 / n, k1 = 2 / n, k2 = 3 / n;
    const double rot[9] = {c + k0 * k0 * v,      k0 * k1 * v - k2 * s, k0 * k2 * v + k1 * s,
                           k1 * k0 * v + k2 * s, c + k1 * k1 * v,      k1 * k2 * v - k0 * s,
                           k2 * k0 * v - k1 * s, k2 * k1 * v + k0 * s, c + k2 * k2 * v};
    const double t[3] = {0.0018, -0.0024, 0.0};
    Mesh moved = scan;
    moved.normals.clear();
    for (Vec3f& p : moved.positions) {
      const double x[3] = {scan.origin[0] + p[0], scan.origin[1] + p[1], scan.origin[2] + p[2]};
      for (int i = 0; i < 3; ++i)
        p[i] = static_cast<float>(rot[i * 3] * x[0] + rot[i * 3 + 1] * x[1] + rot[i * 3 + 2] * x[2] + t[i] -
                                  scan.origin[i]);
    }
    json aligned =
        bake(moved, dir, "igea-moved",
             R"({"units":"m","effects":{"deviation":{"reference":{"model":1},"maxDistance":0.001,"align":"icp"}}})",
             dir / "igea.sqlite", threads);
    const json& icp = aligned["stage"]["metrics"]["icp"];
    // recovered * applied should be the identity
    double r[9] = {0}, tr[3] = {0};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        for (int q = 0; q < 3; ++q) r[i * 3 + j] += icp["transform"][i * 4 + q].get<double>() * rot[q * 3 + j];
        tr[i] += icp["transform"][i * 4 + j].get<double>() * t[j];
      }
      tr[i] += icp["transform"][i * 4 + 3].get<double>();
    }
    const double residual_deg =
        std::acos(std::clamp((r[0] + r[4] + r[8] - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / std::numbers::pi;
    std::cout << json({{"case", "icp igea (" + std::to_string(scan.triangleCount()) + " triangles), 2 deg + 3 mm"},
                       {"icpSeconds", icp["seconds"]},
                       {"iterations", icp["iterations"]},
                       {"samples", icp["samples"]},
                       {"rmsResidualMm", icp["rmsResidual"].get<double>() * 1000.0},
                       {"rotationErrorDeg", residual_deg},
                       {"translationErrorMm", 1000.0 * std::sqrt(tr[0] * tr[0] + tr[1] * tr[1] + tr[2] * tr[2])},
                       {"stageSeconds", aligned["stage"]["seconds"]},
                       {"querySeconds", aligned["stage"]["metrics"]["querySeconds"]}})
                     .dump()
              << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "deviation_bench: " << e.what() << "\n";
    fs::remove_all(dir);
    return 1;
  }
  fs::remove_all(dir);
  return 0;
}
