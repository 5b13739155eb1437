// patina-bake's command line: subcommands over patina_bake_lib. main.cpp only calls runCli().
//
// Exit codes (a contract, documented in bake-worker/README.md):
//   0 success, 64 usage error, and one code per Status class of the failure:
//   65 invalid input (kInvalidArgument), 66 not found, 67 unsupported format,
//   68 resource limit, 69 failed precondition, 74 I/O error, 70 internal error.
#pragma once

#include <string>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::bake {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 64;

// The exit code for a failed Status (see the table above).
int exitCodeFor(const protocol::Status& status);

// Prints "patina-bake: <message>" to stderr and returns exitCodeFor(status).
int reportFailure(const protocol::Status& status);

// Subcommands: each takes the arguments after its name.
using Args = std::vector<std::string>;
int runIngestCommand(const Args& args);          // ingest --mesh F
int runGenerateCommand(const Args& args);        // generate --kind K --triangles N --seed S --out F
int runGeneratePhotosCommand(const Args& args);  // generate-photos --out DIR (relief + photos + cameras)
int runBakeCommand(const Args& args);            // bake --mesh F --scene S.json --out model.sqlite
int runPrintCommand(const Args& args);           // print --model M --request R.json --out DIR
int runExportCommand(const Args& args);          // export --model M --out F.glb [--error E] | --tiles --out DIR
int runWorkerCommand(const Args& args);          // --data DIR (the worker loop)

int runCli(int argc, char** argv);

}  // namespace patina::bake
