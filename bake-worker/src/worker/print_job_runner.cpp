// Print jobs in the worker loop: see print_job_runner.h.
#include "worker/print_job_runner.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "failpoint.h"
#include "patina/blobstore/blob_store.h"
#include "patina/protocol/print_request.h"
#include "patina/protocol/stage_report.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"
#include "worker/job_heartbeat.h"

namespace patina::bake {

using protocol::Status;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kStage = "print";

std::string stagesJson(double fraction, double seconds, const json& metrics) {
  std::vector<protocol::StageRecord> records = {{kStage, fraction, seconds, std::nullopt, std::nullopt}};
  if (!metrics.is_null()) records[0].metrics = metrics;
  return protocol::stageRecordsToJson(records).dump();
}

}  // namespace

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
  const fs::path staging = stagingDir(job, options);
  std::error_code ec;
  fs::remove_all(staging, ec);  // a killed attempt's leftovers
  fs::create_directories(staging, ec);
  if (ec) return catalog.failJob(job.id, options.worker_id, what + "cannot create " + staging.string(), true);

  const auto started = std::chrono::steady_clock::now();
  std::atomic<double> fraction{0.0};
  JobHeartbeat heartbeat(catalog, job.id, options.worker_id, options.lease_ms, options.heartbeat_ms, [&] {
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const double f = fraction.load();
    return JobBeat{kStage, std::min(f, 0.999), stagesJson(f, seconds, json())};
  });
  auto lost = [&] { return heartbeat.lost(); };

  PrintOptions print_options;
  print_options.cancelled = [&] { return lost() || stop.load(); };
  int bands = 0;
  print_options.progress = [&](double f) {
    fraction = f;
    if (++bands == 1) failpoint("print.afterBand");  // PATINA_FAILPOINT: tests/integration/print_job_test.cpp
  };
  const fs::path out = staging / "print";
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
  heartbeat.stop();

  Status outcome = Status::ok();
  if (result.isOk() && !lost() && !stop) {
    // The files under prints/<id>/, then the one transaction that names them.
    const std::string prefix = protocol::PrintFiles::prefix(print->id);
    protocol::PrintFiles files;
    files.tiff = prefix + kPrintTiff;
    files.preview = prefix + kPrintPreview;
    files.sidecar = prefix + kPrintSidecar;
    for (std::size_t i = 0; i < inputs->request.sections.size(); ++i)
      files.sections.push_back(prefix + sectionSvgName(i));
    std::vector<std::string> put;
    Status stored = Status::ok();
    for (const std::string& key : files.keys()) {
      stored = blobs.putFile(key, out / key.substr(prefix.size()));
      if (!stored.isOk()) break;
      put.push_back(key);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const json metrics = {{"rays", result->rays},
                          {"traceSeconds", result->trace_seconds},
                          {"width", result->sidecar["image"]["width"]},
                          {"height", result->sidecar["image"]["height"]}};
    Status completed = stored.isOk() ? catalog.completePrint(job.id, options.worker_id, files.toJson().dump(),
                                                             stagesJson(1.0, seconds, metrics))
                                     : stored;
    if (!completed.isOk()) {
      for (const std::string& key : put) (void)blobs.remove(key);
      // A store failure (disk full, a quota) fails the job with the reason; a catalog answer
      // (the lease went elsewhere: that worker owns the job now) is passed on.
      outcome = stored.isOk() ? completed
                              : catalog.failJob(job.id, options.worker_id, "print: " + stored.message(),
                                                stored.code() == protocol::StatusCode::kIoError);
    }
  } else if (lost()) {
    // Cancelled, or another worker owns it now: leave the job alone.
  } else if (stop) {
    outcome = catalog.requeueJob(job.id, options.worker_id, "worker stopped before the print finished");
  } else {
    outcome = catalog.failJob(job.id, options.worker_id, result.status().message(),
                              result.status().code() == protocol::StatusCode::kIoError);
  }
  fs::remove_all(staging, ec);
  if (!outcome.isOk() && outcome.code() != protocol::StatusCode::kFailedPrecondition) return outcome;
  return Status::ok();
}

}  // namespace patina::bake
