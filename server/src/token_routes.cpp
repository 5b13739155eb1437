// Token lifecycle and the audit log (DESIGN.md "Staff and admin"), admin only:
//   GET    /api/tokens          every token (never a secret)
//   POST   /api/tokens          {"role","label","expires"?} -> 201 {"id","token",...}: the secret, shown once
//   DELETE /api/tokens/{tid}    revoke -> 204; the next request with it is 401, its WebSockets close
//   GET    /api/audit?limit&before   the audit log, newest first (rows are written by HttpSession)
#include <nlohmann/json.hpp>

#include "patina/protocol/token_requests.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"
#include "token_guard.h"

namespace patina::server {

namespace {

json optionalMs(const std::optional<std::int64_t>& ms) { return ms ? json(*ms) : json(nullptr); }

json tokenJson(const catalog::Token& t) {
  return {{"id", t.id},
          {"label", t.label},
          {"role", catalog::roleName(t.role)},
          {"created", t.created_ms},
          {"lastUsed", optionalMs(t.last_used_ms)},
          {"expires", optionalMs(t.expires_ms)},
          {"revoked", optionalMs(t.revoked_ms)}};
}

Response listTokens(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kAdmin));
  PATINA_TRY_HTTP(auto tokens, ctx.server.catalog->listTokens());
  json out = json::array();
  for (const catalog::Token& t : tokens) out.push_back(tokenJson(t));
  return jsonResponse(http::status::ok, out);
}

Response createToken(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kAdmin));
  PATINA_JSON_BODY(json body, ctx);
  PATINA_TRY_HTTP(auto request, protocol::TokenCreateRequest::fromJson(body));
  if (request.expires_ms && *request.expires_ms <= ctx.server.catalog->nowMs()) {
    return jsonError(http::status::bad_request, "invalid_argument", "token.expires: must lie in the future");
  }
  PATINA_TRY_HTTP(auto created, ctx.server.catalog->createToken(*catalog::parseRole(request.role), request.label,
                                                                request.expires_ms));
  json out = tokenJson(created.second);
  out["token"] = created.first;
  Response res = jsonResponse(http::status::created, out);
  res.set(http::field::cache_control, "no-store");
  return res;
}

Response revokeToken(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kAdmin));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "token"));
  PATINA_TRY_HTTP(auto token, ctx.server.catalog->revokeToken(id));
  ctx.server.tokens->noteRevoked(token.id);
  return Response{http::status::no_content, 11};
}

Response listAudit(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kAdmin));
  auto number = [&](const char* name, std::int64_t fallback, std::int64_t max) -> StatusOr<std::int64_t> {
    auto it = ctx.query.find(name);
    if (it == ctx.query.end()) return fallback;
    std::int64_t v = 0;
    for (char c : it->second) {
      if (c < '0' || c > '9' || v > max) v = -1;
      if (v < 0) break;
      v = v * 10 + (c - '0');
    }
    if (it->second.empty() || v < 1 || v > max) {
      return protocol::invalidArgument(std::string("query ") + name + ": must be an integer from 1 to " +
                                       std::to_string(max));
    }
    return v;
  };
  PATINA_TRY_HTTP(std::int64_t limit, number("limit", 100, 1000));
  PATINA_TRY_HTTP(std::int64_t before, number("before", std::numeric_limits<std::int64_t>::max() / 10,
                                              std::numeric_limits<std::int64_t>::max() / 10));
  PATINA_TRY_HTTP(auto rows, ctx.server.catalog->listAudit(static_cast<int>(limit), before));
  json out = json::array();
  for (const catalog::AuditEntry& a : rows) {
    out.push_back({{"id", a.id},
                   {"at", a.at_ms},
                   {"token", a.token_id ? json(a.token_label) : json("anonymous")},
                   {"tokenId", optionalMs(a.token_id)},
                   {"method", a.method},
                   {"route", a.route},
                   {"target", a.target},
                   {"status", a.status},
                   {"client", a.client}});
  }
  return jsonResponse(http::status::ok, out);
}

}  // namespace

void registerTokenRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/tokens", listTokens));
  router.add(buffered(verb::post, "/api/tokens", createToken));
  router.add(bodiless(verb::delete_, "/api/tokens/{tid}", revokeToken));
  router.add(bodiless(verb::get, "/api/audit", listAudit));
}

}  // namespace patina::server
