// Export jobs in the worker loop: see export_job_runner.h.
#include "worker/export_job_runner.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "export/glb_export.h"
#include "export/tileset_writer.h"
#include "patina/protocol/model_export.h"
#include "worker/job_heartbeat.h"

namespace patina::bake {

using protocol::Status;
namespace fs = std::filesystem;
using nlohmann::json;

Status runExportJob(catalog::Catalog& catalog, blobstore::BlobStore& blobs, const WorkerOptions& options,
                    const catalog::Job& job, const std::atomic<bool>& stop) {
  const std::string what = "job " + std::to_string(job.id) + ": ";
  auto inputs = protocol::ExportJobInputs::parse(job.inputs_json);
  if (!inputs.isOk()) return catalog.failJob(job.id, options.worker_id, what + inputs.status().message(), false);
  SingleStageJob run(catalog, options, job, "export", stop);
  if (auto ended = run.start()) return *ended;
  const fs::path& staging = run.staging();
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
      tiles.progress = [&](double f) { run.progress(f); };
      tiles.cancelled = [&] { return run.cancelled(); };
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
  // A failed export's message says so ("export: ...").
  if (!result.isOk()) result = Status(result.code(), "export: " + result.message());
  return run.finish(result, [&] {
    return run.putThenComplete(blobs, files, [&] {
      const double seconds = run.seconds();
      metrics["seconds"] = seconds;
      metrics["key"] = inputs->key();
      return catalog.completeJob(job.id, options.worker_id, "export", run.stagesJson(1.0, seconds, metrics));
    });
  });
}

}  // namespace patina::bake
