// A published version's index (GET …/versions/{v}/index.json), its chunks (GET
// …/versions/{v}/nodes/{node}, Range) and, for a patina-model/2 version, its chunk pack (GET
// …/versions/{v}/chunks.pack, Range): immutable, strong ETags; the hot path. A /2 version's bytes
// are sent from the pack with sendfile (RequestContext::file_body).
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

// The published version named by {id}/{v}, checked for visibility. Served from the version
// cache without a catalog query once the version was opened (chunk requests are the hot path).
StatusOr<std::shared_ptr<OpenVersion>> versionParam(RequestContext& ctx) {
  PATINA_ASSIGN_OR_RETURN(std::int64_t model_id, idParam(ctx, 0, "model"));
  auto number = parseId(ctx.params.at(1));
  if (!number || *number > 1000000) return protocol::notFound("version '" + ctx.params.at(1) + "' not found");
  PATINA_ASSIGN_OR_RETURN(
      std::shared_ptr<OpenVersion> version,
      ctx.server.versions->get(*ctx.server.catalog, ctx.server.options.data_dir, model_id, static_cast<int>(*number)));
  if (!version->is_public && !ctx.token) {
    // As for a model that is not there (requireViewable).
    return protocol::notFound("model " + std::to_string(model_id) + " not found");
  }
  return version;
}

Response getIndex(RequestContext& ctx) {
  auto version = versionParam(ctx);
  if (!version.isOk()) return jsonError(version.status());
  OpenVersion& v = **version;
  // Published versions never change (a later one has other URLs).
  const std::string_view cache_control = immutableCacheControl(v.is_public);
  if (auto not_modified = notModified(ctx, v.index_etag, cache_control)) return std::move(*not_modified);
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/json");
  res.set(http::field::etag, v.index_etag);
  res.set(http::field::cache_control, cache_control);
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
  auto version = versionParam(ctx);
  if (!version.isOk()) return jsonError(version.status());
  auto node = ctx.params.at(2) == "0" ? std::optional<std::int64_t>(0) : parseId(ctx.params.at(2));
  if (!node) return jsonError(protocol::notFound("node '" + ctx.params.at(2) + "' not found"));
  catalog::ModelFile& model = *(*version)->file;
  const std::string_view cache_control = immutableCacheControl((*version)->is_public);
  if (auto range = model.packRange(*node)) {
    // patina-model/2: the chunk's bytes go from the pack straight to the socket.
    PATINA_TRY_HTTP(std::string sha256, model.chunkSha256(*node));
    FileBody file{*version, model.packDescriptor(), range->offset, range->size};
    return immutableBody(ctx, strongEtag(sha256), cache_control, range->size, nullptr, &file);
  }
  PATINA_TRY_HTTP(auto chunk, ctx.server.versions->chunk(**version, *node));
  return immutableBody(ctx, strongEtag(chunk.sha256), cache_control, chunk.bytes->size(), chunk.bytes.get(), nullptr);
}

// The whole chunk pack of a patina-model/2 version (the index's "pack", next to index.json), for
// clients that read nodes as Range requests, as they would from nginx or a CDN.
Response getPack(RequestContext& ctx) {
  auto version = versionParam(ctx);
  if (!version.isOk()) return jsonError(version.status());
  catalog::ModelFile& model = *(*version)->file;
  const std::string_view cache_control = immutableCacheControl((*version)->is_public);
  if (model.packDescriptor() < 0) {
    return jsonError(
        protocol::notFound("version " + ctx.params.at(1) + " is " + model.format() + ", which has no chunk pack"));
  }
  PATINA_TRY_HTTP(std::string sha256, model.packSha256());
  FileBody file{*version, model.packDescriptor(), 0, model.packSize()};
  return immutableBody(ctx, strongEtag(sha256), cache_control, model.packSize(), nullptr, &file);
}

}  // namespace

void registerChunkRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/index.json", getIndex));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/nodes/{node}", getChunk));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/chunks.pack", getPack));
}

}  // namespace patina::server
