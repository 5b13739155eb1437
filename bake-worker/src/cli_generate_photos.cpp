// `patina-bake generate-photos --out DIR [--side N] [--shots K] [--size WxH] [--seed S]`: a
// registered photo set with a known answer for tests, demos and benchmarks of the colour bake
// (issue 6 item 6): DIR/relief.ply (the generated relief, (N-1)^2 * 2 triangles), DIR/shot_<i>.png
// rendered from K orbiting cameras (shot_1 exposure/white-balance biased, shot_2 out of focus,
// shot_3 with an occluder; noise and lens distortion on all) and DIR/cameras.json (Patina JSON,
// image names = the photo file names). Prints a JSON summary on stdout.
#include <charconv>
#include <chrono>
#include <filesystem>
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "cli_args.h"
#include "color/synthetic_photos.h"
#include "generate/generate.h"

namespace patina::bake {
namespace {

bool parseInt(const std::string& s, int lo, int hi, int& v) {
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size() && !s.empty() && v >= lo && v <= hi;
}

}  // namespace

int runGeneratePhotosCommand(const Args& args) {
  const ParsedArgs a = parseArgs(args, {"--out", "--side", "--shots", "--size", "--seed"}, {});
  auto usage = [](const std::string& why) {
    std::cerr << "patina-bake generate-photos: " << why
              << "\nusage: patina-bake generate-photos --out DIR [--side N] [--shots K] [--size WxH] [--seed S]\n";
    return kExitUsage;
  };
  if (!a.error.empty()) return usage(a.error);
  if (!a.values.count("--out")) return usage("--out is required");
  int side = 80, shots = 6, width = 200, height = 150, seed = 3;
  if (a.values.count("--side") && !parseInt(a.values.at("--side"), 8, 4096, side)) {
    return usage("--side must be an integer in [8, 4096]");
  }
  if (a.values.count("--shots") && !parseInt(a.values.at("--shots"), 4, 256, shots)) {
    return usage("--shots must be an integer in [4, 256]");
  }
  if (a.values.count("--seed") && !parseInt(a.values.at("--seed"), 0, 1 << 30, seed)) {
    return usage("--seed must be a non-negative integer");
  }
  if (a.values.count("--size")) {
    const std::string& s = a.values.at("--size");
    const auto x = s.find('x');
    if (x == std::string::npos || !parseInt(s.substr(0, x), 16, 16384, width) ||
        !parseInt(s.substr(x + 1), 16, 16384, height)) {
      return usage("--size must be WxH with W, H in [16, 16384]");
    }
  }
  const std::filesystem::path out = a.values.at("--out");
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  std::filesystem::create_directories(out, ec);
  if (ec) return reportFailure(protocol::ioError("cannot create " + out.string() + ": " + ec.message()));
  const color::TexturedMesh relief = color::makeTexturedRelief(side);
  const RayScene scene(relief.mesh);
  const auto rig_shots = color::orbitShots(relief.mesh, shots, width, height, {0, 0, 1}, 50, 2.6, -0.03, 0.0,
                                           static_cast<std::uint64_t>(seed));
  auto rig = color::writePhotoSet(relief, scene, rig_shots, out, 0);
  if (!rig.isOk()) return reportFailure(rig.status());
  const protocol::Status written = writePly(relief.mesh, out / "relief.ply");
  if (!written.isOk()) return reportFailure(written);
  nlohmann::json photos = nlohmann::json::array();
  for (const protocol::Camera& c : rig->cameras) photos.push_back(c.image);
  const nlohmann::json summary = {
      {"mesh", (out / "relief.ply").string()},
      {"cameras", (out / "cameras.json").string()},
      {"photos", photos},
      {"triangles", relief.mesh.triangleCount()},
      {"width", width},
      {"height", height},
      {"biased", "shot_1.png"},
      {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()},
  };
  std::cout << summary.dump(2) << "\n";
  return kExitOk;
}

}  // namespace patina::bake
