// One HTTP/1.1 connection (keep-alive): reads a header under the header-size limit and timeout,
// matches the route, then reads the body as the route says (none, buffered under its limit, or
// streamed into a BodySink) and writes the response. Upgrades GET /api/ws to a WebSocket. A GET for
// an immutable URL (index, chunk) answered before is written straight from the server's
// ImmutableResponseCache: head and shared body in one gathered write. A route that names a file
// range as its body (a patina-model/2 chunk or pack) has it sent with sendfile(2).
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>

#include <memory>
#include <optional>
#include <vector>

#include "routes.h"
#include "server_context.h"

namespace patina::server {

struct ServerContext;

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  // `reject`: answer 503 (too many connections) and close.
  HttpSession(boost::asio::ip::tcp::socket&& socket, ServerContext& server, bool reject);
  ~HttpSession();
  void run();

 private:
  void doWaitForRequest();
  void onWaitForRequest(boost::beast::error_code ec, std::size_t n);
  void doReadHeader();
  void onReadHeader(boost::beast::error_code ec, std::size_t n);
  void dispatch();
  void doContinue();
  void onContinue(boost::beast::error_code ec, std::size_t n);
  void startBody();
  void onReadBody(boost::beast::error_code ec, std::size_t n);
  void doStreamBody();
  void onStreamBody(boost::beast::error_code ec, std::size_t n);
  bool isPlainImmutableGet(bool has_body) const;
  std::optional<Response> authenticateSession(const std::string& secret);
  std::shared_ptr<const std::string> sharedBodyOf(const Response& res) const;
  void writeCached(std::shared_ptr<const ImmutableResponseCache::Entry> entry);
  // `finalized`: finalizeResponse already ran (and keep-alive was decided as for a cached answer).
  void respond(Response res, bool close, bool finalized = false);
  void onWrite(bool close, boost::beast::error_code ec, std::size_t n);
  // A response whose body is ctx_->file_body: the head, then the file range with sendfile(2),
  // waiting for the socket to drain (under the body timeout) whenever it is full.
  void writeFileBody(Response res, bool close);
  void doSendFile();
  void doClose();
  void doDrain();
  void closeIfIdle();
  bool requestHasBody() const;

  boost::beast::tcp_stream stream_;
  boost::beast::flat_buffer buffer_;
  ServerContext& server_;
  bool reject_;
  bool idle_ = false;
  bool keep_alive_ = false;
  std::uint64_t session_id_ = 0;
  std::optional<http::request_parser<http::empty_body>> header_parser_;
  std::optional<http::request_parser<http::string_body>> string_parser_;
  std::optional<http::request_parser<http::buffer_body>> stream_parser_;
  std::unique_ptr<RequestContext> ctx_;
  const Route* route_ = nullptr;
  bool audited_ = false;  // this request's audit row is written (respond() writes it once)
  // The audit row of a write (a non-GET/HEAD/OPTIONS request to an API route), written where
  // every answer passes, so no route can leave one out.
  void audit(int status);
  std::unique_ptr<BodySink> sink_;
  std::vector<char> chunk_;
  std::shared_ptr<Response> response_;
  std::shared_ptr<const ImmutableResponseCache::Entry> cached_;  // the cached answer being written
  std::shared_ptr<http::response<http::empty_body>> continue_;
  std::optional<FileBody> file_body_;  // the file range being sent
  std::string file_head_;              // its response's serialized head
  bool file_close_ = false;            // close the connection once it is sent
  boost::asio::steady_timer send_timer_;
};

// Logs a failed async operation (one place; a normal close is not an error).
void fail(boost::beast::error_code ec, const char* what);

}  // namespace patina::server
