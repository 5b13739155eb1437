// What the route handlers share (route_helpers.h).
#include "route_helpers.h"

#include <algorithm>

#include "http_util.h"
#include "patina/protocol/model_export.h"
#include "patina/protocol/print_request.h"
#include "server_context.h"

namespace patina::server {

std::optional<Response> requireRole(const RequestContext& ctx, Role role) {
  if (!ctx.token) {
    return jsonError(http::status::unauthorized, "unauthorized",
                     std::string("this route needs a ") + catalog::roleName(role) + " token");
  }
  if (static_cast<int>(ctx.token->role) < static_cast<int>(role)) {
    return jsonError(http::status::forbidden, "forbidden",
                     std::string("this route needs a ") + catalog::roleName(role) + " token, not " +
                         catalog::roleName(ctx.token->role));
  }
  return std::nullopt;
}

std::optional<Response> requireViewable(const RequestContext& ctx, const catalog::Model& model) {
  if (model.is_public || ctx.token) return std::nullopt;
  return jsonError(protocol::notFound("model " + std::to_string(model.id) + " not found"));
}

Response privateModel(std::int64_t model_id) {
  return jsonError(http::status::unauthorized, "private",
                   "model " + std::to_string(model_id) + " is private: sign in with a viewer token");
}

std::string_view immutableCacheControl(bool is_public) {
  return is_public ? "public, max-age=31536000, immutable" : "private, max-age=31536000, immutable";
}

// The JSON body of a buffered route: Content-Type, UTF-8, syntax and "must be an object".
StatusOr<json> jsonBody(const RequestContext& ctx, std::optional<Response>& refusal) {
  auto ct = ctx.header[http::field::content_type];
  if (!ct.starts_with("application/json")) {
    refusal = jsonError(http::status::unsupported_media_type, "unsupported", "expected Content-Type: application/json");
    return protocol::unsupported("content type");
  }
  if (!isValidUtf8(ctx.body)) return protocol::invalidArgument("body is not valid UTF-8");
  const std::size_t max_depth = ctx.server.options.limits.json_depth;
  if (!jsonDepthWithin(ctx.body, max_depth)) {
    return protocol::invalidArgument("body: nests deeper than the limit of " + std::to_string(max_depth) + " levels");
  }
  json doc = json::parse(ctx.body, nullptr, false);
  if (doc.is_discarded()) return protocol::invalidArgument("body is not valid JSON");
  if (!doc.is_object()) return protocol::invalidArgument("body must be a JSON object");
  return doc;
}

StatusOr<std::int64_t> idParam(const RequestContext& ctx, std::size_t i, const char* what) {
  auto id = parseId(ctx.params.at(i));
  if (!id) return protocol::notFound(std::string(what) + " '" + ctx.params.at(i) + "' not found");
  return *id;
}

std::string versionBase(std::int64_t model_id, int number) {
  return "/api/models/" + std::to_string(model_id) + "/versions/" + std::to_string(number) + "/";
}

std::string modelState(ServerContext& server, const catalog::Model& model, std::optional<std::int64_t>& job_id) {
  // The newest jobs only: reading every job made each model list slower with every re-bake (the
  // soak's p99 grew tenfold in 20 minutes). Only when all of them are prints or exports is the
  // rest read.
  constexpr int kRecent = 16;
  auto jobs = server.catalog->listRecentJobs(model.id, kRecent);
  auto notABake = [](const catalog::Job& j) {
    return protocol::PrintJobInputs::isPrintJob(j.inputs_json) || protocol::ExportJobInputs::isExportJob(j.inputs_json);
  };
  if (jobs.isOk() && jobs->size() == static_cast<std::size_t>(kRecent) &&
      std::all_of(jobs->begin(), jobs->end(), notABake)) {
    jobs = server.catalog->listJobs(model.id);
    if (jobs.isOk()) std::reverse(jobs->begin(), jobs->end());
  }
  // A model's state is that of its bakes: print jobs (issue 14) and exports (issue 16) read a
  // published version.
  if (jobs.isOk()) std::erase_if(*jobs, notABake);
  if (jobs.isOk() && !jobs->empty()) {
    const catalog::Job& last = jobs->front();
    job_id = last.id;
    if (last.state == catalog::JobState::kQueued || last.state == catalog::JobState::kRunning) {
      return catalog::jobStateName(last.state);
    }
    if (last.state == catalog::JobState::kFailed && !model.current_version) return "failed";
  }
  return model.current_version ? "ready" : (jobs.isOk() && !jobs->empty() ? "failed" : "empty");
}

StatusOr<catalog::Model> modelParam(RequestContext& ctx, std::size_t i) {
  PATINA_ASSIGN_OR_RETURN(std::int64_t id, idParam(ctx, i, "model"));
  return ctx.server.catalog->model(id);
}

protocol::JobInputs modelInputs(const catalog::Model& model) {
  auto inputs = protocol::JobInputs::parse(model.inputs_json);
  return inputs.isOk() ? std::move(inputs).value() : protocol::JobInputs{};
}

StatusOr<protocol::ReferenceVersion> resolveDeviationReference(ServerContext& server,
                                                               protocol::DeviationEffect& effect) {
  const std::string path = "scene.effects.deviation.reference";
  const std::string model_name = "model " + std::to_string(effect.reference_model);
  auto model = server.catalog->model(effect.reference_model);
  if (!model.isOk()) {
    if (model.status().code() != protocol::StatusCode::kNotFound) return model.status();
    return protocol::notFound(path + ".model: " + model_name + " not found");
  }
  if (!effect.reference_version && !model->current_version) {
    return protocol::invalidArgument(path + ".model: " + model_name + " has no published version yet");
  }
  auto version = effect.reference_version ? server.catalog->versionByNumber(model->id, *effect.reference_version)
                                          : server.catalog->version(*model->current_version);
  if (!version.isOk() && effect.reference_version && version.status().code() == protocol::StatusCode::kNotFound) {
    return protocol::notFound(path + ".version: " + model_name + " has no version " +
                              std::to_string(*effect.reference_version));
  }
  if (!version.isOk()) return version.status();
  if (version->state != "published") {
    return protocol::notFound(path + ".version: version " + std::to_string(version->number) + " of " + model_name +
                              " is " + version->state);
  }
  effect.reference_version = version->number;
  return protocol::ReferenceVersion{model->id, version->number, version->path};
}

// Enqueues a bake of the model's current inputs and scene (protocol/job_inputs.h).
StatusOr<catalog::Job> enqueueBake(ServerContext& server, const catalog::Model& model) {
  protocol::JobInputs inputs = modelInputs(model);
  if (!inputs.mesh) return protocol::failedPrecondition("model " + std::to_string(model.id) + " has no mesh yet");
  PATINA_ASSIGN_OR_RETURN(protocol::Scene scene,
                          protocol::sceneFromJson(json::parse(model.scene_json, nullptr, false)));
  if (scene.deviation) {
    PATINA_ASSIGN_OR_RETURN(protocol::ReferenceVersion reference, resolveDeviationReference(server, *scene.deviation));
    inputs.reference = std::move(reference);
  }
  inputs.scene = std::move(scene);
  return server.catalog->enqueueJob(model.id, inputs.toJsonText());
}

std::optional<Response> notModified(const RequestContext& ctx, std::string_view etag, std::string_view cache_control) {
  if (!etagMatches(ctx.header[http::field::if_none_match], etag)) return std::nullopt;
  Response res{http::status::not_modified, 11};
  res.set(http::field::etag, etag);
  if (!cache_control.empty()) res.set(http::field::cache_control, cache_control);
  return res;
}

// The revision an If-Match header names for `id` ("\"h<id>-r<rev>\""), or nullopt when absent.
StatusOr<std::optional<std::int64_t>> ifMatchRevision(const RequestContext& ctx, const std::string& prefix) {
  auto header = ctx.header[http::field::if_match];
  if (header.empty()) return std::optional<std::int64_t>();
  std::string value(header);
  if (value.size() < 2 || value.front() != '"' || value.back() != '"' || !value.substr(1).starts_with(prefix)) {
    return std::optional<std::int64_t>(-1);  // never matches
  }
  auto rev = parseId(value.substr(1 + prefix.size(), value.size() - 2 - prefix.size()));
  return std::optional<std::int64_t>(rev ? *rev : -1);
}

Response preconditionRequired(const std::string& what) {
  return jsonError(static_cast<http::status>(428), "failed_precondition",
                   "If-Match with the " + what + "'s ETag is required");
}

// Answers a GET or HEAD for an immutable body of `size` bytes named by the strong `etag`: 304 on
// a matching If-None-Match; one Range (honoured while If-Range matches the ETag) as 206 with
// Content-Range, 416 with "bytes */size" when it lies past the end; a multi-range or malformed
// Range gets the whole body (RFC 9110 §14.2 lets a server ignore it). The body is `size` bytes at
// `base` of `file` when a file is given (sent with sendfile by HttpSession), else `*bytes`.
Response immutableBody(RequestContext& ctx, const std::string& etag, std::string_view cache_control, std::uint64_t size,
                       const std::string* bytes, const FileBody* file, std::string_view content_type) {
  if (auto not_modified = notModified(ctx, etag, cache_control)) return std::move(*not_modified);
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, content_type);
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, cache_control);
  res.set(http::field::accept_ranges, "bytes");
  auto range_header = ctx.header[http::field::range];
  ByteRange range{0, size == 0 ? 0 : size - 1};
  auto if_range = ctx.header[http::field::if_range];
  RangeResult rr = range_header.empty() || (!if_range.empty() && if_range != etag)
                       ? RangeResult::kNone
                       : parseRange(range_header, size, range);
  if (rr == RangeResult::kUnsatisfiable) {
    Response bad = jsonError(http::status::range_not_satisfiable, "invalid_argument", "range not satisfiable");
    bad.set(http::field::content_range, "bytes */" + std::to_string(size));
    return bad;
  }
  std::uint64_t first = 0, count = size;
  if (rr == RangeResult::kSatisfiable) {
    res.result(http::status::partial_content);
    std::string content_range = "bytes ";
    content_range.append(std::to_string(range.first))
        .append("-")
        .append(std::to_string(range.last))
        .append("/")
        .append(std::to_string(size));
    res.set(http::field::content_range, content_range);
    first = range.first;
    count = range.last - range.first + 1;
  }
  if (file) {
    ctx.file_body = FileBody{file->owner, file->fd, file->offset + first, count};
  } else {
    res.body().assign(*bytes, first, count);
  }
  return res;
}

}  // namespace patina::server
