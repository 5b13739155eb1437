// Exports of a published version (issue 16; DESIGN.md "Inspection tools"; protocol/model_export.h):
// GET /api/models/{id}/export.glb?error=E[&version=V] is the GLB of the cut at geometric error E,
// GET /api/models/{id}/versions/{v}/tiles/{name} the version's 3D Tiles 1.1 tileset (tileset.json
// and its n<node>.glb contents). The server never decodes or encodes geometry: the first request
// for a file queues an export job (a worker writes it into the blob store under
// exports/<model>/<version>/) and answers 202 with the job; later requests answer 202 while the
// job runs, then serve the file, immutable. A failed export answers its job's error.
#include <cmath>
#include <memory>
#include <mutex>

#include "patina/blobstore/blob_store.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/model_index.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

constexpr std::string_view kGlbType = "model/gltf-binary";

// Finding the job of an export and queueing one are one step per server process, so two
// requests for a file nobody asked for before queue one job.
std::mutex& exportQueueMutex() {
  static std::mutex mutex;
  return mutex;
}

// The blob `key` through the server's blob store (sent with sendfile when the store is local
// files); nullopt when there is no such blob.
std::optional<Response> serveExportFile(RequestContext& ctx, bool is_public, const std::string& key,
                                        std::string_view content_type, const std::string& download_name = {}) {
  auto info = ctx.server.blobs->stat(key);
  if (!info.isOk()) return std::nullopt;
  auto reader = ctx.server.blobs->open(key);
  if (!reader.isOk()) return std::nullopt;
  std::shared_ptr<const blobstore::BlobReader> blob = std::move(reader).value();
  // An export's files are written once per (version, key): the key, size and commit time name them.
  const std::string etag =
      "\"" + key + "-" + std::to_string(blob->size()) + "-" + std::to_string(info->modified_ms) + "\"";
  Response res{http::status::ok, 11};
  if (blob->localDescriptor() >= 0) {
    const FileBody body{blob, blob->localDescriptor(), 0, blob->size()};
    res = immutableBody(ctx, etag, immutableCacheControl(is_public), blob->size(), nullptr, &body, content_type);
  } else {
    auto bytes = blob->read(0, blob->size());
    if (!bytes.isOk()) return jsonError(bytes.status());
    res = immutableBody(ctx, etag, immutableCacheControl(is_public), bytes->size(), &*bytes, nullptr, content_type);
  }
  if (!download_name.empty())
    res.set(http::field::content_disposition, "attachment; filename=\"" + download_name + "\"");
  return res;
}

// Serves the export `inputs` names, or queues it / reports its job.
Response serveOrQueue(RequestContext& ctx, bool is_public, const protocol::ExportJobInputs& inputs,
                      std::string_view content_type, const std::string& download_name = {}) {
  const std::string key = inputs.key();
  if (auto served = serveExportFile(ctx, is_public, key, content_type, download_name)) return std::move(*served);
  std::lock_guard lock(exportQueueMutex());
  if (auto served = serveExportFile(ctx, is_public, key, content_type, download_name)) return std::move(*served);
  PATINA_TRY_HTTP(std::vector<catalog::Job> jobs, ctx.server.catalog->listJobs(inputs.model));
  const std::string wanted = inputs.toJson().dump();
  std::optional<catalog::Job> last;
  for (const catalog::Job& job : jobs) {
    if (!protocol::ExportJobInputs::isExportJob(job.inputs_json)) continue;
    auto parsed = protocol::ExportJobInputs::parse(job.inputs_json);
    if (parsed.isOk() && parsed->toJson().dump() == wanted) last = job;
  }
  auto pending = [&](const catalog::Job& job) {
    Response res = jsonResponse(http::status::accepted, {{"job", job.id},
                                                         {"state", catalog::jobStateName(job.state)},
                                                         {"progress", job.progress},
                                                         {"export", exportFormatName(inputs.format)}});
    res.set(http::field::retry_after, "2");
    return res;
  };
  if (last && (last->state == catalog::JobState::kQueued || last->state == catalog::JobState::kRunning))
    return pending(*last);
  if (last && last->state == catalog::JobState::kFailed) {
    return jsonError(protocol::internalError("export job " + std::to_string(last->id) + " failed: " + last->error));
  }
  // None yet, cancelled, or done but its files are gone (swept with the version): queue one.
  PATINA_TRY_HTTP(catalog::Job job, ctx.server.catalog->enqueueJob(inputs.model, wanted));
  return pending(job);
}

// The published version a request names by ?version=, else the model's current one.
StatusOr<catalog::Version> requestedVersion(RequestContext& ctx, const catalog::Model& model) {
  if (auto it = ctx.query.find("version"); it != ctx.query.end()) {
    auto number = parseId(it->second);
    if (!number || *number > 1000000)
      return protocol::invalidArgument("version: must be a version number, got '" + it->second + "'");
    auto version = ctx.server.catalog->versionByNumber(model.id, int(*number));
    if (!version.isOk())
      return protocol::notFound("model " + std::to_string(model.id) + " has no version " + it->second);
    return version;
  }
  if (!model.current_version)
    return protocol::failedPrecondition("model " + std::to_string(model.id) +
                                        " has no published version to export (bake it first)");
  return ctx.server.catalog->version(*model.current_version);
}

Response getExportGlb(RequestContext& ctx) {
  PATINA_TRY_HTTP(catalog::Model model, modelParam(ctx));
  if (auto refusal = requireViewable(ctx, model)) return std::move(*refusal);
  double error = 0;
  if (auto it = ctx.query.find("error"); it != ctx.query.end()) {
    std::size_t used = 0;
    bool ok = !it->second.empty();
    try {
      error = ok ? std::stod(it->second, &used) : 0;
    } catch (const std::exception&) {
      ok = false;
    }
    if (!ok || used != it->second.size() || !std::isfinite(error) || error < 0)
      return jsonError(
          protocol::invalidArgument("error: must be a number >= 0 (model units), got '" + it->second + "'"));
  }
  PATINA_TRY_HTTP(catalog::Version version, requestedVersion(ctx, model));
  PATINA_TRY_HTTP(auto open,
                  ctx.server.versions->get(*ctx.server.catalog, ctx.server.options.data_dir, model.id, version.number));
  PATINA_TRY_HTTP(protocol::ModelIndex index, protocol::ModelIndex::parse(open->file->indexJson()));
  protocol::ExportJobInputs inputs;
  inputs.format = protocol::ExportFormat::kGlb;
  inputs.error = protocol::canonicalCutError(index, error);
  inputs.model = model.id;
  inputs.version = version.number;
  inputs.file = version.path;
  return serveOrQueue(ctx, model.is_public, inputs, kGlbType,
                      "model-" + std::to_string(model.id) + "-v" + std::to_string(version.number) + "-e" +
                          protocol::shortestDecimal(inputs.error) + ".glb");
}

// n<digits>.glb
bool isTileContentName(const std::string& name) {
  if (name.size() < 6 || name[0] != 'n' || !name.ends_with(".glb")) return false;
  const std::string digits = name.substr(1, name.size() - 5);
  return parseId(digits).has_value() || digits == "0";
}

Response getTile(RequestContext& ctx) {
  PATINA_TRY_HTTP(catalog::Model model, modelParam(ctx));
  if (auto refusal = requireViewable(ctx, model)) return std::move(*refusal);
  auto number = parseId(ctx.params.at(1));
  if (!number || *number > 1000000)
    return jsonError(protocol::notFound("version '" + ctx.params.at(1) + "' not found"));
  auto version = ctx.server.catalog->versionByNumber(model.id, int(*number));
  if (!version.isOk())
    return jsonError(protocol::notFound("model " + std::to_string(model.id) + " has no version " + ctx.params.at(1)));
  protocol::ExportJobInputs inputs;
  inputs.format = protocol::ExportFormat::kTiles;
  inputs.model = model.id;
  inputs.version = version->number;
  inputs.file = version->path;
  const std::string& name = ctx.params.at(2);
  if (name == "tileset.json") return serveOrQueue(ctx, model.is_public, inputs, "application/json");
  if (!isTileContentName(name))
    return jsonError(protocol::notFound("tiles: no file '" + name + "' (tileset.json or n<node>.glb)"));
  const std::string prefix = protocol::tilesPrefix(model.id, version->number);
  // A tile is served once its tileset is (the worker puts tileset.json last).
  if (!ctx.server.blobs->stat(inputs.key()).isOk())
    return jsonError(protocol::notFound("tiles: version " + std::to_string(version->number) +
                                        " has no tileset yet (GET .../tiles/tileset.json exports it)"));
  if (auto served = serveExportFile(ctx, model.is_public, prefix + name, kGlbType)) return std::move(*served);
  return jsonError(
      protocol::notFound("tiles: version " + std::to_string(version->number) + " has no tile '" + name + "'"));
}

}  // namespace

void registerExportRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/export.glb", getExportGlb));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/tiles/{name}", getTile));
}

}  // namespace patina::server
