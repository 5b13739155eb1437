// The web client's files (--web DIR), confined to the web root: a path that is not a plain
// relative path of ordinary segments ("..", ".", NUL, backslash, empty segments after
// decoding) is refused, and the resolved file must still lie under the canonical root
// (symlinks pointing out are refused too). SPA routes (/view/{id}, /upload, /compare) get
// index.html, or upload.html / compare.html when the bundle has them.
#include <fstream>
#include <sstream>

#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace fs = std::filesystem;

namespace {

bool isInside(const fs::path& root, const fs::path& file) {
  auto r = root.begin(), f = file.begin();
  for (; r != root.end(); ++r, ++f) {
    if (f == file.end() || *r != *f) return false;
  }
  return true;
}

}  // namespace

Response serveStatic(RequestContext& ctx) {
  const fs::path& root = ctx.server.web_root;
  if (ctx.header.method() != http::verb::get && ctx.header.method() != http::verb::head) {
    return jsonError(http::status::method_not_allowed, "invalid_argument", "the web client is read-only");
  }
  const std::string& path = ctx.path;  // decoded
  std::string relative;
  if (path == "/" || path == "/upload" || path == "/compare" || path.starts_with("/view/")) {
    // a page's own entry when the bundle has one (upload.html, compare.html), else the SPA's index
    std::string page = path == "/upload" ? "upload.html" : path == "/compare" ? "compare.html" : "";
    relative = !page.empty() && !root.empty() && fs::exists(root / page) ? page : "index.html";
  } else {
    relative = path.substr(1);
  }
  if (relative.find('\0') != std::string::npos || relative.find('\\') != std::string::npos) {
    return jsonError(http::status::bad_request, "invalid_argument", "path is not allowed");
  }
  fs::path rel(relative);
  if (rel.is_absolute()) return jsonError(http::status::bad_request, "invalid_argument", "path is not allowed");
  for (const auto& part : rel) {
    std::string s = part.string();
    if (s == ".." || s == "." || s.empty()) {
      return jsonError(http::status::bad_request, "invalid_argument", "path is not allowed");
    }
  }
  if (root.empty()) return jsonError(http::status::not_found, "not_found", "the web client is not installed");
  std::error_code ec;
  fs::path file = fs::weakly_canonical(root / rel, ec);
  if (ec || !isInside(root, file)) {
    return jsonError(http::status::bad_request, "invalid_argument", "path is not allowed");
  }
  if (fs::is_directory(file, ec)) file /= "index.html";
  if (!fs::is_regular_file(file, ec)) return jsonError(http::status::not_found, "not_found", "no such file");
  std::ifstream in(file, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  std::string body = bytes.str();
  std::string etag = "\"" + catalog::sha256Hex(body).substr(0, 40) + "\"";
  Response res{http::status::ok, 11};
  res.set(http::field::etag, etag);
  res.set(http::field::content_type, mimeTypeFor(file.string()));
  bool hashed_asset = relative.starts_with("assets/");
  res.set(http::field::cache_control, hashed_asset ? "public, max-age=31536000, immutable" : "no-cache");
  res.set("X-Content-Type-Options", "nosniff");
  if (etagMatches(ctx.header[http::field::if_none_match], etag)) {
    res.result(http::status::not_modified);
    return res;
  }
  res.body() = std::move(body);
  return res;
}

}  // namespace patina::server
