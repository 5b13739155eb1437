// The worker loop behind `patina-bake --data DIR` (DESIGN.md "The walk of one scan", step 2):
// claim a job from the catalog with a lease, keep the lease alive with heartbeats that also
// carry stage progress, run the bake pipeline on the job's inputs in the worker's local scratch
// folder <scratch>/job<id>/ (DATA/staging by default; docs/blob_store.md "Staging") with the
// model's bake cache under the blob store's cache/model<model id>/ (so a re-bake reruns only the
// stages whose inputs changed; the catalog's upload hashes are passed as the content hashes),
// and publish the result as the model's next version: its files through the blob store under
// their final keys, then one catalog transaction that names them (docs/blob_store.md). A worker that
// dies (SIGKILL) simply stops heart-beating: its lease expires and another worker retries the
// job from scratch; its scratch folder is swept. This file is the one place where a bake's
// failure (a Status or an exception) becomes a job state and message in SQLite.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "patina/catalog/catalog.h"
#include "patina/protocol/status.h"
#include "pipeline.h"

namespace patina::bake {

struct WorkerOptions {
  std::filesystem::path data_dir;   // DATA: patina.sqlite, uploads/, staging/, models/, cache/
  std::string catalog_url;          // catalog::openCatalog URL; "" = sqlite:DATA/patina.sqlite
  std::string worker_id;            // lease holder name; default "<hostname>:<pid>"
  std::int64_t lease_ms = 10000;    // a job whose worker is silent this long is retried
  std::int64_t heartbeat_ms = 400;  // lease renewal + progress write interval
  std::int64_t poll_ms = 200;       // idle wait between claims
  bool exit_when_idle = false;      // return when the queue is empty (tests, one-shot runs)
  // Unnamed files under DATA/models/ younger than this are another worker's publish in flight.
  std::int64_t orphan_grace_ms = 10 * 60 * 1000;
  std::uint64_t blob_quota_bytes = 0;  // LocalBlobStore quota over DATA (0: none; tests, small disks)
  // The bakes' local scratch (job<id>/ folders: links to the inputs, the staged version); empty:
  // DATA/staging. Never shared state: only this machine's workers use and sweep it.
  std::filesystem::path scratch_dir;
};

// The pipeline as the worker sees it (runBake/planStages in production).
struct BakeBackend {
  std::function<protocol::StatusOr<std::vector<StageReport>>(const BakeInputs&, const BakeObserver&)> bake;
  std::function<std::vector<std::string>(const protocol::Scene&)> plan;
};

// Claims and runs at most one job. Returns true when a job was processed (whatever its
// outcome), false when none was claimable; an error only when the catalog itself fails.
protocol::StatusOr<bool> runNextJob(catalog::Catalog& catalog, const WorkerOptions& options, const BakeBackend& backend,
                                    const std::atomic<bool>& stop);

// Runs jobs until `stop` is set (or the queue is empty with exit_when_idle). Returns the exit
// code: 0, or exitCodeFor() of a catalog failure.
int runWorkerLoop(const WorkerOptions& options, const BakeBackend& backend, const std::atomic<bool>& stop);

// The local scratch folder of this worker's jobs (docs/blob_store.md "Staging"): scratch_dir,
// or DATA/staging when it is empty; and <scratch>/job<id>, where one job's inputs and outputs
// are until it publishes (swept when its job is not running under a live lease).
std::filesystem::path scratchRoot(const WorkerOptions& options);
std::filesystem::path stagingDir(const catalog::Job& job, const WorkerOptions& options);

// The default worker id: "<hostname>:<pid>".
std::string defaultWorkerId();

}  // namespace patina::bake
