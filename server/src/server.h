// patina-server: HTTP/WebSocket API v1 (DESIGN.md "HTTP API v1") over the catalog, on
// Boost.Beast: an async listener and one session per connection, run by a thread per core.
// Limits (header size, body size per route, read and idle timeouts, connection count,
// WebSocket send queue) are set where connections are accepted (server/README.md).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::server {

struct ServerLimits {
  std::size_t header_bytes = 16 * 1024;         // request line + headers; more -> 431
  std::uint64_t json_body_bytes = 1024 * 1024;  // JSON request bodies; more -> 413
  std::uint64_t upload_bytes = 16ull << 30;     // one upload (PUT or tus); more -> 413
  int header_timeout_ms = 10000;                // to receive a whole header (slowloris)
  int body_timeout_ms = 30000;                  // silence allowed while a body streams in
  int idle_timeout_ms = 60000;                  // keep-alive wait for the next request
  int max_connections = 2048;                   // more -> 503 at accept
  std::size_t ws_send_queue_bytes = 16u << 20;  // per WebSocket: bytes queued to send
  int ws_max_pending_requests = 4096;           // per WebSocket: chunk requests waiting
  std::size_t ws_message_bytes = 64 * 1024;     // largest client WebSocket message
  std::size_t json_depth = 64;                  // nesting of JSON bodies and WebSocket messages; deeper -> 400
};

struct ServerOptions {
  std::filesystem::path data_dir;  // DATA (catalog, uploads, models)
  std::string catalog_url;         // catalog::openCatalog URL; "" = sqlite:DATA/patina.sqlite
  std::string bind = "127.0.0.1";
  unsigned short port = 8080;            // 0: an ephemeral port (see Server::port())
  int threads = 0;                       // 0: one per core
  int workers = 0;                       // patina-bake worker processes to supervise
  std::filesystem::path bake_binary;     // default: patina-bake beside this binary
  std::vector<std::string> worker_args;  // extra arguments for each worker
  std::filesystem::path web_dir = "web-client/dist";
  std::string cors_origin = "*";  // Access-Control-Allow-Origin; "" disables CORS
  ServerLimits limits;
  // Rate limits of the heavy routes (uploads, bakes, prints), per token and per client address:
  // `rate_per_minute` requests a minute on average, bursts of `rate_burst`; 0 turns them off.
  double rate_per_minute = 60;
  double rate_burst = 20;
  // Behind a reverse proxy (deploy/nginx): trust its X-Forwarded-Proto (https -> the session
  // cookies are Secure) and X-Forwarded-For (its last address is the client for rate limits and
  // the audit log). Off: both headers are ignored and the peer address is the client.
  bool trust_proxy = false;
  // How long a sign-in session (POST /api/session) lasts; never past its token's expiry.
  std::int64_t session_ms = 12 * 3600 * 1000;
  // Published versions kept open at once (VersionCache): a descriptor and the index each.
  std::size_t open_versions = 128;
};

class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Opens the catalog, binds, starts the threads (and workers). port() is valid afterwards.
  protocol::Status start();
  unsigned short port() const;
  // Graceful shutdown: stop accepting, let in-flight requests finish (up to `grace_ms`), close
  // idle connections, stop the workers. Safe to call from any thread, more than once.
  void stop(int grace_ms = 10000);
  // Blocks until the server has stopped.
  void wait();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Every route the server registers, as (METHOD, pattern) with OpenAPI-style {params}; the
// test in tests/unit/server compares them with protocol/openapi.yaml.
std::vector<std::pair<std::string, std::string>> registeredRoutes();

// Runs the server's command line (serve, token create); returns the process exit code.
int runServerCli(int argc, char** argv);

}  // namespace patina::server
