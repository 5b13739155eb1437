// GET /api/ws: one WebSocket per client. The messages are protocol/ws_messages.h (read and written
// only through it); text messages from the client (JSON):
//   {"type":"subscribe","job":N}     push {"type":"job","job":{...}} on every change of job N
//   {"type":"unsubscribe","job":N}
//   {"type":"request","id":R,"url":"/api/models/1/versions/1/nodes/7","priority":P}
//   {"type":"cancel","id":R}         drop a request that has not been sent yet
// Chunks come back as one binary message each: a 4-byte little-endian length L, L bytes of
// JSON header {"type":"chunk","id":R,"url":...,"etag":...,"bytes":N}, then the N chunk bytes.
// Failures: text {"type":"error","id":R|null,"status":S,"message":...}.
// Authentication: the upgrade's session cookie (the web pages) or bearer header, or a first
// message {"type":"auth","token":T} (API clients; answered {"type":"auth","role","label"}). A
// wrong token in it, an auth message that is not the first, and a token in the URL close the
// socket with code 1008 and the reason. A session with a token re-checks it every 250 ms: once
// the token is revoked or expired, or its sign-in session ended, it closes with 1008 and why.
// Requests wait in a priority queue (highest priority first, FIFO among equals) and only one
// message is in flight at a time, so a slow client holds at most one message plus its bounded
// request queue: server memory does not grow with a client's slowness. The message in flight
// does not copy its chunk: it is written from the version cache's shared buffer. A cancel
// removes a request that is still waiting (it is then never sent); a request already sent or
// in flight is not recalled and the client drops it. Past ws_max_pending_requests waiting
// requests a request gets a 429 error; a client that keeps sending while it reads nothing, until
// that many error replies wait as well, is disconnected (the TCP connection is closed).
#pragma once

#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "http_util.h"
#include "patina/catalog/catalog.h"

namespace patina::server {

struct ServerContext;

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  // How the upgrade authenticated: its token (bearer or cookie), the sign-in session when by
  // cookie, or why the socket is to be closed as soon as it opens.
  struct Auth {
    std::optional<catalog::Token> token;
    std::optional<catalog::Session> session;
    std::optional<std::string> refusal;
  };
  WebSocketSession(boost::beast::tcp_stream&& stream, ServerContext& server, Auth auth);
  ~WebSocketSession();
  void run(boost::beast::http::request<boost::beast::http::empty_body> request, boost::beast::flat_buffer buffer);

 private:
  void onAccept(boost::beast::error_code ec);
  void doRead();
  void onRead(boost::beast::error_code ec, std::size_t n);
  void handleMessage(const std::string& text);
  void sendText(std::string text);
  void sendError(const nlohmann::json& id, int status, const std::string& message);
  void pump();
  void onWrite(boost::beast::error_code ec, std::size_t n);
  void onJobChanged(std::int64_t job_id, const std::string& job_json);
  // Prepares the binary message for a chunk request in out_ / out_chunk_; false with status
  // and error set when the URL names no chunk this client may read.
  bool prepareChunk(std::int64_t id, const std::string& url, int& status, std::string& error);
  void closeForShutdown();
  // A session with a token checks it every kTokenCheckMs (TokenGuard::refusal): once revoked or
  // expired, the session is closed with code 1008 (policy violation) and the reason.
  void scheduleTokenCheck();
  void closeWithReason(boost::beast::websocket::close_code code, const std::string& reason);
  // {"type":"auth","token":T}: authenticates the socket as T, or closes it with the reason.
  void authenticate(const std::string& secret);

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::beast::flat_buffer read_buffer_;
  http::request<http::empty_body> request_;
  ServerContext& server_;
  std::optional<catalog::Token> token_;
  std::optional<catalog::Session> sign_in_;  // the cookie's session, when it authenticated so
  std::optional<std::string> refusal_;       // close at once with this reason
  bool first_message_ = true;                // no message has been read yet
  boost::asio::steady_timer token_timer_;
  std::uint64_t session_id_ = 0;
  bool writing_ = false;
  bool closed_ = false;
  std::string out_;                               // the message being written (for a chunk: length + JSON header)
  std::shared_ptr<const std::string> out_chunk_;  // a chunk's bytes, shared with the cache
  bool out_binary_ = false;
  // Waiting work: job updates first (latest per job), control texts, then chunk requests.
  std::map<std::int64_t, std::string> job_updates_;
  std::deque<std::string> texts_;
  struct Pending {
    std::int64_t id;
    std::string url;
  };
  // key: (-priority, sequence) so begin() is the most urgent, oldest request.
  std::map<std::pair<double, std::uint64_t>, Pending> pending_;
  std::map<std::int64_t, std::pair<double, std::uint64_t>> pending_by_id_;
  std::uint64_t sequence_ = 0;
  std::map<std::int64_t, std::uint64_t> subscriptions_;  // job -> watcher subscription
};

}  // namespace patina::server
