// The web pages' sign-in (DESIGN.md "Staff and admin"): a token exchanged (POST /api/session) for
// a server-side session held in the catalog, named by the HttpOnly cookie `patina_session`, with
// a CSRF token in the readable cookie `patina_csrf` that cookie-authenticated writes echo as
// X-CSRF-Token (double submit, checked against the session's stored hash, not against the cookie
// alone). Both cookies are SameSite=Strict, Path=/, and Secure when the request came over TLS.
// Cookie-authenticated writes and WebSocket upgrades from another origin are refused as well.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "http_util.h"

namespace patina::server {

inline constexpr std::string_view kSessionCookie = "patina_session";
inline constexpr std::string_view kCsrfCookie = "patina_csrf";
inline constexpr std::string_view kCsrfHeader = "X-CSRF-Token";

// The value of cookie `name` in a Cookie header ("a=1; b=2", RFC 6265 §5.4), or nullopt. Safe for
// untrusted input.
std::optional<std::string> cookieValue(std::string_view cookie_header, std::string_view name);

// The Set-Cookie values that start a session: the HttpOnly session cookie and the CSRF cookie.
std::string sessionSetCookie(const std::string& secret, bool secure);
std::string csrfSetCookie(const std::string& csrf, bool secure);
// The Set-Cookie values that end them (empty, Max-Age=0).
std::string clearSessionCookie(bool secure);
std::string clearCsrfCookie(bool secure);

// Whether an Origin header names this server: its host[:port] equals the request's Host (the
// proxy's X-Forwarded-Host when `trust_proxy`), or it is exactly `allowed_origin` (the --cors
// origin, unless "*" or ""). An absent Origin counts as the same origin (non-browser clients,
// same-origin GETs); "null" does not.
bool isSameOrigin(const http::request_header<>& header, bool trust_proxy, const std::string& allowed_origin);

// The client's address: with `trust_proxy`, the last address of X-Forwarded-For (the one the
// proxy itself saw) when there is one; otherwise `peer`.
std::string clientAddress(const http::request_header<>& header, bool trust_proxy, const std::string& peer);
// Whether the request came over TLS: a trusted proxy's X-Forwarded-Proto is https.
bool cameOverTls(const http::request_header<>& header, bool trust_proxy);

}  // namespace patina::server
