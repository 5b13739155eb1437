// The route table: method + path pattern ("/api/models/{id}/mesh") -> handler, with the body
// policy of each route (none, buffered JSON under a limit, or streamed to a BodySink). The
// session matches a route from the request header alone, so it can refuse (401/403/404/413/415)
// before reading a single body byte.
#pragma once

#include <boost/beast/http.hpp>

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "http_util.h"
#include "patina/catalog/catalog.h"

namespace patina::server {

struct ServerContext;

struct RequestContext {
  ServerContext& server;
  http::request_header<> header;
  std::string path;                          // decoded path, no query
  std::map<std::string, std::string> query;
  std::vector<std::string> params;           // the {param} values, decoded, in pattern order
  std::string body;                          // buffered routes only
  std::optional<catalog::Token> token;       // the authenticated caller, if any
};

// Receives a streamed request body. write() is called with each piece in order; finish() once
// the whole body arrived; abort() when the connection failed or the server stops mid-body
// (a PUT then leaves nothing behind; a tus PATCH keeps what it stored and records the offset).
class BodySink {
 public:
  virtual ~BodySink() = default;
  virtual protocol::Status write(const char* data, std::size_t size) = 0;
  virtual Response finish(RequestContext& context) = 0;
  virtual void abort() = 0;
};

enum class BodyPolicy { kNone, kBuffered, kStreamed };

struct Route {
  http::verb method;
  std::string pattern;
  BodyPolicy body = BodyPolicy::kNone;
  std::uint64_t body_limit = 0;              // 0: the server's default for the policy
  std::function<Response(RequestContext&)> handle;  // kNone / kBuffered
  // kStreamed: checks auth and headers and opens the sink, or returns the refusal.
  std::function<std::variant<Response, std::unique_ptr<BodySink>>(RequestContext&)> open;
  std::vector<std::string> segments;         // the pattern split once at add() (hot path)
};

class Router {
 public:
  void add(Route route);
  // The route for (method, decoded path); HEAD matches GET routes. On a miss, `path_exists`
  // tells 405 (another method would match) from 404.
  const Route* match(http::verb method, const std::string& path, std::vector<std::string>& params,
                     bool& path_exists) const;
  const std::vector<Route>& routes() const { return routes_; }

 private:
  std::vector<Route> routes_;
};

// All API v1 routes (routes.cpp).
void registerApiRoutes(Router& router);

// The response to a request for the web client (GET outside /api/), confined to the web root.
Response serveStatic(RequestContext& context);

// Applied to every response: CORS, gzip of JSON, keep-alive, Server header; HEAD loses its body.
void finalizeResponse(ServerContext& server, const http::request_header<>& request, Response& res);

}  // namespace patina::server
