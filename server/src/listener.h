// Accepts TCP connections and starts one HttpSession each, on its own strand. The connection
// limit is applied here: past max_connections a connection gets 503 and is closed.
#pragma once

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/error.hpp>

#include <memory>

#include "patina/protocol/status.h"

namespace patina::server {

struct ServerContext;

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(boost::asio::io_context& ioc, ServerContext& server);
  protocol::Status open(const boost::asio::ip::tcp::endpoint& endpoint);
  unsigned short port() const;
  void run();
  void stop();

 private:
  void doAccept();
  void onAccept(boost::beast::error_code ec, boost::asio::ip::tcp::socket socket);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  ServerContext& server_;
};

}  // namespace patina::server
