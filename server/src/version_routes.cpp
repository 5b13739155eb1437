// Version history (DESIGN.md "Inspection tools"): GET /api/models/{id}/versions lists a model's
// published versions, POST /api/models/{id}/versions/{version}/current makes one current (roll
// back or forward). A version's files never change, so rolling back only moves the model's
// current version: its index and chunk URLs (immutable, strong ETags) stay valid in every cache,
// and the model record (which names the current index and is never cached) follows at once.
#include <nlohmann/json.hpp>

#include "patina/protocol/model_index.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

// The number a path parameter names: 404 "version '<text>' not found" when it is not one.
StatusOr<int> versionNumberParam(const RequestContext& ctx, std::size_t i) {
  auto number = parseId(ctx.params.at(i));
  if (!number || *number < 1 || *number > 1000000) {
    return protocol::notFound("version '" + ctx.params.at(i) + "' not found");
  }
  return static_cast<int>(*number);
}

// The scene the version was baked from (its job's inputs), null when the job does not say.
json versionScene(const catalog::Job& job) {
  json inputs = json::parse(job.inputs_json, nullptr, false);
  if (!inputs.is_object()) return nullptr;
  auto scene = inputs.find("scene");
  return scene != inputs.end() && scene->is_object() ? *scene : json(nullptr);
}

// Total bake seconds over the job's stages ([{"name","seconds",...}]); null when unknown.
json bakeSeconds(const catalog::Job& job) {
  json stages = json::parse(job.stages_json, nullptr, false);
  if (!stages.is_array() || stages.empty()) return nullptr;
  double seconds = 0;
  for (const json& stage : stages) {
    if (stage.is_object() && stage.contains("seconds") && stage["seconds"].is_number()) {
      seconds += stage["seconds"].get<double>();
    }
  }
  return seconds;
}

// One entry of the list: {"version","created","scene","job","current","stats","index"}.
json versionJson(ServerContext& server, const catalog::Model& model, const catalog::Version& version) {
  json out = {{"version", version.number}, {"created", version.created_ms},
              {"job", version.job_id},     {"current", model.current_version == version.id},
              {"state", version.state},    {"index", versionBase(model.id, version.number) + "index.json"},
              {"scene", nullptr}};
  json stats = json::object();
  auto job = server.catalog->job(version.job_id);
  if (job.isOk()) {
    out["scene"] = versionScene(*job);
    stats["bakeSeconds"] = bakeSeconds(*job);
  }
  auto open = server.versions->get(*server.catalog, server.options.data_dir, model.id, version.number);
  if (open.isOk()) {
    // protocol/model_index.h; an index that does not read leaves the counts out.
    auto index = protocol::ModelIndex::parse(open.value()->file->indexJson());
    if (index.isOk()) {
      stats["nodes"] = index->nodes.size();
      stats["bytes"] = index->totalBytes();
      stats["triangles"] = index->finestTriangles();
    }
  }
  out["stats"] = std::move(stats);
  return out;
}

Response listVersions(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_TRY_HTTP(auto versions, ctx.server.catalog->listVersions(model.id));
  json out = json::array();
  for (const auto& v : versions) out.push_back(versionJson(ctx.server, model, v));
  Response res = jsonResponse(http::status::ok, out);
  res.set(http::field::cache_control, "no-store");
  return res;
}

Response setCurrentVersion(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_TRY_HTTP(int number, versionNumberParam(ctx, 1));
  PATINA_TRY_HTTP(auto updated, ctx.server.catalog->setCurrentVersion(model.id, number));
  PATINA_TRY_HTTP(auto version, ctx.server.catalog->versionByNumber(model.id, number));
  Response res = jsonResponse(http::status::ok, versionJson(ctx.server, updated, version));
  res.set(http::field::cache_control, "no-store");
  return res;
}

}  // namespace

void registerVersionRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/versions", listVersions));
  router.add(bodiless(verb::post, "/api/models/{id}/versions/{version}/current", setCurrentVersion));
}

}  // namespace patina::server
