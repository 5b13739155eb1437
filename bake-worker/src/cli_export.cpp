// `patina-bake export --model M --out F.glb [--error E] [--threads N] [--draco-speed S]`: the GLB
// of the cut at geometric error E (model units; default 0, the full-resolution scan) of the
// published version M (a patina-model/1 file or /2 folder), as the worker writes it for
// GET /api/models/{id}/export.glb (export/glb_export.h).
// `patina-bake export --model M --tiles --out DIR`: the 3D Tiles 1.1 tileset (tileset.json +
// n<id>.glb) the worker writes for GET /api/models/{id}/versions/{v}/tiles/tileset.json
// (export/tileset_writer.h); DIR must not exist.
// stdout gets a JSON summary: {"out", "triangles", "vertices", "bytes", "requestedError",
// "cutError", "min", "max", "decodeSeconds", "encodeSeconds", "seconds"} for a GLB,
// {"out", "tiles", "contents", "bytes", "georeferenced", "seconds"} for a tileset.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "cli_args.h"
#include "export/glb_export.h"
#include "export/tileset_writer.h"

namespace patina::bake {

int runExportCommand(const Args& args) {
  const ParsedArgs a = parseArgs(args, {"--model", "--out", "--error", "--threads", "--draco-speed"}, {"--tiles"});
  auto usage = [](const std::string& why) {
    std::cerr << "patina-bake export: " << why
              << "\nusage: patina-bake export --model M --out F.glb [--error E] [--threads N] [--draco-speed S]\n"
                 "       patina-bake export --model M --tiles --out DIR [--threads N] [--draco-speed S]\n";
    return kExitUsage;
  };
  if (!a.error.empty()) return usage(a.error);
  for (const char* required : {"--model", "--out"})
    if (!a.values.count(required)) return usage(std::string(required) + " is required");
  auto number = [&](const char* name, double fallback, double& out) {
    out = fallback;
    if (!a.values.count(name)) return true;
    try {
      std::size_t used = 0;
      out = std::stod(a.values.at(name), &used);
      return used == a.values.at(name).size();
    } catch (const std::exception&) {
      return false;
    }
  };
  double error = 0, threads = 0, speed = 3;
  if (!number("--error", 0, error) || !(error >= 0)) return usage("--error must be a number >= 0 (model units)");
  if (!number("--threads", 0, threads) || threads < 0) return usage("--threads must be a number >= 0");
  if (!number("--draco-speed", 3, speed) || speed < 0 || speed > 10) return usage("--draco-speed must be in [0, 10]");
  const std::filesystem::path model = a.values.at("--model");
  const std::filesystem::path out = a.values.at("--out");
  const auto started = std::chrono::steady_clock::now();
  const nlohmann::json provenance = {{"file", model.string()}};
  if (a.flags.count("--tiles")) {
    if (a.values.count("--error")) return usage("--error is for a GLB; a tileset holds every node");
    if (std::filesystem::exists(out)) return reportFailure(protocol::failedPrecondition(out.string() + ": exists"));
    TilesetOptions options;
    options.threads = int(threads);
    options.draco_speed = int(speed);
    options.provenance = exportProvenance(provenance);
    auto written = writeTileset(model, out, options);
    if (!written.isOk()) return reportFailure(written.status());
    const nlohmann::json summary = {
        {"out", out.string()},
        {"tiles", written->tiles},
        {"contents", written->contents},
        {"bytes", written->bytes},
        {"georeferenced", written->georeferenced},
        {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()}};
    std::cout << summary.dump(2) << "\n";
    return kExitOk;
  }
  auto exported = exportCutGlb(model, error, provenance, int(threads), int(speed));
  if (!exported.isOk()) return reportFailure(exported.status());
  std::ofstream file(out, std::ios::binary | std::ios::trunc);
  file.write(exported->glb.bytes.data(), std::streamsize(exported->glb.bytes.size()));
  if (!file.flush()) return reportFailure(protocol::ioError("cannot write " + out.string()));
  const nlohmann::json summary = {
      {"out", out.string()},
      {"triangles", exported->glb.triangles},
      {"vertices", exported->glb.vertices},
      {"bytes", exported->glb.bytes.size()},
      {"requestedError", exported->requested_error},
      {"cutError", exported->cut_error},
      {"patches", exported->patches},
      {"min", exported->glb.min},
      {"max", exported->glb.max},
      {"decodeSeconds", exported->decode_seconds},
      {"encodeSeconds", exported->encode_seconds},
      {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count()}};
  std::cout << summary.dump(2) << "\n";
  return kExitOk;
}

}  // namespace patina::bake
