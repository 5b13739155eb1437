// Bake jobs: GET /api/jobs/{job} (state, stage, progress, per-stage metrics) and DELETE (cancel).
#include <nlohmann/json.hpp>

#include "patina/protocol/stage_report.h"

#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

json jobJson(const catalog::Job& job) {
  // The worker's stage records (protocol/stage_report.h), read and written again as the typed
  // list: a record that does not read (or none yet) shows as no stages, never as foreign JSON.
  auto records = protocol::parseStageRecords(job.stages_json);
  const json stages = records.isOk() ? protocol::stageRecordsToJson(*records) : json::array();
  return {{"id", job.id},
          {"model", job.model_id},
          {"state", catalog::jobStateName(job.state)},
          {"stage", job.stage},
          {"progress", job.progress},
          {"error", job.error.empty() ? json(nullptr) : json(job.error)},
          {"attempts", job.attempts},
          {"maxAttempts", job.max_attempts},
          {"stages", stages},
          {"version", job.version_id ? json(*job.version_id) : json(nullptr)},
          {"created", job.created_ms},
          {"updated", job.updated_ms}};
}

namespace {

Response getJob(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "job"));
  PATINA_TRY_HTTP(auto job, ctx.server.catalog->job(id));
  return jsonResponse(http::status::ok, jobJson(job));
}

Response cancelJob(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "job"));
  Status st = ctx.server.catalog->cancelJob(id);
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(auto job, ctx.server.catalog->job(id));
  return jsonResponse(http::status::ok, jobJson(job));
}

}  // namespace

void registerJobRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/jobs/{job}", getJob));
  router.add(bodiless(verb::delete_, "/api/jobs/{job}", cancelJob));
}

}  // namespace patina::server
