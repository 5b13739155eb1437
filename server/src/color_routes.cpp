// The colour quality report of a model's current version (GET /api/models/{id}/color) and the
// staff adjustments of one photo (PUT …/color/images/{name}: weight, exclusion, correction),
// each of which re-bakes (issue 6 item 4; thesis §3.6).
#include <nlohmann/json.hpp>

#include "patina/protocol/scene.h"
#include "patina/protocol/stage_report.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

using catalog::Role;
using nlohmann::json;
using protocol::Status;
using protocol::StatusOr;

namespace {

// The colour report of the model's current version, from the job that baked it (the job
// record keeps every stage's record; protocol/stage_report.h). nullopt: no version yet, one
// baked without photos, or a record that does not read.
std::optional<protocol::ColorReport> currentColorReport(ServerContext& server, const catalog::Model& model,
                                                        int& version_number) {
  if (!model.current_version) return std::nullopt;
  auto version = server.catalog->version(*model.current_version);
  if (!version.isOk()) return std::nullopt;
  version_number = version->number;
  auto job = server.catalog->job(version->job_id);
  if (!job.isOk()) return std::nullopt;
  auto stages = protocol::parseStageRecords(job->stages_json);
  if (!stages.isOk()) return std::nullopt;
  auto report = protocol::ColorReport::fromStageRecords(*stages);
  if (!report.isOk()) return std::nullopt;
  return std::move(report).value();
}

// effects.color.images of a canonical scene ({} when none).
json sceneColorImages(const json& scene) {
  if (scene.is_object() && scene.contains("effects") && scene["effects"].is_object() &&
      scene["effects"].contains("color") && scene["effects"]["color"].is_object() &&
      scene["effects"]["color"].contains("images")) {
    return scene["effects"]["color"]["images"];
  }
  return json::object();
}

Response getColorReport(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  int version_number = 0;
  std::optional<protocol::ColorReport> report = currentColorReport(ctx.server, model, version_number);
  json scene = json::parse(model.scene_json, nullptr, false);
  json out = {{"model", model.id},
              {"version", model.current_version ? json(version_number) : json(nullptr)},
              {"adjustments", sceneColorImages(scene)}};
  std::optional<std::int64_t> job_id;
  out["state"] = modelState(ctx.server, model, job_id);
  out["job"] = job_id ? json(*job_id) : json(nullptr);
  if (report) {
    out["images"] = report->imagesJson();
    out["report"] = report->summary;
  } else {
    out["images"] = json::array();
    out["report"] = nullptr;
  }
  return jsonResponse(http::status::ok, out);
}

Response putColorImage(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  auto decoded = percentDecode(ctx.params.at(1), false);
  const std::string name = decoded ? *decoded : std::string();
  PATINA_JSON_BODY(json doc, ctx);
  const std::string at = "color.images." + name;
  if (doc.empty()) return jsonError(protocol::invalidArgument(at + ": give weight, excluded or correction"));
  for (const auto& [key, value] : doc.items()) {
    if (key != "weight" && key != "excluded" && key != "correction") {
      return jsonError(protocol::invalidArgument(std::string(at).append(".").append(key).append(
          ": unknown field (expected one of weight, excluded, correction)")));
    }
  }
  const bool known = protocol::isPhotoName(name) && modelInputs(model).photos.count(name) > 0;
  if (!known) {
    return jsonError(protocol::notFound("photo '" + name + "' not found in model " + std::to_string(model.id)));
  }
  int version_number = 0;
  std::optional<protocol::ColorReport> report = currentColorReport(ctx.server, model, version_number);
  if (!report) {
    return jsonError(
        protocol::failedPrecondition("model " + std::to_string(model.id) +
                                     " has no colour report yet (bake it with effects.color, photos and cameras)"));
  }
  json scene = json::parse(model.scene_json, nullptr, false);
  if (!scene.is_object() || !scene["effects"].is_object() || !scene["effects"].contains("color")) {
    return jsonError(
        protocol::failedPrecondition("model " + std::to_string(model.id) + "'s scene has no color effect"));
  }
  json entry = sceneColorImages(scene).value(name, json::object());
  if (doc.contains("weight")) entry["weight"] = doc["weight"];
  if (doc.contains("excluded")) entry["excluded"] = doc["excluded"];
  if (doc.contains("correction")) {
    const json& c = doc["correction"];
    if (c.is_string() && c.get<std::string>() == "proposed") {
      // The matrix the report proposed for this photo (never applied unless staff say so).
      const protocol::ColorReportImage* image = report->image(name);
      const protocol::ProposedCorrection* proposed = image && image->correction ? &*image->correction : nullptr;
      if (!proposed || !proposed->usable()) {
        std::string why = proposed && proposed->reason ? ": " + *proposed->reason : "";
        return jsonError(protocol::failedPrecondition("the report proposes no correction for photo " + name + why));
      }
      entry["correction"] = *proposed->matrix;
    } else if (c.is_null() || c.is_array()) {
      entry["correction"] = c;
    } else {
      return jsonError(
          protocol::invalidArgument(at + ".correction: must be \"proposed\", null or an array of 16 numbers"));
    }
  }
  scene["effects"]["color"]["images"][name] = entry;
  auto updated = protocol::sceneFromJson(scene);
  if (!updated.isOk()) return jsonError(updated.status());
  const json canonical = protocol::sceneToJson(*updated);
  Status st = ctx.server.catalog->setModelScene(model.id, canonical.dump());
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(model, ctx.server.catalog->model(model.id));
  PATINA_TRY_HTTP(auto job, enqueueBake(ctx.server, model));
  return jsonResponse(
      http::status::accepted,
      {{"job", job.id}, {"photo", name}, {"adjustment", sceneColorImages(canonical).value(name, json::object())}});
}

}  // namespace

void registerColorRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/color", getColorReport));
  router.add(buffered(verb::put, "/api/models/{id}/color/images/{name}", putColorImage));
}

}  // namespace patina::server
