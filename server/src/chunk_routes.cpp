// A published version's index (GET …/versions/{v}/index.json) and its chunks (GET
// …/versions/{v}/nodes/{node}, Range): immutable, strong ETags; the hot path.
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

using catalog::Role;
using protocol::StatusOr;

namespace {

// Published versions never change (a later one has other URLs).
constexpr std::string_view kImmutable = "public, max-age=31536000, immutable";

// The published version named by {id}/{v}, checked for visibility. Served from the version
// cache without a catalog query once the version was opened (chunk requests are the hot path).
StatusOr<std::shared_ptr<OpenVersion>> versionParam(RequestContext& ctx, std::optional<Response>& refusal) {
  PATINA_ASSIGN_OR_RETURN(std::int64_t model_id, idParam(ctx, 0, "model"));
  auto number = parseId(ctx.params.at(1));
  if (!number || *number > 1000000) return protocol::notFound("version '" + ctx.params.at(1) + "' not found");
  PATINA_ASSIGN_OR_RETURN(
      std::shared_ptr<OpenVersion> version,
      ctx.server.versions->get(*ctx.server.catalog, ctx.server.options.data_dir, model_id, static_cast<int>(*number)));
  if (!version->is_public) {
    refusal = requireRole(ctx, Role::kViewer);
    if (refusal) return protocol::notFound("hidden");
  }
  return version;
}

Response getIndex(RequestContext& ctx) {
  std::optional<Response> refusal;
  auto version = versionParam(ctx, refusal);
  if (refusal) return std::move(*refusal);
  if (!version.isOk()) return jsonError(version.status());
  OpenVersion& v = **version;
  if (auto not_modified = notModified(ctx, v.index_etag, kImmutable)) return std::move(*not_modified);
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/json");
  res.set(http::field::etag, v.index_etag);
  res.set(http::field::cache_control, kImmutable);
  res.set(http::field::vary, "Accept-Encoding");
  if (!v.index_gzip.empty() && acceptsGzip(ctx.header[http::field::accept_encoding])) {
    res.body() = v.index_gzip;
    res.set(http::field::content_encoding, "gzip");
  } else {
    res.body() = v.file->indexJson();
  }
  return res;
}

Response getChunk(RequestContext& ctx) {
  std::optional<Response> refusal;
  auto version = versionParam(ctx, refusal);
  if (refusal) return std::move(*refusal);
  if (!version.isOk()) return jsonError(version.status());
  auto node = ctx.params.at(2) == "0" ? std::optional<std::int64_t>(0) : parseId(ctx.params.at(2));
  if (!node) return jsonError(protocol::notFound("node '" + ctx.params.at(2) + "' not found"));
  PATINA_TRY_HTTP(auto chunk, ctx.server.versions->chunk(**version, *node));
  std::string etag = strongEtag(chunk.sha256);
  if (auto not_modified = notModified(ctx, etag, kImmutable)) return std::move(*not_modified);
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/octet-stream");
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, kImmutable);
  res.set(http::field::accept_ranges, "bytes");
  const std::string& bytes = *chunk.bytes;
  auto range_header = ctx.header[http::field::range];
  ByteRange range;
  auto if_range = ctx.header[http::field::if_range];
  RangeResult rr = range_header.empty() || (!if_range.empty() && if_range != etag)
                       ? RangeResult::kNone
                       : parseRange(range_header, bytes.size(), range);
  if (rr == RangeResult::kUnsatisfiable) {
    Response bad = jsonError(http::status::range_not_satisfiable, "invalid_argument", "range not satisfiable");
    bad.set(http::field::content_range, "bytes */" + std::to_string(bytes.size()));
    return bad;
  }
  if (rr == RangeResult::kSatisfiable) {
    res.result(http::status::partial_content);
    res.set(http::field::content_range, "bytes " + std::to_string(range.first) + "-" + std::to_string(range.last) +
                                            "/" + std::to_string(bytes.size()));
    res.body().assign(bytes, range.first, range.last - range.first + 1);
  } else {
    res.body() = bytes;
  }
  return res;
}

}  // namespace

void registerChunkRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/index.json", getIndex));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/nodes/{node}", getChunk));
}

}  // namespace patina::server
