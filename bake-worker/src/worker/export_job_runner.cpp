// Export jobs in the worker loop: see export_job_runner.h.
#include "worker/export_job_runner.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "export/glb_export.h"
#include "export/tileset_writer.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/stage_report.h"
#include "worker/job_heartbeat.h"

namespace patina::bake {

using protocol::Status;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kStage = "export";

std::string stagesJson(double fraction, double seconds, const json& metrics) {
  std::vector<protocol::StageRecord> records = {{kStage, fraction, seconds, std::nullopt, std::nullopt}};
  if (!metrics.is_null()) records[0].metrics = metrics;
  return protocol::stageRecordsToJson(records).dump();
}

}  // namespace

Status runExportJob(catalog::Catalog& catalog, blobstore::BlobStore& blobs, const WorkerOptions& options,
                    const catalog::Job& job, const std::atomic<bool>& stop) {
  const std::string what = "job " + std::to_string(job.id) + ": ";
  auto inputs = protocol::ExportJobInputs::parse(job.inputs_json);
  if (!inputs.isOk()) return catalog.failJob(job.id, options.worker_id, what + inputs.status().message(), false);
  const fs::path staging = stagingDir(job, options);
  std::error_code ec;
  fs::remove_all(staging, ec);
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
  const fs::path model = options.data_dir / inputs->file;
  const json provenance = exportProvenance({{"model", inputs->model}, {"version", inputs->version}});

  // The files to put: (key, local file), in the order they go in.
  std::vector<std::pair<std::string, fs::path>> files;
  json metrics;
  Status result = Status::ok();
  try {
    if (inputs->format == protocol::ExportFormat::kGlb) {
      auto exported = exportCutGlb(model, inputs->error, provenance);
      if (!exported.isOk()) {
        result = exported.status();
      } else {
        const fs::path file = staging / "export.glb";
        std::ofstream out(file, std::ios::binary | std::ios::trunc);
        out.write(exported->glb.bytes.data(), std::streamsize(exported->glb.bytes.size()));
        if (!out.flush()) result = protocol::ioError("cannot write " + file.string());
        files.push_back({inputs->key(), file});
        metrics = {{"triangles", exported->glb.triangles},     {"vertices", exported->glb.vertices},
                   {"bytes", exported->glb.bytes.size()},      {"error", inputs->error},
                   {"cutError", exported->cut_error},          {"decodeSeconds", exported->decode_seconds},
                   {"encodeSeconds", exported->encode_seconds}};
      }
    } else {
      TilesetOptions tiles;
      tiles.provenance = provenance;
      tiles.progress = [&](double f) { fraction = f; };
      tiles.cancelled = [&] { return lost() || stop.load(); };
      const fs::path dir = staging / "tiles";
      auto written = writeTileset(model, dir, tiles);
      if (!written.isOk()) {
        result = written.status();
      } else {
        const std::string prefix = protocol::tilesPrefix(inputs->model, inputs->version);
        for (const auto& entry : fs::directory_iterator(dir)) {
          const std::string name = entry.path().filename().string();
          if (name != "tileset.json") files.push_back({prefix + name, entry.path()});
        }
        std::sort(files.begin(), files.end());
        files.push_back({inputs->key(), dir / "tileset.json"});
        metrics = {{"tiles", written->tiles},
                   {"contents", written->contents},
                   {"bytes", written->bytes},
                   {"georeferenced", written->georeferenced}};
      }
    }
  } catch (const std::exception& e) {
    result = protocol::internalError(std::string("export threw: ") + e.what());
  }
  heartbeat.stop();

  Status outcome = Status::ok();
  if (result.isOk() && !lost() && !stop) {
    std::vector<std::string> put;
    Status stored = Status::ok();
    for (const auto& [key, file] : files) {
      stored = blobs.putFile(key, file);
      if (!stored.isOk()) break;
      put.push_back(key);
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    metrics["seconds"] = seconds;
    metrics["key"] = inputs->key();
    Status completed = stored.isOk()
                           ? catalog.completeJob(job.id, options.worker_id, kStage, stagesJson(1.0, seconds, metrics))
                           : stored;
    if (!completed.isOk()) {
      for (const std::string& key : put) (void)blobs.remove(key);
      outcome = stored.isOk() ? completed
                              : catalog.failJob(job.id, options.worker_id, "export: " + stored.message(),
                                                stored.code() == protocol::StatusCode::kIoError);
    }
  } else if (lost()) {
    // Cancelled, or another worker owns it now: leave the job alone.
  } else if (stop) {
    outcome = catalog.requeueJob(job.id, options.worker_id, "worker stopped before the export finished");
  } else {
    outcome = catalog.failJob(job.id, options.worker_id, "export: " + result.message(),
                              result.code() == protocol::StatusCode::kIoError);
  }
  fs::remove_all(staging, ec);
  if (!outcome.isOk() && outcome.code() != protocol::StatusCode::kFailedPrecondition) return outcome;
  return Status::ok();
}

}  // namespace patina::bake
