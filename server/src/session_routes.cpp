// Sign-in for the web pages (DESIGN.md "Staff and admin"; the cookies: session_cookie.h):
//   POST   /api/session   {"token"} -> 204, Set-Cookie patina_session (HttpOnly) and patina_csrf
//   GET    /api/session   who am I: {"id","label","role","expires","tokenExpires","via"}, or 401
//   DELETE /api/session   logout -> 204: the session ends, both cookies are cleared
// HttpSession authenticates a request by the cookie (and checks CSRF and Origin) before any route
// runs; these routes only start, describe and end sessions.
#include <algorithm>

#include <nlohmann/json.hpp>

#include "patina/catalog/catalog_errors.h"
#include "patina/protocol/token_requests.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"
#include "session_cookie.h"

namespace patina::server {

namespace {

json optionalMs(const std::optional<std::int64_t>& ms) { return ms ? json(*ms) : json(nullptr); }

Response signIn(RequestContext& ctx) {
  const ServerOptions& options = ctx.server.options;
  if (!isSameOrigin(ctx.header, options.trust_proxy, options.cors_origin)) {
    return jsonError(
        http::status::forbidden, "forbidden",
        "sign-in from another origin is refused (Origin: " + std::string(ctx.header[http::field::origin]) + ")");
  }
  PATINA_JSON_BODY(json body, ctx);
  PATINA_TRY_HTTP(auto request, protocol::SessionCreateRequest::fromJson(body));
  auto token = ctx.server.catalog->authenticate(request.token);
  if (!token.isOk()) {
    if (catalog::isUnavailable(token.status())) return jsonError(token.status());
    return jsonError(http::status::unauthorized, "unauthorized", "unknown token");
  }
  const std::int64_t now = ctx.server.catalog->nowMs();
  if (auto refused = token->refusalAt(now)) return jsonError(http::status::unauthorized, "unauthorized", *refused);
  ctx.token = *token;  // the audit row names who signed in
  std::int64_t expires = now + options.session_ms;
  if (token->expires_ms) expires = std::min(expires, *token->expires_ms);
  PATINA_TRY_HTTP(auto created, ctx.server.catalog->createSession(token->id, expires));
  ctx.server.tokens->noteUse(*token, now);
  Response res{http::status::no_content, 11};
  res.insert(http::field::set_cookie, sessionSetCookie(created.secret, ctx.secure));
  res.insert(http::field::set_cookie, csrfSetCookie(created.csrf, ctx.secure));
  res.set(http::field::cache_control, "no-store");
  return res;
}

Response whoAmI(RequestContext& ctx) {
  if (!ctx.token) return jsonError(http::status::unauthorized, "unauthorized", "not signed in");
  const catalog::Token& t = *ctx.token;
  json out = {{"id", t.id},
              {"label", t.label},
              {"role", catalog::roleName(t.role)},
              {"expires", ctx.session ? json(ctx.session->expires_ms) : optionalMs(t.expires_ms)},
              {"tokenExpires", optionalMs(t.expires_ms)},
              {"via", ctx.session ? "cookie" : "bearer"}};
  Response res = jsonResponse(http::status::ok, out);
  res.set(http::field::cache_control, "no-store");
  return res;
}

Response signOut(RequestContext& ctx) {
  if (!ctx.session_secret.empty()) {
    if (Status ended = ctx.server.catalog->endSession(ctx.session_secret); !ended.isOk()) return jsonError(ended);
    if (ctx.session) ctx.server.tokens->noteSessionEnded(*ctx.session, ctx.server.catalog->nowMs());
  }
  Response res{http::status::no_content, 11};
  res.insert(http::field::set_cookie, clearSessionCookie(ctx.secure));
  res.insert(http::field::set_cookie, clearCsrfCookie(ctx.secure));
  res.set(http::field::cache_control, "no-store");
  return res;
}

}  // namespace

void registerSessionRoutes(Router& router) {
  using http::verb;
  router.add(buffered(verb::post, "/api/session", signIn));
  router.add(bodiless(verb::get, "/api/session", whoAmI));
  router.add(bodiless(verb::delete_, "/api/session", signOut));
}

}  // namespace patina::server
