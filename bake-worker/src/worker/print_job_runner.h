// A print job in the worker loop (issue 14; DESIGN.md "Inspection tools"): a claimed job whose
// inputs are protocol::PrintJobInputs renders the print (print/print_renderer.h) of the named
// published version into the worker's scratch <scratch>/job<id>/ (job_runner.h stagingDir),
// puts its files through the blob store under
// "prints/<print id>/" and finishes the job and the print's row in one catalog transaction
// (Catalog::completePrint). Progress goes over the job like a bake's (stage "print", heartbeats
// every heartbeat_ms). A cancelled print (DELETE /api/jobs/{job}, or the lease lost) stops between
// bands and leaves no files; a killed worker leaves its staging folder (swept) and, at worst,
// files under prints/<id>/ that the retry overwrites; any failure after the files were put
// removes them.
#pragma once

#include <atomic>

#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog.h"
#include "patina/protocol/status.h"
#include "worker/job_runner.h"

namespace patina::bake {

// Runs the claimed print job `job` to its end state. Returns an error only when the catalog
// itself fails (as runNextJob does).
protocol::Status runPrintJob(catalog::Catalog& catalog, blobstore::BlobStore& blobs, const WorkerOptions& options,
                             const catalog::Job& job, const std::atomic<bool>& stop);

}  // namespace patina::bake
