// TokenGuard: coalesced last-use writes and the revocations open sessions check (token_guard.h).
#include "token_guard.h"

#include <iostream>

namespace patina::server {

TokenGuard::TokenGuard(catalog::Catalog& catalog, std::int64_t touch_interval_ms, std::int64_t refresh_interval_ms)
    : catalog_(catalog), touch_interval_ms_(touch_interval_ms), refresh_interval_ms_(refresh_interval_ms) {}

void TokenGuard::noteUse(const catalog::Token& token, std::int64_t now_ms) {
  {
    std::lock_guard lock(mutex_);
    auto it = touched_ms_.find(token.id);
    std::int64_t last = it != touched_ms_.end() ? it->second : token.last_used_ms.value_or(0);
    if (now_ms - last < touch_interval_ms_) return;
    touched_ms_[token.id] = now_ms;
  }
  protocol::Status st = catalog_.touchToken(token.id, now_ms);
  if (!st.isOk()) std::cerr << "patina-server: cannot record use of token " << token.id << ": " << st.message() << "\n";
}

void TokenGuard::noteRevoked(std::int64_t id) {
  std::lock_guard lock(mutex_);
  revoked_.insert(id);
}

void TokenGuard::noteSessionEnded(const catalog::Session& session, std::int64_t now_ms) {
  std::lock_guard lock(mutex_);
  // Forget the ones that would have ended by now anyway: the map holds live sessions only.
  for (auto it = ended_sessions_.begin(); it != ended_sessions_.end();) {
    it = it->second <= now_ms ? ended_sessions_.erase(it) : std::next(it);
  }
  if (session.expires_ms > now_ms) ended_sessions_[session.id] = session.expires_ms;
}

std::optional<std::string> TokenGuard::sessionRefusal(const catalog::Session& session, std::int64_t now_ms) {
  if (now_ms >= session.expires_ms) return std::string("session expired");
  std::lock_guard lock(mutex_);
  if (ended_sessions_.count(session.id)) return std::string("signed out");
  return std::nullopt;
}

std::optional<std::string> TokenGuard::refusal(const catalog::Token& token, std::int64_t now_ms) {
  if (auto refused = token.refusalAt(now_ms)) return refused;
  bool refresh = false;
  {
    std::lock_guard lock(mutex_);
    if (revoked_.count(token.id)) return std::string("token revoked");
    if (!refreshing_ && now_ms >= next_refresh_ms_) {
      refreshing_ = true;
      refresh = true;
    }
  }
  if (!refresh) return std::nullopt;
  // One caller at a time re-reads the catalog; the others go on with what is known.
  auto tokens = catalog_.listTokens();
  std::lock_guard lock(mutex_);
  refreshing_ = false;
  next_refresh_ms_ = now_ms + refresh_interval_ms_;
  if (!tokens.isOk()) return std::nullopt;  // the catalog is away: keep what is known
  for (const catalog::Token& t : *tokens) {
    if (t.revoked_ms) revoked_.insert(t.id);
  }
  if (revoked_.count(token.id)) return std::string("token revoked");
  return std::nullopt;
}

}  // namespace patina::server
