// An export job in the worker loop (issue 16; protocol/model_export.h): a claimed job whose inputs
// are protocol::ExportJobInputs writes the GLB of a cut (export/glb_export.h) or the 3D Tiles
// tileset (export/tileset_writer.h) of the named published version into the worker's scratch
// (job_runner.h stagingDir), puts the files through the blob store under
// "exports/<model>/<version>/" — a tileset's tiles first and tileset.json last, so the key the
// server looks for exists only once every tile does — and finishes the job (Catalog::completeJob).
// Progress goes over the job like a print's (stage "export"). Cancelled or stopped: no file
// (a killed worker's partial tiles are overwritten by the retry); a failure after some files
// were put removes them.
#pragma once

#include <atomic>

#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog.h"
#include "patina/protocol/status.h"
#include "worker/job_runner.h"

namespace patina::bake {

// Runs the claimed export job `job` to its end state. Returns an error only when the catalog
// itself fails (as runNextJob does).
protocol::Status runExportJob(catalog::Catalog& catalog, blobstore::BlobStore& blobs, const WorkerOptions& options,
                              const catalog::Job& job, const std::atomic<bool>& stop);

}  // namespace patina::bake
