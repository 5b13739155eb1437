// What the route handlers share: authorization checks, the JSON body, path parameters, the
// conditional GET (ETag/304) and If-Match helpers, name checks, and the bake enqueue that
// several resources trigger.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "patina/catalog/catalog.h"
#include "patina/protocol/hotspot.h"
#include "patina/protocol/job_inputs.h"
#include "request_context.h"

namespace patina::server {

// The names every route file (*_routes.cpp) uses.
using catalog::Role;
using nlohmann::json;
using protocol::Status;
using protocol::StatusOr;

struct ServerContext;

// 401 without a token, 403 with a lower role; nullopt when the caller may go on.
std::optional<Response> requireRole(const RequestContext& ctx, catalog::Role role);
// For a private model without a token: 404 "model 7 not found", the answer a model that does not
// exist gets, so no data route tells an anonymous client that a private model is there (only GET
// /api/models/{id} does, privateModel(), so the viewer can offer to sign in). nullopt for a
// public model or any valid token (every role may view).
std::optional<Response> requireViewable(const RequestContext& ctx, const catalog::Model& model);
// 401 {"error": {"code": "private", "message": "model 7 is private: sign in with a viewer token"}}.
Response privateModel(std::int64_t model_id);
// Cache-Control of a model's immutable answers: "public, …" for a public model, "private, …"
// for a private one (no shared cache may keep them).
std::string_view immutableCacheControl(bool is_public);

// Request bodies are read by their protocol/ types (model_requests.h, upload_requests.h, hotspot.h,
// layout.h, color_edit.h), never field by field here.
// The JSON body of a buffered route: Content-Type (else `refusal` is set to the 415), UTF-8,
// nesting depth (ServerLimits::json_depth: "body: nests deeper than the limit of N levels"),
// syntax and "must be an object".
protocol::StatusOr<nlohmann::json> jsonBody(const RequestContext& ctx, std::optional<Response>& refusal);

// Path parameter i as an id (404 "<what> '<text>' not found" when it is not one).
protocol::StatusOr<std::int64_t> idParam(const RequestContext& ctx, std::size_t i, const char* what);
// The model named by path parameter i.
protocol::StatusOr<catalog::Model> modelParam(RequestContext& ctx, std::size_t i = 0);

// Conditional GET (RFC 9110 §13.1.2): when the request's If-None-Match matches `etag`, the 304
// to answer (ETag, and Cache-Control when `cache_control` is not empty); otherwise nullopt.
std::optional<Response> notModified(const RequestContext& ctx, std::string_view etag,
                                    std::string_view cache_control = {});

// A GET or HEAD of an immutable body of `size` bytes named by the strong `etag`, the one
// conditional-GET and Range answer of every immutable resource (chunks, packs, print files): 304
// on a matching If-None-Match, one Range as 206 (while If-Range matches), 416 past the end. The
// body is `size` bytes at `file`'s offset (sent with sendfile) when `file` is given, else `*bytes`.
Response immutableBody(RequestContext& ctx, const std::string& etag, std::string_view cache_control, std::uint64_t size,
                       const std::string* bytes, const FileBody* file,
                       std::string_view content_type = "application/octet-stream");

// The revision an If-Match header names for a resource whose ETags are "\"<prefix><rev>\"":
// nullopt when absent, -1 (never matches) when it names something else.
protocol::StatusOr<std::optional<std::int64_t>> ifMatchRevision(const RequestContext& ctx, const std::string& prefix);
// 428: "If-Match with the <what>'s ETag is required".
Response preconditionRequired(const std::string& what);

// A file name of 1 to 100 letters, digits, '.', '-', '_' not starting with '.'; an http(s) URL
// of at most 2048 bytes without spaces, quotes, angle brackets or backslashes (the hot-spot and
// layout documents' rules, protocol/hotspot.h).
using protocol::isHttpUrl;
using protocol::isSafeName;

// "/api/models/<id>/versions/<n>/".
std::string versionBase(std::int64_t model_id, int number);
// The model's state as the API shows it (empty, queued, running, ready, failed) and its last job.
std::string modelState(ServerContext& server, const catalog::Model& model, std::optional<std::int64_t>& job_id);
// Enqueues a bake of the model's current inputs and scene (409 when it has no mesh yet).
protocol::StatusOr<catalog::Job> enqueueBake(ServerContext& server, const catalog::Model& model);
// The deviation map's reference (scene.h DeviationEffect), resolved when a bake is queued: the
// model and the version must exist and be published (404 "scene.effects.deviation.reference.
// version: model 3 has no version 7"; 400 for a model never baked). `effect` then names the
// version number it resolved, so the job's scene (and bakeDeviation's bake cache key) says which
// version was measured against. Every route that queues a bake needs a staff token, and staff
// read every model, so a private reference is never refused here.
protocol::StatusOr<protocol::ReferenceVersion> resolveDeviationReference(ServerContext& server,
                                                                         protocol::DeviationEffect& effect);
// The model's uploaded inputs (catalog models.inputs_json); empty when none or unreadable.
protocol::JobInputs modelInputs(const catalog::Model& model);

}  // namespace patina::server

// Unwraps a StatusOr or returns its error response from the handler.
#define PATINA_TRY_HTTP(lhs, expr)                                                                   \
  auto PATINA_CONCAT_(r_, __LINE__) = (expr);                                                        \
  if (!PATINA_CONCAT_(r_, __LINE__).isOk()) return jsonError(PATINA_CONCAT_(r_, __LINE__).status()); \
  lhs = std::move(PATINA_CONCAT_(r_, __LINE__)).value()

#define PATINA_REFUSE(opt_response)                                  \
  do {                                                               \
    if (auto refusal_ = (opt_response)) return std::move(*refusal_); \
  } while (false)

// The JSON body or its 4xx.
#define PATINA_JSON_BODY(lhs, ctx)                                                                         \
  std::optional<Response> PATINA_CONCAT_(refusal_, __LINE__);                                              \
  auto PATINA_CONCAT_(b_, __LINE__) = ::patina::server::jsonBody(ctx, PATINA_CONCAT_(refusal_, __LINE__)); \
  if (PATINA_CONCAT_(refusal_, __LINE__)) return std::move(*PATINA_CONCAT_(refusal_, __LINE__));           \
  if (!PATINA_CONCAT_(b_, __LINE__).isOk()) return jsonError(PATINA_CONCAT_(b_, __LINE__).status());       \
  lhs = std::move(PATINA_CONCAT_(b_, __LINE__)).value()
