// Models: GET/POST /api/models, GET /api/models/{id}, POST /api/models/{id}/bake.
#include <nlohmann/json.hpp>

#include "patina/protocol/model_index.h"
#include "patina/protocol/model_requests.h"
#include "patina/protocol/scene.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

json modelJson(ServerContext& server, const catalog::Model& model) {
  json out = {{"id", model.id}, {"name", model.name}, {"public", model.is_public}};
  // The stored scene read as a scene (protocol/scene.h) and written canonically; null if it does not read.
  auto scene = protocol::parseScene(model.scene_json);
  out["scene"] = scene.isOk() ? protocol::sceneToJson(*scene) : json(nullptr);
  std::optional<std::int64_t> job_id;
  out["state"] = modelState(server, model, job_id);
  out["job"] = job_id ? json(*job_id) : json(nullptr);
  out["version"] = nullptr;
  out["index"] = nullptr;
  out["attributes"] = json::array();
  out["stats"] = json::object();
  if (model.current_version) {
    auto version = server.catalog->version(*model.current_version);
    if (version.isOk()) {
      out["version"] = version->number;
      out["index"] = versionBase(model.id, version->number) + "index.json";
      auto open = server.versions->get(*server.catalog, server.options.data_dir, model.id, version->number);
      if (open.isOk()) {
        // protocol/model_index.h; an index that does not read leaves attributes and stats empty.
        auto index = protocol::ModelIndex::parse(open.value()->file->indexJson());
        if (index.isOk()) {
          out["attributes"] = index->attributesJson();
          out["stats"] = {
              {"nodes", index->nodes.size()}, {"bytes", index->totalBytes()}, {"triangles", index->finestTriangles()}};
        }
      }
    }
  }
  return out;
}

Response listModels(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto models, ctx.server.catalog->listModels());
  json out = json::array();
  for (const auto& m : models) {
    if (!m.is_public && !ctx.token) continue;
    out.push_back(modelJson(ctx.server, m));
  }
  return jsonResponse(http::status::ok, {{"models", out}});
}

Response createModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(protocol::ModelCreateRequest request, protocol::ModelCreateRequest::fromJson(doc));
  PATINA_TRY_HTTP(auto model, ctx.server.catalog->createModel(request.name, protocol::sceneToJson(request.scene).dump(),
                                                              request.is_public));
  Response res = jsonResponse(http::status::created, modelJson(ctx.server, model));
  res.set(http::field::location, "/api/models/" + std::to_string(model.id));
  return res;
}

Response getModel(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  return jsonResponse(http::status::ok, modelJson(ctx.server, model));
}

Response bakeModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  if (!ctx.body.empty()) {
    PATINA_JSON_BODY(json doc, ctx);
    PATINA_TRY_HTTP(protocol::BakeRequest request, protocol::BakeRequest::fromJson(doc));
    if (request.scene) {
      const protocol::Scene& scene = *request.scene;
      // A reference that does not resolve leaves the stored scene as it was.
      if (scene.deviation) {
        protocol::DeviationEffect probe = *scene.deviation;
        auto reference = resolveDeviationReference(ctx.server, probe);
        if (!reference.isOk()) return jsonError(reference.status());
      }
      Status st = ctx.server.catalog->setModelScene(model.id, protocol::sceneToJson(scene).dump());
      if (!st.isOk()) return jsonError(st);
      PATINA_TRY_HTTP(model, ctx.server.catalog->model(model.id));
    }
  }
  PATINA_TRY_HTTP(auto job, enqueueBake(ctx.server, model));
  return jsonResponse(http::status::accepted, {{"job", job.id}});
}

}  // namespace

void registerModelRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models", listModels));
  router.add(buffered(verb::post, "/api/models", createModel));
  router.add(bodiless(verb::get, "/api/models/{id}", getModel));
  router.add(buffered(verb::post, "/api/models/{id}/bake", bakeModel));
}

}  // namespace patina::server
