#include "websocket_session.h"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>

#include <array>

#include "error_boundary.h"
#include "http_session.h"
#include "patina/catalog/catalog_errors.h"
#include "patina/protocol/ws_messages.h"
#include "server_context.h"

namespace patina::server {

namespace beast = boost::beast;
namespace net = boost::asio;
namespace websocket = beast::websocket;
using nlohmann::json;

WebSocketSession::WebSocketSession(beast::tcp_stream&& stream, ServerContext& server, Auth auth)
    : ws_(std::move(stream)), server_(server), token_(std::move(auth.token)), sign_in_(std::move(auth.session)),
      refusal_(std::move(auth.refusal)), token_timer_(ws_.get_executor()) {}

namespace {
constexpr int kTokenCheckMs = 250;
}  // namespace

WebSocketSession::~WebSocketSession() {
  for (const auto& [job, sub] : subscriptions_) server_.jobs->unsubscribe(sub);
  if (session_id_ != 0) {
    std::lock_guard lock(server_.sessions_mutex);
    server_.idle_closers.erase(session_id_);
  }
  --server_.connections;
  server_.jobs->requestTrim();
}

void WebSocketSession::run(http::request<http::empty_body> request, beast::flat_buffer buffer) {
  request_ = std::move(request);
  read_buffer_ = std::move(buffer);
  ++server_.connections;  // the HTTP session that upgraded gives its count back when it ends
  {
    std::lock_guard lock(server_.sessions_mutex);
    session_id_ = server_.next_session++;
    std::weak_ptr<WebSocketSession> weak = shared_from_this();
    auto executor = ws_.get_executor();
    server_.idle_closers[session_id_] = [weak, executor] {
      net::post(executor, [weak] {
        if (auto s = weak.lock()) s->closeForShutdown();
      });
    };
  }
  net::dispatch(ws_.get_executor(), [self = shared_from_this()] {
    self->ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    self->ws_.read_message_max(self->server_.options.limits.ws_message_bytes);
    self->ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "patina-server"); }));
    self->ws_.async_accept(self->request_, beast::bind_front_handler(&WebSocketSession::onAccept, self));
  });
}

void WebSocketSession::closeForShutdown() {
  if (closed_) return;
  closed_ = true;
  ws_.async_close(websocket::close_code::going_away, [self = shared_from_this()](beast::error_code) {});
}

void WebSocketSession::closeWithReason(websocket::close_code code, const std::string& reason) {
  if (closed_) return;
  closed_ = true;
  ws_.async_close(websocket::close_reason(code, reason), [self = shared_from_this()](beast::error_code) {});
}

void WebSocketSession::scheduleTokenCheck() {
  token_timer_.expires_after(std::chrono::milliseconds(kTokenCheckMs));
  token_timer_.async_wait([weak = weak_from_this()](beast::error_code ec) {
    auto self = weak.lock();
    if (ec || !self || self->closed_) return;
    const std::int64_t now = self->server_.catalog->nowMs();
    if (auto refused = self->server_.tokens->refusal(*self->token_, now)) {
      return self->closeWithReason(websocket::close_code::policy_error, *refused);
    }
    if (self->sign_in_) {
      if (auto ended = self->server_.tokens->sessionRefusal(*self->sign_in_, now)) {
        return self->closeWithReason(websocket::close_code::policy_error, *ended);
      }
    }
    self->scheduleTokenCheck();
  });
}

void WebSocketSession::onAccept(beast::error_code ec) {
  if (ec) return fail(ec, "websocket accept");
  if (refusal_) {
    return closeWithReason(websocket::close_code::policy_error, *refusal_);  // reads until the client's close frame
  }
  if (token_) scheduleTokenCheck();
  doRead();
}

void WebSocketSession::doRead() {
  ws_.async_read(read_buffer_, beast::bind_front_handler(&WebSocketSession::onRead, shared_from_this()));
}

void WebSocketSession::onRead(beast::error_code ec, std::size_t) {
  if (ec) {
    closed_ = true;
    return fail(ec, "websocket read");
  }
  if (!ws_.got_text()) {
    read_buffer_.consume(read_buffer_.size());
    sendError(nullptr, 400, "messages must be JSON text");
  } else {
    std::string text = beast::buffers_to_string(read_buffer_.data());
    read_buffer_.consume(read_buffer_.size());
    // The error boundary of a WebSocket message: an exception is logged and answered with a
    // 500 error message; the connection goes on.
    try {
      handleMessage(text);
    } catch (const std::exception& e) {
      sendError(nullptr, 500, internalErrorStatus("WebSocket message on", "/api/ws", e.what()).message());
    } catch (...) {
      sendError(nullptr, 500,
                internalErrorStatus("WebSocket message on", "/api/ws", "a non-standard exception").message());
    }
  }
  doRead();
}

void WebSocketSession::sendError(const json& id, int status, const std::string& message) {
  // Errors without a request id are advisory: past 64 waiting, more are dropped. An error that
  // answers a request is the only answer it gets, so it is never dropped; a client that lets
  // that many pile up unread is disconnected instead (bounded memory either way).
  if (id.is_null() && texts_.size() >= 64) return;
  if (texts_.size() >= static_cast<std::size_t>(server_.options.limits.ws_max_pending_requests)) {
    // It reads nothing, so a close frame would wait behind the message in flight: drop the
    // connection instead (the pending read and write end with operation_aborted).
    if (closed_) return;
    closed_ = true;
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().shutdown(net::ip::tcp::socket::shutdown_both, ignored);
    beast::get_lowest_layer(ws_).socket().close(ignored);
    return;
  }
  sendText(protocol::WsError{id, status, message}.toJson().dump());
}

void WebSocketSession::sendText(std::string text) {
  texts_.push_back(std::move(text));
  pump();
}

void WebSocketSession::handleMessage(const std::string& text) {
  if (closed_) return;  // closing: what still arrives is not answered
  const std::size_t max_depth = server_.options.limits.json_depth;
  if (!jsonDepthWithin(text, max_depth)) {
    return sendError(nullptr, 400, "message: nests deeper than the limit of " + std::to_string(max_depth) + " levels");
  }
  // The message as protocol/ws_messages.h reads it.
  const protocol::WsClientMessageResult parsed = protocol::wsClientMessageFromJson(json::parse(text, nullptr, false));
  if (!parsed.message) return sendError(parsed.refusal->id, 400, parsed.refusal->message);
  const protocol::WsClientMessage& msg = *parsed.message;
  using Type = protocol::WsClientMessage::Type;
  const bool first = first_message_;
  first_message_ = false;
  if (msg.type == Type::kAuth) {
    if (!first) return closeWithReason(websocket::close_code::policy_error, "auth must be the first message");
    return authenticate(msg.token);
  }
  if (msg.type == Type::kSubscribe || msg.type == Type::kUnsubscribe) {
    const std::int64_t job = msg.job;
    if (msg.type == Type::kUnsubscribe) {
      auto it = subscriptions_.find(job);
      if (it != subscriptions_.end()) {
        server_.jobs->unsubscribe(it->second);
        subscriptions_.erase(it);
      }
      return;
    }
    if (!token_ || static_cast<int>(token_->role) < static_cast<int>(catalog::Role::kStaff)) {
      return sendError(nullptr, token_ ? 403 : 401, "subscribing to jobs needs a staff token");
    }
    if (subscriptions_.count(job)) return;
    if (subscriptions_.size() >= 64) return sendError(nullptr, 429, "at most 64 job subscriptions per connection");
    auto found = server_.catalog->job(job);
    if (!found.isOk()) return sendError(nullptr, 404, found.status().message());
    std::weak_ptr<WebSocketSession> weak = shared_from_this();
    auto executor = ws_.get_executor();
    subscriptions_[job] = server_.jobs->subscribe(job, [weak, executor, job](const std::string& job_json) {
      net::post(executor, [weak, job, job_json] {
        if (auto s = weak.lock()) s->onJobChanged(job, job_json);
      });
    });
    return;
  }
  if (msg.type == Type::kRequest) {
    const std::int64_t id = msg.id;
    if (pending_by_id_.count(id)) return sendError(id, 400, "request id is already pending");
    if (static_cast<int>(pending_.size()) >= server_.options.limits.ws_max_pending_requests) {
      return sendError(id, 429, "too many pending requests");
    }
    auto key = std::make_pair(-msg.priority, sequence_++);
    pending_[key] = Pending{id, msg.url};
    pending_by_id_[id] = key;
    return pump();
  }
  // kCancel
  auto it = pending_by_id_.find(msg.id);
  if (it != pending_by_id_.end()) {
    pending_.erase(it->second);
    pending_by_id_.erase(it);
  }
}

void WebSocketSession::authenticate(const std::string& secret) {
  auto token = server_.catalog->authenticate(secret);
  if (!token.isOk()) {
    return closeWithReason(catalog::isUnavailable(token.status()) ? websocket::close_code::try_again_later
                                                                  : websocket::close_code::policy_error,
                           catalog::isUnavailable(token.status()) ? "catalog unavailable" : "unknown token");
  }
  const std::int64_t now = server_.catalog->nowMs();
  if (auto refused = token->refusalAt(now)) return closeWithReason(websocket::close_code::policy_error, *refused);
  token_ = *token;
  sign_in_.reset();  // the socket is now the token's, not the cookie's session
  server_.tokens->noteUse(*token_, now);
  sendText(protocol::wsAuthAcceptedText(catalog::roleName(token_->role), token_->label));
  scheduleTokenCheck();
}

void WebSocketSession::onJobChanged(std::int64_t job_id, const std::string& job_json) {
  if (!subscriptions_.count(job_id)) return;
  job_updates_[job_id] = protocol::wsJobUpdateText(job_json);
  pump();
}

bool WebSocketSession::prepareChunk(std::int64_t id, const std::string& url, int& status, std::string& error) {
  // /api/models/{id}/versions/{v}/nodes/{node}
  std::vector<std::string> parts;
  std::size_t i = 0;
  std::string_view u(url);
  if (!u.starts_with("/api/models/")) {
    status = 404;
    error = "not a chunk URL";
    return false;
  }
  while (i < u.size()) {
    std::size_t j = u.find('/', i + 1);
    if (j == std::string_view::npos) j = u.size();
    parts.emplace_back(u.substr(i + 1, j - i - 1));
    i = j;
  }
  if (parts.size() != 7 || parts[0] != "api" || parts[1] != "models" || parts[3] != "versions" || parts[5] != "nodes") {
    status = 404;
    error = "not a chunk URL";
    return false;
  }
  auto model_id = parseId(parts[2]);
  auto number = parseId(parts[4]);
  auto node = parts[6] == "0" ? std::optional<std::int64_t>(0) : parseId(parts[6]);
  if (!model_id || !number || !node || *number > 1000000) {
    status = 404;
    error = "not a chunk URL";
    return false;
  }
  auto version =
      server_.versions->get(*server_.catalog, server_.options.data_dir, *model_id, static_cast<int>(*number));
  if (!version.isOk()) {
    status = static_cast<int>(httpStatusFor(version.status().code()));
    error = version.status().message();
    return false;
  }
  if (!(*version)->is_public && !token_) {
    // As for a model that is not there (route_helpers.h requireViewable).
    status = 404;
    error = "model " + std::to_string(*model_id) + " not found";
    return false;
  }
  auto chunk = server_.versions->chunk(**version, *node);
  if (!chunk.isOk()) {
    status = static_cast<int>(httpStatusFor(chunk.status().code()));
    error = chunk.status().message();
    return false;
  }
  out_ = protocol::WsChunkHeader{id, url, strongEtag(chunk->sha256), chunk->bytes->size()}.framePrefix();
  out_chunk_ = std::move(chunk->bytes);
  return true;
}

void WebSocketSession::pump() {
  if (writing_ || closed_) return;
  if (!job_updates_.empty()) {
    out_ = std::move(job_updates_.begin()->second);
    job_updates_.erase(job_updates_.begin());
    out_binary_ = false;
  } else if (!texts_.empty()) {
    out_ = std::move(texts_.front());
    texts_.pop_front();
    out_binary_ = false;
  } else if (!pending_.empty()) {
    auto it = pending_.begin();
    Pending p = std::move(it->second);
    pending_.erase(it);
    pending_by_id_.erase(p.id);
    int status = 200;
    std::string error;
    out_binary_ = prepareChunk(p.id, p.url, status, error);
    if (!out_binary_) out_ = protocol::WsError{p.id, status, error}.toJson().dump();
  } else {
    return;
  }
  writing_ = true;
  ws_.binary(out_binary_);
  std::array<net::const_buffer, 2> message{net::buffer(out_),
                                           out_chunk_ ? net::buffer(*out_chunk_) : net::const_buffer()};
  ws_.async_write(message, beast::bind_front_handler(&WebSocketSession::onWrite, shared_from_this()));
}

void WebSocketSession::onWrite(beast::error_code ec, std::size_t) {
  writing_ = false;
  out_.clear();
  out_chunk_.reset();
  if (ec) {
    closed_ = true;
    return fail(ec, "websocket write");
  }
  pump();
}

}  // namespace patina::server
