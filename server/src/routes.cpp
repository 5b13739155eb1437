// API v1 (DESIGN.md "HTTP API v1"; protocol/openapi.yaml describes each route): the table of
// every resource's routes, the routes that belong to no resource, and what is applied to every
// response.
#include "routes.h"

#include <stdexcept>

#include <nlohmann/json.hpp>

#include "server.h"
#include "server_context.h"

namespace patina::server {

void finalizeResponse(ServerContext& server, const http::request_header<>& request, Response& res) {
  res.set(http::field::server, "patina-server");
  const std::string& origin = server.options.cors_origin;
  if (!origin.empty()) {
    res.set(http::field::access_control_allow_origin, origin);
    res.set(http::field::access_control_expose_headers,
            "ETag, Content-Range, Content-Length, Location, Upload-Offset, Upload-Length, Tus-Resumable");
    if (origin != "*") res.set(http::field::vary, "Origin");
  }
  auto ct = res[http::field::content_type];
  if (res.body().size() > 256 && ct.starts_with("application/json") && res[http::field::content_encoding].empty() &&
      acceptsGzip(request[http::field::accept_encoding])) {
    std::string gz = gzipCompress(res.body());
    if (!gz.empty()) {
      res.body() = std::move(gz);
      res.set(http::field::content_encoding, "gzip");
      res.set(http::field::vary, "Accept-Encoding");
    }
  }
  if (res.result() != http::status::not_modified && res.result_int() >= 200) {
    res.content_length(res.body().size());
  }
  if (request.method() == http::verb::head) {
    auto length = res.body().size();
    res.body().clear();
    if (res.result() != http::status::not_modified) res.content_length(length);
  }
}

namespace {

Response health(RequestContext&) {
  return jsonResponse(http::status::ok, {{"status", "ok"}, {"version", PATINA_VERSION}, {"api", 1}});
}

Response websocketWithoutUpgrade(RequestContext&) {
  return jsonError(http::status::upgrade_required, "invalid_argument", "GET /api/ws needs a WebSocket upgrade");
}

}  // namespace

void registerApiRoutes(Router& router) {
  router.add(bodiless(http::verb::get, "/api/health", health));
  registerModelRoutes(router);
  registerUploadRoutes(router);
  registerColorRoutes(router);
  registerChunkRoutes(router);
  registerVersionRoutes(router);
  registerAnnotationRoutes(router);
  registerJobRoutes(router);
  registerPrintRoutes(router);
  registerExportRoutes(router);
  registerTokenRoutes(router);
  registerSessionRoutes(router);
  router.add(bodiless(http::verb::get, "/api/ws", websocketWithoutUpgrade));
  // The heavy routes, rate limited per token and per client address (RateLimiter): uploads of
  // whole files, the start of a resumable upload, bakes and prints. A resumable upload's PATCHes
  // are not: a client continuing one upload in many pieces is not asking for more work.
  const std::pair<http::verb, const char*> heavy[] = {
      {http::verb::put, "/api/models/{id}/mesh"},
      {http::verb::put, "/api/models/{id}/photos/{name}"},
      {http::verb::put, "/api/models/{id}/cameras"},
      {http::verb::put, "/api/models/{id}/probes/{name}"},
      {http::verb::put, "/api/models/{id}/color/images/{name}"},
      {http::verb::post, "/api/models/{id}/images"},
      {http::verb::post, "/api/uploads"},
      {http::verb::post, "/api/models/{id}/bake"},
      {http::verb::post, "/api/models/{id}/prints"},
  };
  for (const auto& [method, pattern] : heavy) {
    Route* route = router.find(method, pattern);
    if (route == nullptr) throw std::logic_error(std::string("heavy route not registered: ") + pattern);
    route->heavy = true;
  }
}

std::vector<std::pair<std::string, std::string>> registeredRoutes() {
  Router router;
  registerApiRoutes(router);
  std::vector<std::pair<std::string, std::string>> out;
  for (const Route& r : router.routes()) {
    std::string method(http::to_string(r.method));
    out.emplace_back(method, r.pattern);
  }
  // The web client (static files, served outside /api/).
  out.emplace_back("GET", "/");
  out.emplace_back("GET", "/view/{id}");
  out.emplace_back("GET", "/upload");
  out.emplace_back("GET", "/compare");
  return out;
}

}  // namespace patina::server
