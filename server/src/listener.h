// Accepts TCP connections on one io_context and hands each socket to the next of the server's
// per-thread io_contexts (round robin), where its HttpSession runs start to end: a connection's
// handlers never hop threads, so no strand and no cross-thread wakeup is on the request path.
// The connection limit is applied here: past max_connections a connection gets 503 and is closed.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/error.hpp>

#include <atomic>
#include <memory>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::server {

struct ServerContext;

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  // Accepts on `accept_ioc`; sessions run on `session_iocs` (not empty, outliving the listener).
  Listener(boost::asio::io_context& accept_ioc, std::vector<boost::asio::io_context*> session_iocs,
           ServerContext& server);
  protocol::Status open(const boost::asio::ip::tcp::endpoint& endpoint);
  unsigned short port() const;
  void run();
  void stop();

 private:
  void doAccept();
  void onAccept(boost::beast::error_code ec, boost::asio::ip::tcp::socket socket);

  std::vector<boost::asio::io_context*> session_iocs_;
  std::size_t next_ioc_ = 0;  // used on the acceptor's thread only
  boost::asio::ip::tcp::acceptor acceptor_;
  ServerContext& server_;
};

}  // namespace patina::server
