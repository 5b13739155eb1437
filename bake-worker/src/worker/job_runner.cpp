// The worker loop: see job_runner.h.
#include "worker/job_runner.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "failpoint.h"
#include "patina/blobstore/blob_store.h"
#include "patina/protocol/job_inputs.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/model_file_format.h"
#include "patina/protocol/print_request.h"
#include "patina/protocol/scene.h"
#include "patina/protocol/stage_report.h"
#include "print/thumbnail.h"
#include "worker/export_job_runner.h"
#include "worker/job_heartbeat.h"
#include "worker/print_job_runner.h"

namespace patina::bake {

using protocol::Status;
using protocol::StatusOr;
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

// Progress shared between the bake thread (observer) and the heartbeat thread.
class JobProgress {
 public:
  explicit JobProgress(const std::vector<std::string>& planned) {
    for (const std::string& name : planned) stages_.push_back({name, 0.0, 0.0, std::nullopt, std::nullopt});
  }

  void onProgress(std::string_view stage, double fraction) {
    std::lock_guard lock(mutex_);
    if (stage != current_) {
      finishCurrentLocked();
      current_ = std::string(stage);
      started_ = Clock::now();
    }
    protocol::StageRecord& entry = entryLocked(current_);
    entry.fraction = std::clamp(fraction, 0.0, 1.0);
    entry.seconds = std::chrono::duration<double>(Clock::now() - started_).count();
  }

  // stage, overall progress in [0, 1], stages JSON (protocol/stage_report.h).
  std::tuple<std::string, double, std::string> snapshot() {
    std::lock_guard lock(mutex_);
    double sum = 0;
    for (const auto& s : stages_) sum += s.fraction;
    double overall = stages_.empty() ? 0.0 : sum / static_cast<double>(stages_.size());
    return {current_, std::clamp(overall, 0.0, 0.999), protocol::stageRecordsToJson(stages_).dump()};
  }

 private:
  void finishCurrentLocked() {
    if (current_.empty()) return;
    entryLocked(current_).fraction = 1.0;
  }
  protocol::StageRecord& entryLocked(const std::string& name) {
    for (auto& s : stages_) {
      if (s.name == name) return s;
    }
    stages_.push_back({name, 0.0, 0.0, std::nullopt, std::nullopt});
    return stages_.back();
  }

  std::mutex mutex_;
  std::vector<protocol::StageRecord> stages_;
  std::string current_;
  Clock::time_point started_ = Clock::now();
};

// The final per-stage record: name, seconds, metrics (DESIGN.md GET /api/jobs/{job}).
std::string reportsJson(const std::vector<StageReport>& reports) {
  std::vector<protocol::StageRecord> records;
  records.reserve(reports.size());
  for (const StageReport& r : reports) records.push_back({r.name, 1.0, r.seconds, r.metrics, r.reused});
  return protocol::stageRecordsToJson(records).dump();
}

// A file name safe to create inside the staging folder (the client chose it).
std::string safeFileName(const std::string& name) {
  std::string base = fs::path(name).filename().string();
  std::string out;
  for (char c : base) {
    bool ok =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '_';
    out += ok ? c : '_';
  }
  if (out.empty() || out[0] == '.') out = "mesh" + out;
  if (out.size() > 100) out = out.substr(out.size() - 100);
  return out;
}

bool isRetryable(const Status& status) { return status.code() == protocol::StatusCode::kIoError; }

// Publishing through the blob store (docs/blob_store.md "Publishing a version"): the version's
// two files under models/<model>/<n>/ with commitIfAbsent (owning the keys is owning the
// number), then the catalog transaction that names them, which changes rows only. A number whose
// keys exist moves on to the next; any failure removes what was written.
StatusOr<catalog::Version> publishThroughBlobStore(catalog::Catalog& catalog, blobstore::BlobStore& blobs,
                                                   const WorkerOptions& options, const catalog::Job& job,
                                                   const fs::path& folder, const std::string& stages) {
  constexpr int kNumbersTried = 16;
  PATINA_ASSIGN_OR_RETURN(std::vector<catalog::Version> versions, catalog.listVersions(job.model_id));
  int next = 1;
  for (const catalog::Version& v : versions) next = std::max(next, v.number + 1);
  for (int tried = 0; tried < kNumbersTried; ++tried, ++next) {
    const std::string key = "models/" + std::to_string(job.model_id) + "/" + std::to_string(next);
    const std::string pack_key = key + "/" + protocol::kModelPackChunksFile;
    const std::string index_key = key + "/" + protocol::kModelPackIndexFile;
    const std::string thumbnail_key = key + "/" + protocol::kModelPackThumbnailFile;
    // The pack first: a folder whose index is there is complete.
    Status pack = blobs.putFile(pack_key, folder / protocol::kModelPackChunksFile, true);
    if (pack.code() == protocol::StatusCode::kFailedPrecondition) continue;
    PATINA_RETURN_IF_ERROR(pack);
    // The thumbnail, when it was rendered, before the index (the keys are this publisher's).
    std::error_code thumbnail_there;
    if (fs::is_regular_file(folder / protocol::kModelPackThumbnailFile, thumbnail_there)) {
      Status thumbnail = blobs.putFile(thumbnail_key, folder / protocol::kModelPackThumbnailFile);
      if (!thumbnail.isOk()) {
        (void)blobs.remove(pack_key);
        return thumbnail;
      }
    }
    Status index = blobs.putFile(index_key, folder / protocol::kModelPackIndexFile, true);
    if (!index.isOk()) {
      (void)blobs.remove(thumbnail_key);
      (void)blobs.remove(pack_key);
      if (index.code() == protocol::StatusCode::kFailedPrecondition) continue;
      return index;
    }
    // The staged copy is not needed any more: gone before the job is seen done.
    std::error_code removed;
    fs::remove_all(folder, removed);
    failpoint("publish.afterBlobs");
    auto published =
        catalog.publishVersion(job.id, options.worker_id, options.data_dir, options.data_dir / key, stages);
    if (published.isOk()) {
      failpoint("publish.afterCommit");
      return published;
    }
    (void)blobs.remove(index_key);
    (void)blobs.remove(thumbnail_key);
    (void)blobs.remove(pack_key);
    // Another publisher's version took the number between our read and our commit. The staged
    // copy is gone, so the job is retried (an ioError is retryable; the bake cache makes it cheap).
    if (published.status().message().starts_with("catalog: version ")) {
      return protocol::ioError(published.status().message() + " (another publisher took it; the job is retried)");
    }
    return published.status();
  }
  return protocol::resourceExhausted("no free version number for model " + std::to_string(job.model_id) + " after " +
                                     std::to_string(kNumbersTried) + " tries");
}

// What a failed job tells the user, without this machine's paths (issue 17: a bake failed naming
// ".../staging/job7/cameras.txt", a path the user never saw). A file the job staged is named as
// the job's folder holds it, which is how it was uploaded ("photos/IMG_1.jpg", "cameras.json");
// any other path under DATA relative to DATA. Both spellings of each folder, as given and
// absolute, are replaced; the operator sees the full message on stderr.
std::string withoutLocalPaths(const std::string& message, const catalog::Job& job, const WorkerOptions& options) {
  std::string out = message;
  auto drop = [&out](const fs::path& folder) {
    if (folder.empty()) return;
    for (const fs::path& spelling : {folder, fs::absolute(folder)}) {
      const std::string prefix = (spelling / "").string();
      if (prefix == "/") continue;
      for (std::size_t at = out.find(prefix); at != std::string::npos; at = out.find(prefix, at)) {
        out.erase(at, prefix.size());
      }
    }
  };
  drop(stagingDir(job, options));
  drop(options.scratch_dir);
  drop(options.data_dir);
  if (out != message) std::cerr << "patina-bake: job " << job.id << ": " << message << "\n";
  return out;
}

struct PreparedJob {
  BakeInputs inputs;
  fs::path staging;
};

// The upload uploads/<sha256> as the file `link` in the scratch folder: a symbolic link to the
// blob when the store is local files, else its bytes copied. false when there is no such upload.
StatusOr<bool> stageUpload(blobstore::BlobStore& blobs, const std::string& sha256, const fs::path& link) {
  const std::string key = "uploads/" + sha256;
  if (!blobstore::checkKey(key).isOk()) return false;
  std::error_code ec;
  if (auto local = blobs.localPath(key)) {
    if (!fs::is_regular_file(*local, ec)) return false;
    fs::create_symlink(fs::absolute(*local), link, ec);
    if (ec) return protocol::ioError("cannot link " + link.string() + ": " + ec.message());
    return true;
  }
  auto blob = blobs.open(key);
  if (blob.status().code() == protocol::StatusCode::kNotFound) return false;
  if (!blob.isOk()) return blob.status();
  std::ofstream out(link, std::ios::binary);
  constexpr std::uint64_t kBlock = 1u << 20;
  for (std::uint64_t at = 0; out && at < (*blob)->size(); at += kBlock) {
    PATINA_ASSIGN_OR_RETURN(std::string bytes, (*blob)->read(at, std::min(kBlock, (*blob)->size() - at)));
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  if (!out.flush()) return protocol::ioError("cannot write " + link.string());
  return true;
}

StatusOr<PreparedJob> prepareJob(const catalog::Job& job, const WorkerOptions& options, blobstore::BlobStore& blobs) {
  const std::string what = "job " + std::to_string(job.id) + ": ";
  auto parsed = protocol::JobInputs::parse(job.inputs_json);
  if (!parsed.isOk()) return protocol::Status(parsed.status().code(), what + parsed.status().message());
  const protocol::JobInputs& inputs = *parsed;
  if (!inputs.mesh) return protocol::invalidArgument(what + "no mesh upload");
  const std::string& sha = inputs.mesh->sha256;
  std::error_code ec;
  PreparedJob prepared;
  if (inputs.scene) {
    prepared.inputs.scene = *inputs.scene;
  } else {
    auto scene = protocol::sceneFromJson(nlohmann::json::object());
    if (!scene.isOk()) return scene.status();
    prepared.inputs.scene = std::move(scene).value();
  }
  prepared.staging = stagingDir(job, options);
  // A previous attempt of this job (a killed worker) may have left files: start clean.
  fs::remove_all(prepared.staging, ec);
  fs::create_directories(prepared.staging, ec);
  if (ec) return protocol::ioError("cannot create " + prepared.staging.string() + ": " + ec.message());
  // The pipeline names the mesh in its messages: give it the client's file name.
  // A scan uploaded file by file (scanFiles: its textures and material libraries) is staged in
  // its own folder, the mesh beside its files, where ingest resolves the names it gives.
  fs::path mesh_dir = prepared.staging;
  const std::string mesh_name = safeFileName(inputs.mesh->filename.value_or("mesh"));
  if (!inputs.scan_files.empty()) {
    // Each file gets its own name in the folder: one under the mesh's (or two staged as one)
    // would silently stand for the other.
    std::map<std::string, std::string> staged_as;
    for (const auto& [name, file_sha] : inputs.scan_files) {
      const std::string safe = safeFileName(name);
      if (safe == mesh_name) {
        std::string message = what;
        message.append("scan file ")
            .append(name)
            .append(" has the mesh's file name (the mesh is uploaded as the mesh, not as one of its scan files)");
        return protocol::invalidArgument(message);
      }
      auto [it, added] = staged_as.emplace(safe, name);
      if (!added) {
        std::string message = what;
        message.append("scan files ").append(it->second).append(" and ").append(name);
        message.append(" are both staged as ").append(safe);
        return protocol::invalidArgument(message);
      }
    }
    mesh_dir = prepared.staging / "scan";
    fs::create_directories(mesh_dir, ec);
    if (ec) return protocol::ioError("cannot create " + mesh_dir.string() + ": " + ec.message());
    for (const auto& [name, file_sha] : inputs.scan_files) {
      PATINA_ASSIGN_OR_RETURN(bool found, stageUpload(blobs, file_sha, mesh_dir / safeFileName(name)));
      if (!found) {
        std::string message = what;
        message.append("scan file ").append(name).append(" is missing");
        return protocol::notFound(message);
      }
    }
  }
  fs::path link = mesh_dir / mesh_name;
  PATINA_ASSIGN_OR_RETURN(bool mesh_found, stageUpload(blobs, sha, link));
  if (!mesh_found) return protocol::notFound(what + "upload " + sha + " is missing");
  prepared.inputs.mesh = link;
  prepared.inputs.mesh_sha256 = sha;
  // A patina-model/2 folder (index.json + chunks.pack): what a static server can serve. '~' is
  // never in a safeFileName(), so no uploaded name collides with it.
  prepared.inputs.out = prepared.staging / "~model";
  // The model's bake cache (pipeline.h): a re-bake reruns only the stages whose inputs changed.
  prepared.inputs.cache_store = &blobs;
  prepared.inputs.cache_prefix = "cache/model" + std::to_string(job.model_id) + "/";
  // Photos and the camera registration, when the model has them, by their uploaded names.
  if (!inputs.photos.empty()) {
    fs::path photos = prepared.staging / "photos";
    fs::create_directories(photos, ec);
    for (const auto& [name, photo_sha] : inputs.photos) {
      PATINA_ASSIGN_OR_RETURN(bool found, stageUpload(blobs, photo_sha, photos / safeFileName(name)));
      if (!found) {
        std::string message = what;
        message.append("photo ").append(name).append(" is missing");
        return protocol::notFound(message);
      }
      prepared.inputs.photo_sha256[safeFileName(name)] = photo_sha;
    }
    prepared.inputs.photos_dir = photos;
  }
  if (inputs.cameras) {
    fs::path cameras = prepared.staging / safeFileName(inputs.cameras->filename.value_or("cameras"));
    PATINA_ASSIGN_OR_RETURN(bool found, stageUpload(blobs, inputs.cameras->sha256, cameras));
    if (!found) return protocol::notFound(what + "cameras upload is missing");
    prepared.inputs.cameras = cameras;
    prepared.inputs.cameras_sha256 = inputs.cameras->sha256;
  }
  // The named input files the planned stages read (kStageTable `input_files`, e.g. a deviation
  // map's reference version), each as the job's inputs name it (JobInputs::files(), resolved by
  // the server from the scene). One the inputs lack is left out: the stage that reads it fails
  // naming it.
  const std::map<std::string, std::string> files = inputs.files();
  for (const std::string& name : plannedInputFiles(prepared.inputs.scene)) {
    const auto file = files.find(name);
    if (file != files.end()) prepared.inputs.files[name] = fs::absolute(options.data_dir / file->second);
  }
  // Captured sky probes (issue 18 item 6), only when the scene lights with them (else they would
  // join encodeSky's cache key for nothing): the folder encodeSky reads, its probes.json naming
  // each file's local time (stages/encode_sky.cpp). None uploaded: encodeSky fails saying so.
  const bool uses_probes = prepared.inputs.scene.sky && prepared.inputs.scene.sky->probes == "upload";
  if (uses_probes && !inputs.probes.empty()) {
    const fs::path probes = prepared.staging / "probes";
    fs::create_directories(probes, ec);
    if (ec) return protocol::ioError("cannot create " + probes.string() + ": " + ec.message());
    protocol::SkyProbeManifest manifest;
    for (const auto& [name, probe] : inputs.probes) {
      PATINA_ASSIGN_OR_RETURN(bool found, stageUpload(blobs, probe.sha256, probes / safeFileName(name)));
      if (!found) {
        std::string message = what;
        message.append("sky probe ").append(name).append(" is missing");
        return protocol::notFound(message);
      }
      manifest.probes.push_back({safeFileName(name), probe.time, 0});
    }
    std::ofstream out(probes / "probes.json", std::ios::binary);
    out << manifest.toJson().dump();
    if (!out.flush()) return protocol::ioError("cannot write " + (probes / "probes.json").string());
    prepared.inputs.files["probes"] = probes;
  }
  return prepared;
}

}  // namespace

std::filesystem::path scratchRoot(const WorkerOptions& options) {
  return options.scratch_dir.empty() ? options.data_dir / "staging" : options.scratch_dir;
}

std::filesystem::path stagingDir(const catalog::Job& job, const WorkerOptions& options) {
  return scratchRoot(options) / ("job" + std::to_string(job.id));
}

std::string defaultWorkerId() {
  char host[256] = {0};
  if (::gethostname(host, sizeof(host) - 1) != 0) host[0] = 0;
  return std::string(host) + ":" + std::to_string(::getpid());
}

StatusOr<bool> runNextJob(catalog::Catalog& catalog, const WorkerOptions& options, const BakeBackend& backend,
                          const std::atomic<bool>& stop) {
  PATINA_ASSIGN_OR_RETURN(std::optional<catalog::Job> claimed, catalog.claimJob(options.worker_id, options.lease_ms));
  if (!claimed) return false;
  const catalog::Job job = *claimed;
  // Every file the job reads or keeps goes through the blob store; only its scratch is local.
  blobstore::LocalBlobStore blobs(options.data_dir, {.quota_bytes = options.blob_quota_bytes});
  // Leftovers of dead workers and servers (their scratch, blobs no row names).
  auto swept = catalog.sweepOrphanFiles(blobs, scratchRoot(options), options.orphan_grace_ms);
  if (!swept.isOk()) std::cerr << "patina-bake: sweep: " << swept.status().message() << "\n";
  // A technical print (worker/print_job_runner.h) rather than a bake.
  if (protocol::PrintJobInputs::isPrintJob(job.inputs_json)) {
    PATINA_RETURN_IF_ERROR(runPrintJob(catalog, blobs, options, job, stop));
    return true;
  }

  // An export of a published version (worker/export_job_runner.h).
  if (protocol::ExportJobInputs::isExportJob(job.inputs_json)) {
    PATINA_RETURN_IF_ERROR(runExportJob(catalog, blobs, options, job, stop));
    return true;
  }

  auto prepared = prepareJob(job, options, blobs);
  if (!prepared.isOk()) {
    // A photo or the cameras may be found missing after the mesh was linked in.
    std::error_code ec;
    fs::remove_all(stagingDir(job, options), ec);
    PATINA_RETURN_IF_ERROR(catalog.failJob(job.id, options.worker_id,
                                           withoutLocalPaths(prepared.status().message(), job, options),
                                           isRetryable(prepared.status())));
    return true;
  }
  std::vector<std::string> planned = backend.plan ? backend.plan(prepared->inputs.scene) : std::vector<std::string>{};
  JobProgress progress(planned);
  JobHeartbeat heartbeat(catalog, job.id, options.worker_id, options.lease_ms, options.heartbeat_ms, [&] {
    auto [stage, overall, stages] = progress.snapshot();
    return JobBeat{stage, overall, stages};
  });
  // Cancelled via the API, or the lease went elsewhere.
  auto lost = [&] { return heartbeat.lost(); };

  BakeObserver observer;
  observer.on_progress = [&](std::string_view stage, double fraction) { progress.onProgress(stage, fraction); };
  observer.cancelled = [&] { return lost() || stop.load(); };

  // The one place where a bake's failure, thrown or returned, becomes a job state.
  StatusOr<std::vector<StageReport>> result = protocol::internalError("bake did not run");
  try {
    result = backend.bake(prepared->inputs, observer);
  } catch (const StageError& e) {
    result = e.status();
  } catch (const std::exception& e) {
    result = protocol::internalError(std::string("bake threw: ") + e.what());
  } catch (...) {
    result = protocol::internalError("bake threw a non-standard exception");
  }
  heartbeat.stop();

  // A failure's message without this machine's paths.
  const Status ended = result.isOk()
                           ? Status::ok()
                           : Status(result.status().code(), withoutLocalPaths(result.status().message(), job, options));
  std::error_code ec;
  const Status outcome = endJob(catalog, job, options.worker_id, "bake", ended, lost(), stop.load(), [&] {
    // The version's thumbnail (print/thumbnail.h), published with it. A model the renderer cannot
    // frame is published without one (the API answers 404 for it), with the reason logged.
    if (fs::is_regular_file(prepared->inputs.out / protocol::kModelPackIndexFile, ec)) {
      auto thumbnail = renderThumbnail(prepared->inputs.out, prepared->inputs.out / protocol::kModelPackThumbnailFile);
      if (!thumbnail.isOk()) {
        std::cerr << "patina-bake: job " << job.id << ": no thumbnail: " << thumbnail.status().message() << "\n";
      }
    }
    auto published =
        publishThroughBlobStore(catalog, blobs, options, job, prepared->inputs.out, reportsJson(result.value()));
    if (published.isOk() || published.status().code() == protocol::StatusCode::kFailedPrecondition) {
      return published.status();  // failedPrecondition: the lease went elsewhere, that worker owns the job now
    }
    // Disk full, a quota, a write error: the job fails with the reason; nothing was published.
    return catalog.failJob(job.id, options.worker_id,
                           withoutLocalPaths("publish: " + published.status().message(), job, options),
                           isRetryable(published.status()));
  });
  fs::remove_all(prepared->staging, ec);
  PATINA_RETURN_IF_ERROR(outcome);
  return true;
}

int runWorkerLoop(const WorkerOptions& options, const BakeBackend& backend, const std::atomic<bool>& stop) {
  auto opened = catalog::openCatalog(options.catalog_url.empty() ? catalog::defaultCatalogUrl(options.data_dir)
                                                                 : options.catalog_url);
  if (!opened.isOk()) return reportFailure(opened.status());
  catalog::Catalog& catalog = *opened.value();
  // A network catalog's I/O failures are passing (its server restarts, the network drops): the
  // catalog reconnects on a later call, so the loop waits and goes on. A local file's are not.
  const bool transient_io = catalog.describe().starts_with("postgresql://");
  const std::int64_t first_backoff_ms = std::max<std::int64_t>(options.poll_ms, 100);
  std::int64_t backoff_ms = first_backoff_ms;
  while (!stop) {
    auto ran = runNextJob(catalog, options, backend, stop);
    if (!ran.isOk() && transient_io && ran.status().code() == protocol::StatusCode::kIoError) {
      std::cerr << "patina-bake: " << ran.status().message() << " (retrying in " << backoff_ms << " ms)\n";
      std::this_thread::sleep_for(std::chrono::milliseconds(backoff_ms));
      backoff_ms = std::min<std::int64_t>(backoff_ms * 2, 5000);
      continue;
    }
    if (!ran.isOk()) return reportFailure(ran.status());
    backoff_ms = first_backoff_ms;
    if (*ran) continue;
    if (options.exit_when_idle) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(options.poll_ms));
  }
  return kExitOk;
}

}  // namespace patina::bake
