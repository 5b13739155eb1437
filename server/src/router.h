// The route table: method + path pattern ("/api/models/{id}/mesh") -> handler, with the body
// policy of each route (none, buffered JSON under a limit, or streamed to a BodySink). The
// session matches a route from the request header alone, so it can refuse (401/403/404/413/415)
// before reading a single body byte.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <variant>
#include <vector>

#include "request_context.h"

namespace patina::server {

enum class BodyPolicy { kNone, kBuffered, kStreamed };

using Handler = std::function<Response(RequestContext&)>;
// kStreamed: checks auth and headers and opens the sink, or returns the refusal.
using SinkOpener = std::function<std::variant<Response, std::unique_ptr<BodySink>>(RequestContext&)>;

struct Route {
  http::verb method;
  std::string pattern;
  BodyPolicy body = BodyPolicy::kNone;
  std::uint64_t body_limit = 0;       // 0: the server's default for the policy
  bool heavy = false;                 // rate limited (RateLimiter; routes.cpp lists them)
  Handler handle;                     // kNone / kBuffered
  SinkOpener open;                    // kStreamed
  std::vector<std::string> segments;  // the pattern split once at add() (hot path)
};

// A route without a body, one whose JSON body is buffered, one whose body streams to a sink.
Route bodiless(http::verb method, std::string pattern, Handler handle);
Route buffered(http::verb method, std::string pattern, Handler handle);
Route streamed(http::verb method, std::string pattern, SinkOpener open);

class Router {
 public:
  void add(Route route);
  // The route for (method, decoded path); HEAD matches GET routes. On a miss, `path_exists`
  // tells 405 (another method would match) from 404.
  const Route* match(http::verb method, const std::string& path, std::vector<std::string>& params,
                     bool& path_exists) const;
  const std::vector<Route>& routes() const { return routes_; }
  // The route registered for exactly (method, pattern), or nullptr.
  Route* find(http::verb method, const std::string& pattern);

 private:
  std::vector<Route> routes_;
};

}  // namespace patina::server
