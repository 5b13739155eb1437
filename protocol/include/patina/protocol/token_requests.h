// The request bodies of the token and sign-in routes (openapi.yaml, DESIGN.md "Staff and admin"):
//
//   POST /api/tokens   {"role": "viewer"|"staff"|"admin", "label": "Reading room", "expires"?: 1767225600000}
//   POST /api/session  {"token": "pt_..."}   (`session.token: must be a non-empty string`)
//
// Safe for untrusted input, never throws: unknown members are refused (`token.owner: unknown
// field`), and each member names its path (`token.role: must be one of viewer, staff, admin`,
// `token.label: must have 1 to 200 characters`, `token.expires: must be a positive integer (ms
// since the epoch)`). Whether `expires` lies in the future is the server's check (its clock).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

inline constexpr std::size_t kTokenLabelMaxChars = 200;

struct TokenCreateRequest {
  std::string role;   // "viewer" | "staff" | "admin"
  std::string label;  // 1 to 200 characters, no control characters
  std::optional<std::int64_t> expires_ms;

  static StatusOr<TokenCreateRequest> fromJson(const nlohmann::json& body, const std::string& path = "token");
};

// A sign-in: the token to exchange for a session cookie (at most 1024 characters).
struct SessionCreateRequest {
  std::string token;

  static StatusOr<SessionCreateRequest> fromJson(const nlohmann::json& body, const std::string& path = "session");
};

}  // namespace patina::protocol
