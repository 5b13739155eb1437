// `patina-bake --data DIR` (also `patina-bake worker --data DIR`): the worker loop over the
// catalog's job queue (worker/job_runner.h) with the real pipeline (runBake, planStages).
#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <iostream>
#include <string>

#include "cli.h"
#include "pipeline.h"
#include "worker/job_runner.h"

namespace patina::bake {

namespace {

std::atomic<bool> g_stop{false};

extern "C" void onStopSignal(int /*signal*/) { g_stop = true; }

bool parseInt(const std::string& text, std::int64_t& out) {
  try {
    std::size_t used = 0;
    out = std::stoll(text, &used);
    return used == text.size() && out > 0;
  } catch (...) {
    return false;
  }
}

}  // namespace

int runWorkerCommand(const Args& args) {
  WorkerOptions options;
  std::int64_t quota = 0;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    std::string v;
    if (a == "--data" && value(v)) {
      options.data_dir = v;
    } else if (a == "--catalog" && value(v)) {
      options.catalog_url = v;
    } else if (a == "--scratch" && value(v)) {
      options.scratch_dir = v;
    } else if (a == "--worker-id" && value(v)) {
      options.worker_id = v;
    } else if ((a == "--lease-ms" && value(v) && parseInt(v, options.lease_ms)) ||
               (a == "--heartbeat-ms" && value(v) && parseInt(v, options.heartbeat_ms)) ||
               (a == "--poll-ms" && value(v) && parseInt(v, options.poll_ms))) {
      // parsed into `options` by the condition
    } else if (a == "--orphan-grace-ms" && value(v) && (v == "0" || parseInt(v, options.orphan_grace_ms))) {
      if (v == "0") options.orphan_grace_ms = 0;
    } else if (a == "--blob-quota" && value(v) && parseInt(v, quota)) {
      options.blob_quota_bytes = static_cast<std::uint64_t>(quota);
    } else if (a == "--exit-when-idle") {
      options.exit_when_idle = true;
    } else if (a == "--exit-with-parent") {
      // Started by `patina-server --workers N`: stop (like SIGTERM) when the server dies, even
      // by SIGKILL, instead of lingering as an orphan.
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() == 1) g_stop = true;
    } else {
      std::cerr << "patina-bake: worker: bad argument '" << a << "'\n"
                << "usage: patina-bake --data DIR [--catalog URL] [--worker-id ID] [--lease-ms N] [--heartbeat-ms N]"
                   " [--poll-ms N] [--orphan-grace-ms N] [--blob-quota BYTES] [--scratch DIR] [--exit-when-idle]"
                   " [--exit-with-parent]\n";
      return kExitUsage;
    }
  }
  if (options.data_dir.empty()) {
    std::cerr << "patina-bake: worker: --data DIR is required\n";
    return kExitUsage;
  }
  if (options.worker_id.empty()) options.worker_id = defaultWorkerId();
  std::signal(SIGTERM, onStopSignal);
  std::signal(SIGINT, onStopSignal);
  BakeBackend backend;
  backend.bake = [](const BakeInputs& inputs, const BakeObserver& observer) { return runBake(inputs, observer); };
  backend.plan = [](const protocol::Scene& scene) { return planStages(scene); };
  return runWorkerLoop(options, backend, g_stop);
}

}  // namespace patina::bake
