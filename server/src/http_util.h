// HTTP helpers shared by the routes and sessions: JSON error bodies, status mapping, ETags,
// Range parsing, gzip, percent-decoding, query strings, MIME types. Everything here that takes
// request bytes is safe for untrusted input.
#pragma once

#include <boost/beast/http.hpp>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::server {

namespace http = boost::beast::http;
using Response = http::response<http::string_body>;

// The HTTP status for a Status class (invalid_argument 400, not_found 404, ...).
http::status httpStatusFor(protocol::StatusCode code);

// `{"error":{"code":"<code>","message":"<message>"}}` with the given status.
Response jsonError(http::status status, std::string_view code, std::string_view message);
// True when `status` reports a full disk (the blob store's ENOSPC / EDQUOT, SQLite's SQLITE_FULL):
// jsonError answers it 507 Insufficient Storage, whatever its class.
bool isOutOfSpace(const protocol::Status& status);
// The Status's class mapped by httpStatusFor(); a catalog that cannot reach its database
// (catalog::isUnavailable) answers 503 {"code":"unavailable"} with Retry-After:
// kCatalogRetryAfterSeconds instead.
Response jsonError(const protocol::Status& status);
inline constexpr int kCatalogRetryAfterSeconds = 1;
Response jsonResponse(http::status status, const nlohmann::json& body);

// Percent-decodes a URL path or query component; nullopt on a malformed escape or a NUL byte.
std::optional<std::string> percentDecode(std::string_view text, bool plus_is_space);

// Splits "a=1&b=2" into decoded pairs (later keys win); malformed pairs are skipped.
std::map<std::string, std::string> parseQuery(std::string_view query);

// True when no array or object in the JSON text `text` nests deeper than `max_depth` levels
// (strings skipped, escapes honoured). Checked before parsing untrusted JSON: a document nested
// tens of thousands of levels deep would exhaust the stack of code that walks it recursively.
// Text that is not JSON may pass; the parser then refuses it.
bool jsonDepthWithin(std::string_view text, std::size_t max_depth);

// True for a well-formed UTF-8 string (no overlongs, no surrogates).
bool isValidUtf8(std::string_view text);

// The strong ETag for content whose SHA-256 is `sha256_hex`: "\"<hex>\"".
std::string strongEtag(std::string_view sha256_hex);
// True when an If-None-Match header value matches `etag` (list or "*"; weak prefixes ignored).
bool etagMatches(std::string_view if_none_match, std::string_view etag);

// A single byte range resolved against a length: [first, last] inclusive.
struct ByteRange {
  std::uint64_t first = 0;
  std::uint64_t last = 0;
};
enum class RangeResult { kNone, kSatisfiable, kUnsatisfiable };
// Parses "bytes=a-b", "bytes=a-", "bytes=-n" (one range; a multi-range request is served whole).
RangeResult parseRange(std::string_view header, std::uint64_t length, ByteRange& out);

// gzip (RFC 1952) of `data` at zlib level 6; empty on failure.
std::string gzipCompress(std::string_view data);
// True when Accept-Encoding allows gzip.
bool acceptsGzip(std::string_view accept_encoding);

// Content type by file extension (".js" -> "text/javascript; charset=utf-8", ...).
std::string_view mimeTypeFor(std::string_view path);

// Parses a positive decimal integer id that fits in int64 (no sign, no leading junk).
std::optional<std::int64_t> parseId(std::string_view text);

}  // namespace patina::server
