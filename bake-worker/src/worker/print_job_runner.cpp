// Print jobs in the worker loop: see print_job_runner.h.
#include "worker/print_job_runner.h"

#include <algorithm>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "failpoint.h"
#include "patina/blobstore/blob_store.h"
#include "patina/protocol/print_request.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"
#include "worker/job_heartbeat.h"

namespace patina::bake {

using protocol::Status;
namespace fs = std::filesystem;
using nlohmann::json;

Status runPrintJob(catalog::Catalog& catalog, blobstore::BlobStore& blobs, const WorkerOptions& options,
                   const catalog::Job& job, const std::atomic<bool>& stop) {
  const std::string what = "job " + std::to_string(job.id) + ": ";
  auto inputs = protocol::PrintJobInputs::parse(job.inputs_json);
  if (!inputs.isOk()) return catalog.failJob(job.id, options.worker_id, what + inputs.status().message(), false);
  auto print = catalog.printOfJob(job.id);
  if (!print.isOk()) {
    if (print.status().code() != protocol::StatusCode::kNotFound) return print.status();
    return catalog.failJob(job.id, options.worker_id, what + print.status().message(), false);
  }
  SingleStageJob run(catalog, options, job, "print", stop);
  if (auto ended = run.start()) return *ended;

  PrintOptions print_options;
  print_options.cancelled = [&] { return run.cancelled(); };
  int bands = 0;
  print_options.progress = [&](double f) {
    run.progress(f);
    if (++bands == 1) failpoint("print.afterBand");  // PATINA_FAILPOINT: tests/integration/print_job_test.cpp
  };
  const fs::path out = run.staging() / "print";
  protocol::StatusOr<PrintResult> result = protocol::internalError("print did not run");
  try {
    auto surface = loadPrintSurface(options.data_dir / inputs->file);
    if (!surface.isOk()) {
      result = surface.status();
    } else {
      const json model = {{"id", inputs->model}, {"version", inputs->version}, {"units", surface->units}};
      result = renderPrint(*surface, inputs->request, out, print_options, model);
    }
  } catch (const std::exception& e) {
    result = protocol::internalError(std::string("print threw: ") + e.what());
  }
  return run.finish(result.status(), [&] {
    // The files under prints/<id>/, then the one transaction that names them.
    const std::string prefix = protocol::PrintFiles::prefix(print->id);
    protocol::PrintFiles files;
    files.tiff = prefix + kPrintTiff;
    files.preview = prefix + kPrintPreview;
    files.sidecar = prefix + kPrintSidecar;
    for (std::size_t i = 0; i < inputs->request.sections.size(); ++i)
      files.sections.push_back(prefix + sectionSvgName(i));
    std::vector<std::pair<std::string, fs::path>> local;
    for (const std::string& key : files.keys()) local.push_back({key, out / key.substr(prefix.size())});
    return run.putThenComplete(blobs, local, [&] {
      const json metrics = {{"rays", result->rays},
                            {"traceSeconds", result->trace_seconds},
                            {"width", result->sidecar["image"]["width"]},
                            {"height", result->sidecar["image"]["height"]}};
      return catalog.completePrint(job.id, options.worker_id, files.toJson().dump(),
                                   run.stagesJson(1.0, run.seconds(), metrics));
    });
  });
}

}  // namespace patina::bake
