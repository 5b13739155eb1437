#include "http_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/websocket.hpp>

#include <sys/sendfile.h>

#include <array>
#include <cerrno>
#include <cstring>
#include <iostream>
#include <limits>

#include "error_boundary.h"
#include "patina/catalog/catalog_errors.h"
#include "server_context.h"
#include "session_cookie.h"
#include "websocket_session.h"

namespace patina::server {

namespace beast = boost::beast;
namespace net = boost::asio;
namespace websocket = beast::websocket;
using net::ip::tcp;

namespace {

// The credentials of an `Authorization: Bearer <token>` header. The scheme is case-insensitive
// and may be followed by more than one space (RFC 9110 §11.1, §11.4); nullopt when the header
// names another scheme or no token.
std::optional<std::string> bearerToken(std::string_view header) {
  constexpr std::string_view kScheme = "bearer";
  if (header.size() <= kScheme.size() || !beast::iequals(header.substr(0, kScheme.size()), kScheme) ||
      header[kScheme.size()] != ' ') {
    return std::nullopt;
  }
  std::string_view rest = header.substr(kScheme.size());
  while (!rest.empty() && rest.front() == ' ') rest.remove_prefix(1);
  while (!rest.empty() && (rest.back() == ' ' || rest.back() == '\t')) rest.remove_suffix(1);
  if (rest.empty()) return std::nullopt;
  return std::string(rest);
}

// A body the parser refused (a bad chunk size or extension, a chunk past the body): the client
// sent something that is not HTTP, as opposed to a connection that failed or went silent.
bool isMalformedBody(beast::error_code ec) {
  return ec.category() == beast::http::make_error_code(http::error::bad_chunk).category() &&
         ec != http::error::partial_message && ec != http::error::end_of_stream && ec != http::error::body_limit &&
         ec != http::error::need_buffer;
}

}  // namespace

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == websocket::error::closed || ec == http::error::end_of_stream ||
      ec == net::error::eof || ec == net::error::connection_reset || ec == net::error::broken_pipe ||
      ec == beast::error::timeout) {
    return;
  }
  std::cerr << "patina-server: " << what << ": " << ec.message() << "\n";
}

HttpSession::HttpSession(tcp::socket&& socket, ServerContext& server, bool reject)
    : stream_(std::move(socket)), server_(server), reject_(reject), send_timer_(stream_.get_executor()) {}

HttpSession::~HttpSession() {
  if (sink_) sink_->abort();
  if (server_.jobs) server_.jobs->requestTrim();
  --server_.connections;
  if (session_id_ != 0) {
    std::lock_guard lock(server_.sessions_mutex);
    server_.idle_closers.erase(session_id_);
  }
}

void HttpSession::run() {
  net::dispatch(stream_.get_executor(), [self = shared_from_this()] {
    if (self->reject_) {
      self->respond(jsonError(http::status::service_unavailable, "resource_exhausted", "too many connections"), true);
      return;
    }
    {
      std::lock_guard lock(self->server_.sessions_mutex);
      self->session_id_ = self->server_.next_session++;
      std::weak_ptr<HttpSession> weak = self;
      auto executor = self->stream_.get_executor();
      self->server_.idle_closers[self->session_id_] = [weak, executor] {
        net::post(executor, [weak] {
          if (auto s = weak.lock()) s->closeIfIdle();
        });
      };
    }
    self->doWaitForRequest();
  });
}

void HttpSession::closeIfIdle() {
  if (idle_) {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
    stream_.socket().close(ec);
  }
}

// Phase 1: wait (idle timeout) for the first byte of the next request.
void HttpSession::doWaitForRequest() {
  ctx_.reset();
  route_ = nullptr;
  audited_ = false;
  sink_.reset();
  if (server_.shutting_down) return doClose();
  if (buffer_.size() > 0) return doReadHeader();
  idle_ = true;
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.idle_timeout_ms));
  stream_.async_read_some(buffer_.prepare(4096),
                          beast::bind_front_handler(&HttpSession::onWaitForRequest, shared_from_this()));
}

void HttpSession::onWaitForRequest(beast::error_code ec, std::size_t n) {
  idle_ = false;
  if (ec) return doClose();
  buffer_.commit(n);
  doReadHeader();
}

// Phase 2: the whole header within the header timeout and size limit (slowloris).
void HttpSession::doReadHeader() {
  header_parser_.emplace();
  header_parser_->header_limit(static_cast<std::uint32_t>(server_.options.limits.header_bytes));
  header_parser_->eager(false);
  header_parser_->body_limit(std::numeric_limits<std::uint64_t>::max());  // per route, later
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.header_timeout_ms));
  http::async_read_header(stream_, buffer_, *header_parser_,
                          beast::bind_front_handler(&HttpSession::onReadHeader, shared_from_this()));
}

bool HttpSession::requestHasBody() const {
  const auto& h = header_parser_->get();
  if (header_parser_->chunked()) return true;
  auto length = header_parser_->content_length();
  return length && *length > 0 && !h[http::field::content_length].empty();
}

void HttpSession::onReadHeader(beast::error_code ec, std::size_t) {
  if (ec == http::error::end_of_stream) return doClose();
  if (ec == http::error::header_limit) {
    return respond(
        jsonError(http::status::request_header_fields_too_large, "resource_exhausted",
                  "request header exceeds " + std::to_string(server_.options.limits.header_bytes) + " bytes"),
        true);
  }
  if (ec == beast::error::timeout) {
    // tcp_stream has already closed the socket: a slow header (slowloris) just loses it.
    return doClose();
  }
  if (ec) {
    if (ec == net::error::eof || ec == net::error::connection_reset || ec == net::error::operation_aborted) {
      return doClose();
    }
    return respond(jsonError(http::status::bad_request, "invalid_argument", "malformed request: " + ec.message()),
                   true);
  }
  dispatch();
}

void HttpSession::dispatch() {
  const auto& header = header_parser_->get();
  keep_alive_ = header_parser_->keep_alive();
  std::string_view target(header.target().data(), header.target().size());
  std::size_t q = target.find('?');
  std::string_view raw_path = target.substr(0, q);
  std::string_view raw_query = q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
  bool has_body = requestHasBody();
  auto path = percentDecode(raw_path, false);
  if (!path || path->empty() || (*path)[0] != '/' || !isValidUtf8(*path)) {
    return respond(jsonError(http::status::bad_request, "invalid_argument", "request target is not a valid path"),
                   true);
  }
  // No dot segments anywhere (raw or percent-encoded): no route or file is reached through them.
  for (std::size_t i = 0; i <= path->size();) {
    std::size_t j = path->find('/', i);
    if (j == std::string::npos) j = path->size();
    std::string_view segment(path->data() + i, j - i);
    if (segment == "." || segment == ".." || segment.find('\\') != std::string_view::npos) {
      return respond(jsonError(http::status::bad_request, "invalid_argument", "path is not allowed"), has_body);
    }
    i = j + 1;
  }
  // The hot path: a GET for an immutable URL answered before is written from the cache, with
  // no request context, route handler, catalog lookup, serialization or body copy.
  bool cacheable = false, gzip = false;
  if (isPlainImmutableGet(has_body) && raw_path.starts_with("/api/models/")) {
    bool path_exists = false;
    std::vector<std::string> params;
    const Route* route = server_.router.match(header.method(), *path, params, path_exists);
    cacheable = route != nullptr && (route == server_.index_route || route == server_.chunk_route);
    if (cacheable) {
      gzip = acceptsGzip(header[http::field::accept_encoding]);
      if (auto entry = server_.responses->find(*path, gzip)) return writeCached(std::move(entry));
    }
  }
  ctx_ = std::make_unique<RequestContext>(
      RequestContext{server_, header, *path, parseQuery(raw_query), {}, {}, {}, {}, {}, {}, false, {}});

  // Who the client is, and whether it came over TLS (a trusted proxy's X-Forwarded-* headers).
  {
    beast::error_code ec;
    auto remote = stream_.socket().remote_endpoint(ec);
    ctx_->client = clientAddress(header, server_.options.trust_proxy, ec ? "unknown" : remote.address().to_string());
    ctx_->secure = cameOverTls(header, server_.options.trust_proxy);
  }
  const bool is_ws = *path == "/api/ws" && websocket::is_upgrade(header);
  std::optional<std::string> ws_refusal;
  // Authentication: a bearer token, when given, must be known; else the sign-in session cookie.
  auto auth = header[http::field::authorization];
  std::string secret;
  if (!auth.empty()) {
    auto bearer = bearerToken(auth);
    if (!bearer) {
      return respond(jsonError(http::status::unauthorized, "unauthorized", "Authorization must be 'Bearer <token>'"),
                     has_body);
    }
    secret = std::move(*bearer);
  } else if (*path == "/api/ws" && ctx_->query.count("token")) {
    // Tokens in URLs end up in logs and histories: refused, with the way that replaced it.
    ws_refusal = "a token in the URL is refused: send {\"type\":\"auth\",\"token\":...} as the first message";
  } else if (auto cookie =
                 path->starts_with("/api/") ? cookieValue(header[http::field::cookie], kSessionCookie) : std::nullopt) {
    // (the web client's files need no sign-in: a dead cookie must not stand between a visitor
    // and the sign-in page)
    if (auto refused = authenticateSession(*cookie)) return respond(std::move(*refused), has_body);
  }
  if (!secret.empty()) {
    auto token = server_.catalog->authenticate(secret);
    if (!token.isOk()) {
      if (catalog::isUnavailable(token.status())) return respond(jsonError(token.status()), has_body);
      return respond(jsonError(http::status::unauthorized, "unauthorized", "unknown token"), has_body);
    }
    std::int64_t now = server_.catalog->nowMs();
    if (auto refused = token->refusalAt(now)) {
      return respond(jsonError(http::status::unauthorized, "unauthorized", *refused), has_body);
    }
    ctx_->token = *token;
    server_.tokens->noteUse(*token, now);
  }

  if (is_ws) {
    stream_.expires_never();
    {
      std::lock_guard lock(server_.sessions_mutex);
      server_.idle_closers.erase(session_id_);
      session_id_ = 0;
    }
    auto ws = std::make_shared<WebSocketSession>(std::move(stream_), server_,
                                                 WebSocketSession::Auth{ctx_->token, ctx_->session, ws_refusal});
    ws->run(header_parser_->release(), std::move(buffer_));
    return;
  }

  // CORS preflight.
  if (header.method() == http::verb::options && !header["Access-Control-Request-Method"].empty()) {
    Response res{http::status::no_content, 11};
    if (!server_.options.cors_origin.empty()) {
      res.set(http::field::access_control_allow_methods, "GET, HEAD, POST, PUT, PATCH, DELETE, OPTIONS");
      res.set(
          http::field::access_control_allow_headers,
          "Authorization, X-CSRF-Token, Range, Content-Type, If-Match, If-None-Match, Tus-Resumable, Upload-Length, "
          "Upload-Offset, Upload-Metadata");
      res.set(http::field::access_control_max_age, "600");
    }
    return respond(std::move(res), has_body);
  }

  if (!ctx_->path.starts_with("/api/")) {
    return respond(guarded(header.method_string(), ctx_->path, [&] { return serveStatic(*ctx_); }), has_body);
  }
  bool path_exists = false;
  route_ = server_.router.match(header.method(), ctx_->path, ctx_->params, path_exists);
  if (!route_) {
    if (path_exists) {
      return respond(jsonError(http::status::method_not_allowed, "invalid_argument",
                               std::string(header.method_string()) + " is not allowed on " + ctx_->path),
                     has_body);
    }
    return respond(jsonError(http::status::not_found, "not_found", "no route for " + ctx_->path), has_body);
  }
  // Decode the {param}s now that the route is known.
  for (std::string& p : ctx_->params) {
    auto decoded = percentDecode(p, false);
    if (!decoded) return respond(jsonError(http::status::bad_request, "invalid_argument", "bad path parameter"), true);
    p = *decoded;
  }
  // Rate limits of the heavy routes: per client address, and per token when there is one.
  if (route_->heavy && server_.limiter->enabled()) {
    std::vector<std::string> keys;
    keys.push_back("addr:" + ctx_->client);
    if (ctx_->token) keys.push_back("token:" + std::to_string(ctx_->token->id));
    if (int wait_s = server_.limiter->take(keys); wait_s > 0) {
      Response res = jsonError(http::status::too_many_requests, "resource_exhausted",
                               "rate limit of " + std::string(header.method_string()) + " " + route_->pattern +
                                   " reached: retry after " + std::to_string(wait_s) + " s");
      res.set(http::field::retry_after, std::to_string(wait_s));
      return respond(std::move(res), has_body);
    }
  }

  switch (route_->body) {
    case BodyPolicy::kNone: {
      Response res = answerRoute(*route_, *ctx_);
      if (cacheable && header.method() == http::verb::get) {
        finalizeResponse(server_, header, res);
        res.keep_alive(true);
        if (res.result() == http::status::ok && !ctx_->file_body) {
          server_.responses->insert(ctx_->path, gzip, res, sharedBodyOf(res));
        }
        return respond(std::move(res), has_body, true);
      }
      return respond(std::move(res), has_body);
    }
    case BodyPolicy::kBuffered: {
      std::uint64_t limit = route_->body_limit ? route_->body_limit : server_.options.limits.json_body_bytes;
      auto length = header_parser_->content_length();
      if (length && *length > limit) {
        return respond(jsonError(http::status::payload_too_large, "resource_exhausted",
                                 "request body exceeds " + std::to_string(limit) + " bytes"),
                       true);
      }
      break;
    }
    case BodyPolicy::kStreamed: {
      auto opened = openRouteSink(*route_, *ctx_);
      if (auto* refusal = std::get_if<Response>(&opened)) return respond(std::move(*refusal), has_body);
      sink_ = std::move(std::get<std::unique_ptr<BodySink>>(opened));
      break;
    }
  }
  if (beast::iequals(header[http::field::expect], "100-continue")) return doContinue();
  startBody();
}

// A request with the session cookie `secret`: an unknown or ended session leaves it anonymous (a
// stale cookie does not break public pages); a live one authenticates it as its token, unless the
// token is revoked or expired (401), the request comes from another origin (403) or it is a write
// without the session's X-CSRF-Token (403). POST /api/session carries its own token and is exempt
// from the CSRF check (not from the Origin check). Returns the refusal, if any.
std::optional<Response> HttpSession::authenticateSession(const std::string& secret) {
  const auto& header = ctx_->header;
  ctx_->session_secret = secret;
  auto found = server_.catalog->sessionBySecret(secret);
  if (!found.isOk()) {
    if (catalog::isUnavailable(found.status())) return jsonError(found.status());
    return std::nullopt;
  }
  auto& [session, token] = *found;
  const std::int64_t now = server_.catalog->nowMs();
  if (auto refused = token.refusalAt(now)) {
    Response res = jsonError(http::status::unauthorized, "unauthorized", *refused);
    res.insert(http::field::set_cookie, clearSessionCookie(ctx_->secure));
    res.insert(http::field::set_cookie, clearCsrfCookie(ctx_->secure));
    return res;
  }
  ctx_->token = token;  // from here on the audit row names it, refused or not
  if (!isSameOrigin(header, server_.options.trust_proxy, server_.options.cors_origin)) {
    return jsonError(http::status::forbidden, "forbidden",
                     "a request with the session cookie from another origin is refused (Origin: " +
                         std::string(header[http::field::origin]) + ")");
  }
  const http::verb method = header.method();
  const bool write = method != http::verb::get && method != http::verb::head && method != http::verb::options;
  if (write && !(method == http::verb::post && ctx_->path == "/api/session")) {
    auto csrf = header[kCsrfHeader];
    if (csrf.empty()) {
      return jsonError(http::status::forbidden, "forbidden",
                       "a write authenticated by the session cookie needs the X-CSRF-Token header (the patina_csrf "
                       "cookie's value)");
    }
    if (catalog::sha256Hex(std::string_view(csrf.data(), csrf.size())) != session.csrf_sha256) {
      return jsonError(http::status::forbidden, "forbidden", "X-CSRF-Token does not match the session");
    }
  }
  ctx_->session = session;
  server_.tokens->noteUse(token, now);
  return std::nullopt;
}

void HttpSession::doContinue() {
  continue_ = std::make_shared<http::response<http::empty_body>>(http::status::continue_, 11);
  http::async_write(stream_, *continue_, beast::bind_front_handler(&HttpSession::onContinue, shared_from_this()));
}

void HttpSession::onContinue(beast::error_code ec, std::size_t) {
  continue_.reset();
  if (ec) {
    fail(ec, "write 100-continue");
    return doClose();
  }
  startBody();
}

void HttpSession::startBody() {
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.body_timeout_ms));
  if (route_->body == BodyPolicy::kBuffered) {
    std::uint64_t limit = route_->body_limit ? route_->body_limit : server_.options.limits.json_body_bytes;
    string_parser_.emplace(std::move(*header_parser_));
    string_parser_->body_limit(limit);
    if (string_parser_->is_done()) return onReadBody({}, 0);  // Content-Length: 0
    http::async_read(stream_, buffer_, *string_parser_,
                     beast::bind_front_handler(&HttpSession::onReadBody, shared_from_this()));
    return;
  }
  chunk_.resize(64 * 1024);
  stream_parser_.emplace(std::move(*header_parser_));
  stream_parser_->body_limit(server_.options.limits.upload_bytes);
  if (stream_parser_->is_done()) {  // Content-Length: 0
    Response res = finishSink(*sink_, *ctx_);
    sink_.reset();
    stream_parser_.reset();
    return respond(std::move(res), false);
  }
  doStreamBody();
}

void HttpSession::onReadBody(beast::error_code ec, std::size_t) {
  if (ec == http::error::body_limit) {
    std::uint64_t limit = route_->body_limit ? route_->body_limit : server_.options.limits.json_body_bytes;
    return respond(jsonError(http::status::payload_too_large, "resource_exhausted",
                             "request body exceeds " + std::to_string(limit) + " bytes"),
                   true);
  }
  if (isMalformedBody(ec)) {
    return respond(jsonError(http::status::bad_request, "invalid_argument", "malformed request body: " + ec.message()),
                   true);
  }
  if (ec) {
    fail(ec, "read body");
    return doClose();
  }
  ctx_->body = std::move(string_parser_->get().body());
  string_parser_.reset();
  Response res = answerRoute(*route_, *ctx_);
  respond(std::move(res), false);
}

void HttpSession::doStreamBody() {
  auto& body = stream_parser_->get().body();
  body.data = chunk_.data();
  body.size = chunk_.size();
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.body_timeout_ms));
  http::async_read_some(stream_, buffer_, *stream_parser_,
                        beast::bind_front_handler(&HttpSession::onStreamBody, shared_from_this()));
}

void HttpSession::onStreamBody(beast::error_code ec, std::size_t) {
  if (ec == http::error::need_buffer) ec = {};
  if (ec == http::error::body_limit) {
    sink_->abort();
    sink_.reset();
    return respond(
        jsonError(http::status::payload_too_large, "resource_exhausted",
                  "upload exceeds the limit of " + std::to_string(server_.options.limits.upload_bytes) + " bytes"),
        true);
  }
  if (isMalformedBody(ec)) {
    sink_->abort();
    sink_.reset();
    return respond(jsonError(http::status::bad_request, "invalid_argument", "malformed request body: " + ec.message()),
                   true);
  }
  if (ec) {
    // The client went away or stalled mid-body: nothing is published (a tus upload keeps the
    // bytes it stored, and its offset).
    sink_->abort();
    sink_.reset();
    fail(ec, "read upload");
    return doClose();
  }
  std::size_t got = chunk_.size() - stream_parser_->get().body().size;
  if (got > 0) {
    protocol::Status st = writeSink(*sink_, *ctx_, chunk_.data(), got);
    if (!st.isOk()) {
      sink_->abort();
      sink_.reset();
      return respond(jsonError(st), true);
    }
  }
  if (!stream_parser_->is_done()) return doStreamBody();
  Response res = finishSink(*sink_, *ctx_);
  sink_.reset();
  stream_parser_.reset();
  respond(std::move(res), false);
}

// A GET or HEAD whose answer depends on nothing but the path and Accept-Encoding: no token (bearer
// or session cookie), no Range or conditional header, no body, HTTP/1.1 keep-alive on a server
// that is not stopping.
bool HttpSession::isPlainImmutableGet(bool has_body) const {
  const auto& h = header_parser_->get();
  return (h.method() == http::verb::get || h.method() == http::verb::head) && !has_body && h.version() == 11 &&
         keep_alive_ && !server_.shutting_down && h[http::field::authorization].empty() &&
         !cookieValue(h[http::field::cookie], kSessionCookie) && h[http::field::range].empty() &&
         h[http::field::if_none_match].empty() && h[http::field::if_range].empty();
}

// The body of a 200 answer of the index or chunk route, to keep in the response cache: a chunk's
// own buffer from the version cache when it holds the same bytes (so caching the answer costs
// no copy of the chunk), otherwise a copy.
std::shared_ptr<const std::string> HttpSession::sharedBodyOf(const Response& res) const {
  if (route_ == server_.chunk_route && ctx_->params.size() == 3) {
    auto model = parseId(ctx_->params[0]);
    auto number = parseId(ctx_->params[1]);
    auto node = ctx_->params[2] == "0" ? std::optional<std::int64_t>(0) : parseId(ctx_->params[2]);
    if (model && number && node && *number <= 1000000) {
      auto version =
          server_.versions->get(*server_.catalog, server_.options.data_dir, *model, static_cast<int>(*number));
      if (version.isOk()) {
        auto chunk = server_.versions->chunk(**version, *node);
        if (chunk.isOk() && *chunk->bytes == res.body()) return chunk->bytes;
      }
    }
  }
  return std::make_shared<const std::string>(res.body());
}

void HttpSession::writeCached(std::shared_ptr<const ImmutableResponseCache::Entry> entry) {
  cached_ = std::move(entry);
  bool head_only = header_parser_->get().method() == http::verb::head;
  std::array<net::const_buffer, 2> buffers{net::buffer(cached_->head),
                                           head_only ? net::const_buffer() : net::buffer(*cached_->body)};
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.body_timeout_ms));
  net::async_write(stream_, buffers, [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->cached_.reset();
    self->onWrite(false, ec, n);
  });
}

void HttpSession::audit(int status) {
  if (audited_ || !ctx_) return;
  audited_ = true;
  http::verb method = ctx_->header.method();
  if (method == http::verb::get || method == http::verb::head || method == http::verb::options) return;
  if (!ctx_->path.starts_with("/api/")) return;
  // A request refused before its route was matched (401 for a bad token) is still a write to it.
  const Route* route = route_;
  std::vector<std::string> params = ctx_->params;
  if (route == nullptr) {
    bool path_exists = false;
    route = server_.router.match(method, ctx_->path, params, path_exists);
    if (route == nullptr) return;  // no such route: nothing was written
  }
  catalog::AuditEntry entry;
  if (ctx_->token) {
    entry.token_id = ctx_->token->id;
    entry.token_label = ctx_->token->label;
  }
  entry.method = std::string(ctx_->header.method_string());
  entry.route = route->pattern;
  for (const std::string& p : params) entry.target += (entry.target.empty() ? "" : "/") + p;
  entry.status = status;
  entry.client = ctx_->client;
  auto recorded = server_.catalog->recordAudit(entry);
  if (!recorded.isOk()) {
    std::cerr << "patina-server: cannot record audit entry for " << entry.method << " " << ctx_->path << ": "
              << recorded.status().message() << "\n";
  }
}

void HttpSession::respond(Response res, bool close, bool finalized) {
  audit(res.result_int());
  http::request_header<> fallback;
  const http::request_header<>& request = ctx_ ? ctx_->header : fallback;
  if (!finalized) finalizeResponse(server_, request, res);
  bool keep = !close && !server_.shutting_down && ctx_ && keep_alive_;
  res.keep_alive(keep);
  if (ctx_ && ctx_->file_body && (res.result() == http::status::ok || res.result() == http::status::partial_content)) {
    return writeFileBody(std::move(res), !keep);
  }
  response_ = std::make_shared<Response>(std::move(res));
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.body_timeout_ms));
  http::async_write(stream_, *response_, beast::bind_front_handler(&HttpSession::onWrite, shared_from_this(), !keep));
}

void HttpSession::writeFileBody(Response res, bool close) {
  file_body_ = std::move(ctx_->file_body);
  ctx_->file_body.reset();
  file_close_ = close;
  res.content_length(file_body_->size);
  file_head_.clear();
  http::response_serializer<http::string_body> serializer{res};
  serializer.split(true);
  beast::error_code ec;
  while (!serializer.is_header_done() && !ec) {
    serializer.next(ec, [&](beast::error_code&, const auto& buffers) {
      for (auto b : beast::buffers_range_ref(buffers)) file_head_.append(static_cast<const char*>(b.data()), b.size());
      serializer.consume(beast::buffer_bytes(buffers));
    });
  }
  if (ec) {
    fail(ec, "serialize head");
    file_body_.reset();
    return doClose();
  }
  if (header_parser_->get().method() == http::verb::head) file_body_->size = 0;
  stream_.expires_after(std::chrono::milliseconds(server_.options.limits.body_timeout_ms));
  net::async_write(stream_, net::buffer(file_head_), [self = shared_from_this()](beast::error_code e, std::size_t) {
    if (e) {
      self->file_body_.reset();
      fail(e, "write");
      return self->doClose();
    }
    self->doSendFile();
  });
}

void HttpSession::doSendFile() {
  FileBody& body = *file_body_;
  auto& socket = stream_.socket();
  beast::error_code ec;
  socket.native_non_blocking(true, ec);
  // At most this much per turn, so one large pack does not hold the thread from other sessions.
  constexpr std::uint64_t kTurnBytes = 4u << 20;
  std::uint64_t sent = 0;
  while (body.size > 0 && !ec) {
    auto offset = static_cast<off_t>(body.offset);
    const ssize_t n =
        ::sendfile(socket.native_handle(), body.fd, &offset, std::min<std::uint64_t>(body.size, 1u << 20));
    if (n > 0) {
      body.offset += static_cast<std::uint64_t>(n);
      body.size -= static_cast<std::uint64_t>(n);
      sent += static_cast<std::uint64_t>(n);
      if (sent >= kTurnBytes && body.size > 0) {
        net::post(stream_.get_executor(), [self = shared_from_this()] { self->doSendFile(); });
        return;
      }
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      // The socket is full: wait until it drains, for at most the body timeout.
      send_timer_.expires_after(std::chrono::milliseconds(server_.options.limits.body_timeout_ms));
      send_timer_.async_wait([self = shared_from_this()](beast::error_code e) {
        if (!e) {
          beast::error_code ignored;
          self->stream_.socket().cancel(ignored);
        }
      });
      socket.async_wait(tcp::socket::wait_write, [self = shared_from_this()](beast::error_code e) {
        self->send_timer_.cancel();
        if (e) {
          self->file_body_.reset();
          fail(e, "sendfile");
          return self->doClose();
        }
        self->doSendFile();
      });
      return;
    }
    // n == 0: the file ended before the range did (it cannot: published files are immutable).
    ec = n == 0 ? beast::error_code(net::error::eof) : beast::error_code(errno, boost::system::system_category());
  }
  file_body_.reset();
  if (ec) {
    std::cerr << "patina-server: sendfile: " << ec.message() << "\n";
    stream_.close();
    return;
  }
  onWrite(file_close_, {}, 0);
}

void HttpSession::onWrite(bool close, beast::error_code ec, std::size_t) {
  response_.reset();
  if (ec) {
    fail(ec, "write");
    return doClose();
  }
  if (close) return doClose();
  header_parser_.reset();
  doWaitForRequest();
}

// Lingering close: stop sending, then drain (for at most a second) what the client still sends,
// so an early error response (413, 401 before the body) is not lost to a TCP reset.
void HttpSession::doClose() {
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  if (ec) {
    stream_.close();
    return;
  }
  chunk_.resize(16 * 1024);
  stream_.expires_after(std::chrono::seconds(1));
  stream_.async_read_some(net::buffer(chunk_), [self = shared_from_this()](beast::error_code e, std::size_t) {
    if (e) {
      self->stream_.close();
      return;
    }
    self->doDrain();
  });
}

void HttpSession::doDrain() {
  stream_.async_read_some(net::buffer(chunk_), [self = shared_from_this()](beast::error_code e, std::size_t) {
    if (e) {
      self->stream_.close();
      return;
    }
    self->doDrain();
  });
}

}  // namespace patina::server
