// The worker loop: see job_runner.h.
#include "worker/job_runner.h"

#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <exception>
#include <iostream>
#include <mutex>
#include <optional>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "patina/protocol/scene.h"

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
    stages_ = nlohmann::json::array();
    for (const std::string& name : planned) {
      stages_.push_back({{"name", name}, {"fraction", 0.0}, {"seconds", 0.0}});
    }
  }

  void onProgress(std::string_view stage, double fraction) {
    std::lock_guard lock(mutex_);
    if (stage != current_) {
      finishCurrentLocked();
      current_ = std::string(stage);
      started_ = Clock::now();
    }
    nlohmann::json& entry = entryLocked(current_);
    entry["fraction"] = std::clamp(fraction, 0.0, 1.0);
    entry["seconds"] = std::chrono::duration<double>(Clock::now() - started_).count();
  }

  // stage, overall progress in [0, 1], stages JSON.
  std::tuple<std::string, double, std::string> snapshot() {
    std::lock_guard lock(mutex_);
    double sum = 0;
    for (const auto& s : stages_) sum += s.value("fraction", 0.0);
    double overall = stages_.empty() ? 0.0 : sum / static_cast<double>(stages_.size());
    return {current_, std::clamp(overall, 0.0, 0.999), stages_.dump()};
  }

 private:
  void finishCurrentLocked() {
    if (current_.empty()) return;
    entryLocked(current_)["fraction"] = 1.0;
  }
  nlohmann::json& entryLocked(const std::string& name) {
    for (auto& s : stages_) {
      if (s["name"] == name) return s;
    }
    stages_.push_back({{"name", name}, {"fraction", 0.0}, {"seconds", 0.0}});
    return stages_.back();
  }

  std::mutex mutex_;
  nlohmann::json stages_;
  std::string current_;
  Clock::time_point started_ = Clock::now();
};

// The final per-stage record: name, seconds, metrics (DESIGN.md GET /api/jobs/{job}).
std::string reportsJson(const std::vector<StageReport>& reports) {
  nlohmann::json out = nlohmann::json::array();
  for (const StageReport& r : reports) {
    out.push_back({{"name", r.name}, {"seconds", r.seconds}, {"metrics", r.metrics}, {"fraction", 1.0}, {"reused", r.reused}});
  }
  return out.dump();
}

// A file name safe to create inside the staging folder (the client chose it).
std::string safeFileName(const std::string& name) {
  std::string base = fs::path(name).filename().string();
  std::string out;
  for (char c : base) {
    bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
              c == '-' || c == '_';
    out += ok ? c : '_';
  }
  if (out.empty() || out[0] == '.') out = "mesh" + out;
  if (out.size() > 100) out = out.substr(out.size() - 100);
  return out;
}

bool isRetryable(const Status& status) {
  return status.code() == protocol::StatusCode::kIoError;
}

struct PreparedJob {
  BakeInputs inputs;
  fs::path staging;
};

StatusOr<PreparedJob> prepareJob(const catalog::Job& job, const WorkerOptions& options) {
  nlohmann::json inputs = nlohmann::json::parse(job.inputs_json, nullptr, false);
  if (inputs.is_discarded() || !inputs.is_object()) {
    return protocol::invalidArgument("job " + std::to_string(job.id) + ": inputs are not a JSON object");
  }
  const nlohmann::json* mesh = inputs.contains("mesh") ? &inputs["mesh"] : nullptr;
  if (mesh == nullptr || !mesh->is_object() || !(*mesh)["sha256"].is_string()) {
    return protocol::invalidArgument("job " + std::to_string(job.id) + ": no mesh upload");
  }
  std::string sha = (*mesh)["sha256"].get<std::string>();
  if (sha.size() != 64 || sha.find_first_not_of("0123456789abcdef") != std::string::npos) {
    return protocol::invalidArgument("job " + std::to_string(job.id) + ": mesh sha256 is malformed");
  }
  fs::path upload = fs::absolute(options.data_dir / "uploads" / sha);
  std::error_code ec;
  if (!fs::is_regular_file(upload, ec)) {
    return protocol::notFound("job " + std::to_string(job.id) + ": upload " + sha + " is missing");
  }
  PreparedJob prepared;
  auto scene = protocol::sceneFromJson(inputs.value("scene", nlohmann::json::object()));
  if (!scene.isOk()) return scene.status();
  prepared.inputs.scene = std::move(scene).value();
  prepared.staging = options.data_dir / "staging" / ("job" + std::to_string(job.id));
  // A previous attempt of this job (a killed worker) may have left files: start clean.
  fs::remove_all(prepared.staging, ec);
  fs::create_directories(prepared.staging, ec);
  if (ec) return protocol::ioError("cannot create " + prepared.staging.string() + ": " + ec.message());
  // The pipeline names the mesh in its messages: give it the client's file name.
  std::string filename = mesh->value("filename", std::string("mesh"));
  fs::path link = prepared.staging / safeFileName(filename);
  fs::create_symlink(upload, link, ec);
  if (ec) return protocol::ioError("cannot link " + link.string() + ": " + ec.message());
  prepared.inputs.mesh = link;
  prepared.inputs.mesh_sha256 = sha;
  prepared.inputs.out = prepared.staging / "model.sqlite";
  // The model's bake cache (pipeline.h): a re-bake reruns only the stages whose inputs changed.
  prepared.inputs.cache_dir = fs::absolute(options.data_dir / "cache" / ("model" + std::to_string(job.model_id)));
  // Photos and the camera registration, when the model has them, by their uploaded names.
  auto uploaded = [&](const nlohmann::json& sha_json) -> std::optional<fs::path> {
    if (!sha_json.is_string()) return std::nullopt;
    std::string h = sha_json.get<std::string>();
    if (h.size() != 64 || h.find_first_not_of("0123456789abcdef") != std::string::npos) return std::nullopt;
    fs::path file = fs::absolute(options.data_dir / "uploads" / h);
    std::error_code exists_ec;
    if (!fs::is_regular_file(file, exists_ec)) return std::nullopt;
    return file;
  };
  if (inputs.contains("photos") && inputs["photos"].is_object() && !inputs["photos"].empty()) {
    fs::path photos = prepared.staging / "photos";
    fs::create_directories(photos, ec);
    for (const auto& [name, sha_json] : inputs["photos"].items()) {
      auto file = uploaded(sha_json);
      if (!file) return protocol::notFound("job " + std::to_string(job.id) + ": photo " + name + " is missing");
      fs::create_symlink(*file, photos / safeFileName(name), ec);
      if (ec) return protocol::ioError("cannot link photo " + name + ": " + ec.message());
      prepared.inputs.photo_sha256[safeFileName(name)] = sha_json.get<std::string>();
    }
    prepared.inputs.photos_dir = photos;
  }
  if (inputs.contains("cameras") && inputs["cameras"].is_object()) {
    auto file = uploaded(inputs["cameras"]["sha256"]);
    if (!file) return protocol::notFound("job " + std::to_string(job.id) + ": cameras upload is missing");
    fs::path cameras = prepared.staging / safeFileName(inputs["cameras"].value("filename", std::string("cameras")));
    fs::create_symlink(*file, cameras, ec);
    if (ec) return protocol::ioError("cannot link cameras: " + ec.message());
    prepared.inputs.cameras = cameras;
    prepared.inputs.cameras_sha256 = inputs["cameras"]["sha256"].get<std::string>();
  }
  return prepared;
}

}  // namespace

std::string defaultWorkerId() {
  char host[256] = {0};
  if (::gethostname(host, sizeof(host) - 1) != 0) host[0] = 0;
  return std::string(host) + ":" + std::to_string(::getpid());
}

StatusOr<bool> runNextJob(catalog::Catalog& catalog, const WorkerOptions& options,
                          const BakeBackend& backend, const std::atomic<bool>& stop) {
  PATINA_ASSIGN_OR_RETURN(std::optional<catalog::Job> claimed, catalog.claimJob(options.worker_id, options.lease_ms));
  if (!claimed) return false;
  const catalog::Job job = *claimed;
  // Leftovers of dead workers (their staging folders, files no version names).
  auto swept = catalog.sweepOrphanFiles(options.data_dir);
  if (!swept.isOk()) std::cerr << "patina-bake: sweep: " << swept.status().message() << "\n";

  auto prepared = prepareJob(job, options);
  if (!prepared.isOk()) {
    PATINA_RETURN_IF_ERROR(catalog.failJob(job.id, options.worker_id, prepared.status().message(),
                                           isRetryable(prepared.status())));
    return true;
  }
  std::vector<std::string> planned = backend.plan ? backend.plan(prepared->inputs.scene) : std::vector<std::string>{};
  JobProgress progress(planned);
  std::atomic<bool> lost{false};       // cancelled via the API, or the lease went elsewhere
  std::mutex wake_mutex;
  std::condition_variable wake;
  bool finished = false;

  std::thread heartbeat([&] {
    std::unique_lock lock(wake_mutex);
    while (!finished) {
      wake.wait_for(lock, std::chrono::milliseconds(options.heartbeat_ms), [&] { return finished; });
      if (finished) break;
      auto [stage, overall, stages] = progress.snapshot();
      Status beat = catalog.heartbeat(job.id, options.worker_id, options.lease_ms, stage, overall, stages);
      if (beat.code() == protocol::StatusCode::kFailedPrecondition || beat.code() == protocol::StatusCode::kNotFound) {
        lost = true;
      }
    }
  });

  BakeObserver observer;
  observer.on_progress = [&](std::string_view stage, double fraction) { progress.onProgress(stage, fraction); };
  observer.cancelled = [&] { return lost.load() || stop.load(); };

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
  {
    std::lock_guard lock(wake_mutex);
    finished = true;
  }
  wake.notify_all();
  heartbeat.join();

  Status outcome = Status::ok();
  std::error_code ec;
  if (result.isOk() && !lost && !stop) {
    auto published = catalog.publishVersion(job.id, options.worker_id, options.data_dir, prepared->inputs.out,
                                            reportsJson(result.value()));
    if (!published.isOk()) outcome = published.status();
  } else if (lost) {
    // Cancelled, or another worker owns it now: leave the job alone.
  } else if (stop) {
    outcome = catalog.failJob(job.id, options.worker_id, "worker stopped before the bake finished", true);
  } else {
    outcome = catalog.failJob(job.id, options.worker_id, result.status().message(), isRetryable(result.status()));
  }
  fs::remove_all(prepared->staging, ec);
  if (!outcome.isOk() && outcome.code() != protocol::StatusCode::kFailedPrecondition) return outcome;
  return true;
}

int runWorkerLoop(const WorkerOptions& options, const BakeBackend& backend, const std::atomic<bool>& stop) {
  auto opened = catalog::Catalog::open(options.data_dir / "patina.sqlite");
  if (!opened.isOk()) return reportFailure(opened.status());
  catalog::Catalog& catalog = *opened.value();
  while (!stop) {
    auto ran = runNextJob(catalog, options, backend, stop);
    if (!ran.isOk()) return reportFailure(ran.status());
    if (*ran) continue;
    if (options.exit_when_idle) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(options.poll_ms));
  }
  return kExitOk;
}

}  // namespace patina::bake
