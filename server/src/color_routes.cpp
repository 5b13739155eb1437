// The colour quality report of a model's current version (GET /api/models/{id}/color) and the
// staff adjustments of one photo (PUT …/color/images/{name}: weight, exclusion, correction),
// each of which re-bakes (issue 6 item 4; thesis §3.6).
#include <array>

#include <nlohmann/json.hpp>

#include "patina/protocol/color_edit.h"
#include "patina/protocol/scene.h"
#include "patina/protocol/stage_report.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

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

// effects.color.images of the model's scene ({} when it has no color effect).
json sceneColorImages(const catalog::Model& model) {
  auto scene = protocol::parseScene(model.scene_json);
  if (!scene.isOk() || !scene->color) return json::object();
  return protocol::colorImagesToJson(scene->color->images);
}

Response getColorReport(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  int version_number = 0;
  std::optional<protocol::ColorReport> report = currentColorReport(ctx.server, model, version_number);
  json out = {{"model", model.id},
              {"version", model.current_version ? json(version_number) : json(nullptr)},
              {"adjustments", sceneColorImages(model)}};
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
  PATINA_TRY_HTTP(protocol::ColorImageEdit edit, protocol::ColorImageEdit::fromJson(doc, name));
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
  auto stored = protocol::parseScene(model.scene_json);
  if (!stored.isOk() || !stored->color) {
    return jsonError(
        protocol::failedPrecondition("model " + std::to_string(model.id) + "'s scene has no color effect"));
  }
  protocol::Scene scene = std::move(stored).value();
  std::array<double, 16> proposed_matrix{};
  if (edit.correction == protocol::ColorImageEdit::Correction::kProposed) {
    // The matrix the report proposed for this photo (never applied unless staff say so).
    const protocol::ColorReportImage* image = report->image(name);
    const protocol::ProposedCorrection* proposed = image && image->correction ? &*image->correction : nullptr;
    if (!proposed || !proposed->usable()) {
      std::string why = proposed && proposed->reason ? ": " + *proposed->reason : "";
      return jsonError(protocol::failedPrecondition("the report proposes no correction for photo " + name + why));
    }
    proposed_matrix = *proposed->matrix;
  }
  auto& images = scene.color->images;
  const protocol::ColorImageAdjustment adjustment =
      edit.applyTo(images.count(name) ? images.at(name) : protocol::ColorImageAdjustment{}, proposed_matrix);
  if (adjustment.isDefault()) {
    images.erase(name);  // the canonical form has no no-ops
  } else {
    images[name] = adjustment;
  }
  // Read back as any scene is (the limits of effects.color.images, a proposed matrix's range).
  auto updated = protocol::sceneFromJson(protocol::sceneToJson(scene));
  if (!updated.isOk()) return jsonError(updated.status());
  Status st = ctx.server.catalog->setModelScene(model.id, protocol::sceneToJson(*updated).dump());
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(model, ctx.server.catalog->model(model.id));
  PATINA_TRY_HTTP(auto job, enqueueBake(ctx.server, model));
  return jsonResponse(
      http::status::accepted,
      {{"job", job.id}, {"photo", name}, {"adjustment", protocol::colorImageAdjustmentToJson(adjustment)}});
}

}  // namespace

void registerColorRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/color", getColorReport));
  router.add(buffered(verb::put, "/api/models/{id}/color/images/{name}", putColorImage));
}

}  // namespace patina::server
