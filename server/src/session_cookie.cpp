// Session and CSRF cookies, the same-origin check, the client address (session_cookie.h).
#include "session_cookie.h"

#include <boost/beast/core/string.hpp>

namespace patina::server {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string cookie(std::string_view name, const std::string& value, bool http_only, bool secure, bool expire) {
  std::string out(name);
  out += "=" + value + "; Path=/; SameSite=Strict";
  if (http_only) out += "; HttpOnly";
  if (secure) out += "; Secure";
  if (expire) out += "; Max-Age=0";
  return out;
}

}  // namespace

std::optional<std::string> cookieValue(std::string_view cookie_header, std::string_view name) {
  while (!cookie_header.empty()) {
    std::size_t end = cookie_header.find(';');
    std::string_view pair = trim(cookie_header.substr(0, end));
    cookie_header = end == std::string_view::npos ? std::string_view() : cookie_header.substr(end + 1);
    std::size_t eq = pair.find('=');
    if (eq == std::string_view::npos || trim(pair.substr(0, eq)) != name) continue;
    std::string_view value = trim(pair.substr(eq + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"') value = value.substr(1, value.size() - 2);
    if (value.empty()) return std::nullopt;
    return std::string(value);
  }
  return std::nullopt;
}

std::string sessionSetCookie(const std::string& secret, bool secure) {
  return cookie(kSessionCookie, secret, true, secure, false);
}
std::string csrfSetCookie(const std::string& csrf, bool secure) {
  return cookie(kCsrfCookie, csrf, false, secure, false);
}
std::string clearSessionCookie(bool secure) { return cookie(kSessionCookie, "", true, secure, true); }
std::string clearCsrfCookie(bool secure) { return cookie(kCsrfCookie, "", false, secure, true); }

bool isSameOrigin(const http::request_header<>& header, bool trust_proxy, const std::string& allowed_origin) {
  auto found = header.find(http::field::origin);
  if (found == header.end()) return true;
  std::string_view origin = trim(found->value());
  if (!allowed_origin.empty() && allowed_origin != "*" && origin == allowed_origin) return true;
  std::size_t scheme = origin.find("://");
  if (scheme == std::string_view::npos) return false;  // "null" and other opaque origins
  std::string_view authority = origin.substr(scheme + 3);
  std::string_view host = header[http::field::host];
  if (trust_proxy) {
    std::string_view forwarded = header["X-Forwarded-Host"];
    if (!forwarded.empty()) host = trim(forwarded.substr(0, forwarded.find(',')));
  }
  return !authority.empty() && boost::beast::iequals(authority, trim(host));
}

std::string clientAddress(const http::request_header<>& header, bool trust_proxy, const std::string& peer) {
  if (!trust_proxy) return peer;
  std::string_view forwarded = header["X-Forwarded-For"];
  std::size_t comma = forwarded.rfind(',');
  std::string_view last = trim(comma == std::string_view::npos ? forwarded : forwarded.substr(comma + 1));
  return last.empty() ? peer : std::string(last);
}

bool cameOverTls(const http::request_header<>& header, bool trust_proxy) {
  if (!trust_proxy) return false;
  std::string_view proto = header["X-Forwarded-Proto"];
  return boost::beast::iequals(trim(proto.substr(0, proto.find(','))), "https");
}

}  // namespace patina::server
