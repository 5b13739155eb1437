#include "cli.h"

#include <cstdio>
#include <cstring>
#include <functional>
#include <iostream>
#include <string_view>
#include <vector>

namespace patina::bake {

int exitCodeFor(const protocol::Status& status) {
  using protocol::StatusCode;
  switch (status.code()) {
    case StatusCode::kOk: return kExitOk;
    case StatusCode::kInvalidArgument: return 65;
    case StatusCode::kNotFound: return 66;
    case StatusCode::kUnsupported: return 67;
    case StatusCode::kResourceExhausted: return 68;
    case StatusCode::kFailedPrecondition: return 69;
    case StatusCode::kIoError: return 74;
    case StatusCode::kInternal: return 70;
  }
  return 70;
}

int reportFailure(const protocol::Status& status) {
  std::cerr << "patina-bake: " << status.message() << "\n";
  return exitCodeFor(status);
}

namespace {

struct Command {
  std::string_view name;
  std::string_view usage;
  std::function<int(const Args&)> run;
};

// The subcommands, in the order `patina-bake --help` lists them.
const std::vector<Command> kCommands = {
    // One entry per subcommand (see cli.h for their contracts).
    {"ingest", "ingest --mesh F [--weld auto|always|never] [--remove-unreferenced] [--no-edges]", runIngestCommand},
    {"generate",
     "generate --kind relief|blob|grid|temple --triangles N [--seed S] [--origin X,Y,Z] --out F.ply|F.obj\n"
     "           | --kind calibration [--origin X,Y,Z] --out F.ply  (stepped block, holes, sphere; mm)",
     runGenerateCommand},
    {"generate-photos",
     "generate-photos --out DIR [--side N] [--shots K] [--size WxH] [--seed S]  (relief + photos + cameras.json)",
     runGeneratePhotosCommand},
    {"bake", "bake --mesh F [--photos DIR --cameras F] --scene S.json --out DIR|model.sqlite [--cache DIR]",
     runBakeCommand},
    {"print", "print --model M --request R.json --out DIR [--threads N] [--single-rays]  (a technical print)",
     runPrintCommand},
    {"export",
     "export --model M --out F.glb [--error E] [--threads N] [--draco-speed S]  (GLB of the cut at error E)\n"
     "           | --model M --tiles --out DIR  (3D Tiles 1.1 tileset of the whole DAG)",
     runExportCommand},
    {"worker",
     "worker --data DIR [--catalog URL] [--worker-id ID] [--lease-ms N] [--exit-when-idle]  (also: patina-bake --data DIR)",
     runWorkerCommand},
};

void printUsage(std::ostream& out) {
  out << "usage: patina-bake <command> [options]\n\ncommands:\n";
  for (const Command& c : kCommands) out << "  " << c.usage << "\n";
  out << "\nexit codes: 0 ok, 64 usage, 65 invalid input, 66 not found, 67 unsupported,\n"
         "            68 resource limit, 69 failed precondition, 70 internal, 74 I/O error\n";
}

}  // namespace

int runCli(int argc, char** argv) {
  Args args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    printUsage(args.empty() ? std::cerr : std::cout);
    return args.empty() ? kExitUsage : kExitOk;
  }
  // The worker loop is started as `patina-bake --data DIR` (DESIGN.md "Binaries and CLI").
  if (args[0] == "--data") return runWorkerCommand(args);
  for (const Command& c : kCommands) {
    if (args[0] == c.name) return c.run(Args(args.begin() + 1, args.end()));
  }
  std::cerr << "patina-bake: unknown command '" << args[0] << "'\n";
  printUsage(std::cerr);
  return kExitUsage;
}

}  // namespace patina::bake
