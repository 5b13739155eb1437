// The API v1 routes, one file per resource (server/README.md "Source map"): each registers its
// routes here; registerApiRoutes registers them all.
#pragma once

#include <nlohmann/json_fwd.hpp>

#include "patina/catalog/catalog.h"
#include "router.h"

namespace patina::server {

struct ServerContext;

void registerModelRoutes(Router& router);       // model_routes.cpp: /api/models, /{id}, /bake
void registerUploadRoutes(Router& router);      // upload_routes.cpp: PUT mesh/photos/cameras, attach, tus
void registerAnnotationRoutes(Router& router);  // annotation_routes.cpp: hot spots, layout
void registerColorRoutes(Router& router);       // color_routes.cpp: colour report, adjustments
void registerJobRoutes(Router& router);         // job_routes.cpp: /api/jobs/{job}
void registerPrintRoutes(Router& router);       // print_routes.cpp: technical prints and their files
void registerExportRoutes(Router& router);      // export_routes.cpp: export.glb, 3D Tiles of a version
void registerChunkRoutes(Router& router);       // chunk_routes.cpp: index.json and chunks
void registerVersionRoutes(Router& router);     // version_routes.cpp: version list, make one current
void registerTokenRoutes(Router& router);       // token_routes.cpp: /api/tokens, /api/audit (admin)
void registerSessionRoutes(Router& router);     // session_routes.cpp: /api/session (sign-in cookie)
// All API v1 routes (the above, /api/health and /api/ws without upgrade; routes.cpp).
void registerApiRoutes(Router& router);

// The job as the API shows it (GET /api/jobs/{job}, WebSocket "job" messages; job_routes.cpp).
nlohmann::json jobJson(const catalog::Job& job);

// The response to a request for the web client (GET outside /api/), confined to the web root.
Response serveStatic(RequestContext& context);

// Applied to every response: CORS, gzip of JSON, keep-alive, Server header; HEAD loses its body.
void finalizeResponse(ServerContext& server, const http::request_header<>& request, Response& res);

}  // namespace patina::server
