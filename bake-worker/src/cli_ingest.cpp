// `patina-bake ingest --mesh F [--weld auto|always|never] [--remove-unreferenced] [--no-edges]`:
// parse and validate one mesh file, print the ingest report as JSON on stdout.
#include <iostream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "cli_args.h"
#include "ingest/ingest.h"

namespace patina::bake {

int runIngestCommand(const Args& args) {
  const ParsedArgs a = parseArgs(args, {"--mesh", "--weld"}, {"--remove-unreferenced", "--no-edges"});
  auto usage = [](const std::string& why) {
    std::cerr
        << "patina-bake ingest: " << why
        << "\nusage: patina-bake ingest --mesh F [--weld auto|always|never] [--remove-unreferenced] [--no-edges]\n";
    return kExitUsage;
  };
  if (!a.error.empty()) return usage(a.error);
  if (!a.values.count("--mesh")) return usage("--mesh is required");
  IngestOptions options;
  if (auto it = a.values.find("--weld"); it != a.values.end()) {
    if (it->second == "auto") options.weld = WeldMode::kAuto;
    else if (it->second == "always") options.weld = WeldMode::kAlways;
    else if (it->second == "never") options.weld = WeldMode::kNever;
    else return usage("--weld must be auto, always or never");
  }
  options.remove_unreferenced = a.flags.count("--remove-unreferenced") > 0;
  options.count_non_manifold = a.flags.count("--no-edges") == 0;
  auto result = ingestMesh(a.values.at("--mesh"), options);
  if (!result.isOk()) return reportFailure(result.status());
  std::cout << result->report.toJson().dump(2) << "\n";
  return kExitOk;
}

}  // namespace patina::bake
