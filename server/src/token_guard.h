// What the server keeps in memory about tokens between requests (DESIGN.md "Staff and admin"):
//  - last use, coalesced: a request with a token writes tokens.last_used_ms at most once per
//    `touch_interval_ms` per token (not a write per request);
//  - revocations, for sessions that outlive a request (WebSockets): the ids revoked through this
//    server at once, and the catalog's revoked ids re-read at most once per `refresh_interval_ms`
//    so a revocation through another server sharing the catalog reaches this one as well;
//  - sign-in sessions ended (logout) through this server, until they would have expired, so the
//    WebSockets they opened close (a logout through another server reaches them at the session's
//    expiry or its token's revocation).
// Thread-safe; the catalog is only read or written outside the guard's lock.
#pragma once

#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>

#include "patina/catalog/catalog.h"

namespace patina::server {

class TokenGuard {
 public:
  TokenGuard(catalog::Catalog& catalog, std::int64_t touch_interval_ms, std::int64_t refresh_interval_ms);

  // A request authenticated with `token` at `now_ms`: records its use when the last recorded
  // one is older than the touch interval (a failed write is logged, never refused).
  void noteUse(const catalog::Token& token, std::int64_t now_ms);
  // Token `id` was revoked through this server.
  void noteRevoked(std::int64_t id);
  // Why an open session of `token` must end at `now_ms` ("token revoked", "token expired"), or
  // nullopt while it may go on.
  std::optional<std::string> refusal(const catalog::Token& token, std::int64_t now_ms);
  // Session `session` was ended through this server at `now_ms` (logout).
  void noteSessionEnded(const catalog::Session& session, std::int64_t now_ms);
  // Why an open session authenticated by sign-in session `session` must end at `now_ms` ("signed
  // out", "session expired"), or nullopt while it may go on. Its token is checked by refusal().
  std::optional<std::string> sessionRefusal(const catalog::Session& session, std::int64_t now_ms);

 private:
  catalog::Catalog& catalog_;
  const std::int64_t touch_interval_ms_;
  const std::int64_t refresh_interval_ms_;
  std::mutex mutex_;
  std::map<std::int64_t, std::int64_t> touched_ms_;  // token id -> last use written
  std::set<std::int64_t> revoked_;
  std::map<std::int64_t, std::int64_t> ended_sessions_;  // session id -> its expiry
  std::int64_t next_refresh_ms_ = 0;
  bool refreshing_ = false;
};

}  // namespace patina::server
