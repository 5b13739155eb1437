// `patina-bake generate --kind relief|blob|grid|temple --triangles N [--seed S] [--origin X,Y,Z] --out F`:
// a deterministic synthetic mesh, written as binary PLY (or OBJ when F ends in .obj); prints a
// JSON summary on stdout. `--kind calibration` (no --triangles) writes the calibration solid of
// generate/calibration.h, its dimensions in the PLY header's comments and in the summary.
#include <charconv>
#include <chrono>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "cli_args.h"
#include "generate/calibration.h"
#include "generate/generate.h"

namespace patina::bake {
namespace {

bool parseUnsigned(const std::string& s, std::uint64_t& v) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size() && !s.empty();
}

bool parseOrigin(const std::string& s, Vec3d& o) {
  const char* p = s.data();
  const char* end = p + s.size();
  for (int k = 0; k < 3; ++k) {
    auto [q, ec] = std::from_chars(p, end, o[k]);
    if (ec != std::errc()) return false;
    p = q;
    if (k < 2) {
      if (p == end || *p != ',') return false;
      ++p;
    }
  }
  return p == end;
}

}  // namespace

int runGenerateCommand(const Args& args) {
  const ParsedArgs a = parseArgs(args, {"--kind", "--triangles", "--seed", "--out", "--origin"}, {});
  auto usage = [](const std::string& why) {
    std::cerr << "patina-bake generate: " << why
              << "\nusage: patina-bake generate --kind relief|blob|grid|temple --triangles N [--seed S] "
                 "[--origin X,Y,Z] --out F.ply|F.obj\n"
                 "       patina-bake generate --kind calibration [--origin X,Y,Z] --out F.ply|F.obj\n";
    for (const std::string& line : calibrationDescription()) std::cerr << "         " << line << "\n";
    return kExitUsage;
  };
  if (!a.error.empty()) return usage(a.error);
  for (const char* required : {"--kind", "--out"}) {
    if (!a.values.count(required)) return usage(std::string(required) + " is required");
  }
  GenerateOptions options;
  options.kind = a.values.at("--kind");
  const bool calibration = options.kind == "calibration";
  if (!calibration && !a.values.count("--triangles")) return usage("--triangles is required");
  if (calibration && a.values.count("--triangles"))
    return usage("--kind calibration has fixed dimensions: no --triangles");
  if (!calibration && !parseUnsigned(a.values.at("--triangles"), options.triangles)) {
    return usage("--triangles must be a number");
  }
  if (a.values.count("--seed") && !parseUnsigned(a.values.at("--seed"), options.seed)) {
    return usage("--seed must be a number");
  }
  if (a.values.count("--origin") && !parseOrigin(a.values.at("--origin"), options.origin)) {
    return usage("--origin must be X,Y,Z");
  }
  const std::filesystem::path out = a.values.at("--out");
  const auto t0 = std::chrono::steady_clock::now();
  auto mesh = generateMesh(options);
  if (!mesh.isOk()) return reportFailure(mesh.status());
  const bool obj = out.extension() == ".obj" || out.extension() == ".OBJ";
  const std::vector<std::string> comments = calibration ? calibrationDescription() : std::vector<std::string>{};
  const protocol::Status written = obj ? writeObj(*mesh, out) : writePly(*mesh, out, comments);
  if (!written.isOk()) return reportFailure(written);
  std::error_code ec;
  const auto bytes = std::filesystem::file_size(out, ec);
  const nlohmann::json summary = {
      {"kind", options.kind},
      {"seed", options.seed},
      {"vertices", mesh->vertexCount()},
      {"triangles", mesh->triangleCount()},
      {"out", out.string()},
      {"format", obj ? "obj" : "ply-binary-little-endian"},
      {"bytes", ec ? 0 : bytes},
      {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
  };
  nlohmann::json printed = summary;
  if (calibration) printed["dimensions"] = comments;
  std::cout << printed.dump(2) << "\n";
  return kExitOk;
}

}  // namespace patina::bake
