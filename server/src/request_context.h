// What a route handler sees of one request (RequestContext), and where a streamed request body
// goes (BodySink).
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "http_util.h"
#include "patina/catalog/catalog.h"

namespace patina::server {

struct ServerContext;

// A response body sent from an open file with sendfile(2) instead of from Response::body(): `size`
// bytes at `offset` of `fd`. `owner` keeps the descriptor open until the body is written.
struct FileBody {
  std::shared_ptr<const void> owner;
  int fd = -1;
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
};

struct RequestContext {
  ServerContext& server;
  http::request_header<> header;
  std::string path;  // decoded path, no query
  std::map<std::string, std::string> query;
  std::vector<std::string> params;      // the {param} values, decoded, in pattern order
  std::string body;                     // buffered routes only
  std::optional<catalog::Token> token;  // the authenticated caller, if any
  std::optional<FileBody> file_body;    // set by a route whose body is a file range (HttpSession)
  // How the caller authenticated: by the session cookie (its session is set) or a bearer token.
  std::optional<catalog::Session> session;
  std::string session_secret;  // the patina_session cookie's value, when one came
  bool secure = false;         // the request came over TLS (a trusted proxy's X-Forwarded-Proto)
  std::string client;          // the client's address (a trusted proxy's X-Forwarded-For, else the peer)
};

// Receives a streamed request body. write() is called with each piece in order; finish() once
// the whole body arrived; abort() when the connection failed or the server stops mid-body
// (a PUT then leaves nothing behind; a tus PATCH keeps what it stored and records the offset).
class BodySink {
 public:
  virtual ~BodySink() = default;
  virtual protocol::Status write(const char* data, std::size_t size) = 0;
  virtual Response finish(RequestContext& context) = 0;
  virtual void abort() = 0;
};

}  // namespace patina::server
