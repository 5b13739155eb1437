#include "listener.h"

#include <fcntl.h>

#include <boost/asio/post.hpp>
#include <boost/beast/core/bind_handler.hpp>

#include "http_session.h"
#include "server_context.h"

namespace patina::server {

namespace net = boost::asio;
namespace beast = boost::beast;
using net::ip::tcp;

namespace {

// Asio opens and accepts sockets without SOCK_CLOEXEC: mark them, so no program the server
// starts inherits one (the workers are also spawned with only stdio; worker_supervisor.cpp).
void setCloseOnExec(int fd, beast::error_code& ec) {
  int flags = ::fcntl(fd, F_GETFD);
  if (flags < 0 || ::fcntl(fd, F_SETFD, flags | FD_CLOEXEC) < 0) ec.assign(errno, boost::system::system_category());
}

}  // namespace

Listener::Listener(net::io_context& accept_ioc, std::vector<net::io_context*> session_iocs, ServerContext& server)
    : session_iocs_(std::move(session_iocs)), acceptor_(accept_ioc), server_(server) {}

protocol::Status Listener::open(const tcp::endpoint& endpoint) {
  beast::error_code ec;
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) setCloseOnExec(acceptor_.native_handle(), ec);
  if (!ec) acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    return protocol::ioError("cannot listen on " + endpoint.address().to_string() + ":" +
                             std::to_string(endpoint.port()) + ": " + ec.message());
  }
  return protocol::Status::ok();
}

unsigned short Listener::port() const {
  beast::error_code ec;
  auto ep = acceptor_.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void Listener::run() { doAccept(); }

void Listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    beast::error_code ec;
    self->acceptor_.close(ec);
  });
}

void Listener::doAccept() {
  net::io_context& target = *session_iocs_[next_ioc_++ % session_iocs_.size()];
  acceptor_.async_accept(target, beast::bind_front_handler(&Listener::onAccept, shared_from_this()));
}

void Listener::onAccept(beast::error_code ec, tcp::socket socket) {
  if (ec) {
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
    fail(ec, "accept");
  } else {
    bool reject = ++server_.connections > server_.options.limits.max_connections;
    beast::error_code nodelay, cloexec;
    socket.set_option(tcp::no_delay(true), nodelay);
    setCloseOnExec(socket.native_handle(), cloexec);
    std::make_shared<HttpSession>(std::move(socket), server_, reject)->run();
  }
  if (acceptor_.is_open()) doAccept();
}

}  // namespace patina::server
