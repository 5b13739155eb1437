// Test harness for the server: a real patina-server process on 127.0.0.1 with an ephemeral
// port (its stdout announces the port), a small synchronous HTTP/1.1 and WebSocket client
// (Boost.Beast), and a logical dump of a catalog file for before/after comparisons.
// The server runs on the catalog of tests/support/test_catalog.h: SQLite by default, PostgreSQL
// when PATINA_TEST_CATALOG=postgresql (the `pg.` tests); tests open that catalog with
// testsupport::openCatalogFor(data_dir).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "test_catalog.h"
#include "test_files.h"

extern char** environ;

namespace patina::testing {

namespace fs = std::filesystem;
namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using net::ip::tcp;

inline fs::path binaryPath(const char* name) { return fs::path(PATINA_BINARY_DIR) / "bin" / name; }

// A fresh directory under /tmp, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& tag) {
    path_ = fs::temp_directory_path() / ("patina-" + tag + "-" + std::to_string(::getpid()) + "-" +
                                         std::to_string(std::chrono::steady_clock::now().time_since_epoch().count()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// The command line of `patina-server --data DIR --port 0 ... EXTRA...`, with the test catalog's
// --catalog (test_catalog.h) unless EXTRA names one.
inline std::vector<std::string> serverCommand(const fs::path& data_dir, const std::vector<std::string>& extra) {
  std::vector<std::string> args = {
      binaryPath("patina-server").string(), "--data", data_dir.string(), "--port", "0", "--threads", "2", "--web",
      (data_dir / "web").string()};
  if (std::find(extra.begin(), extra.end(), "--catalog") == extra.end()) {
    std::vector<std::string> catalog = testsupport::catalogArgsFor(data_dir);
    args.insert(args.end(), catalog.begin(), catalog.end());
  }
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

// Sends `sig` to the child `pid` and reaps it; its wait status (-1 when pid is not running).
// `pid` becomes -1.
inline int stopChild(pid_t& pid, int sig) {
  if (pid <= 0) return -1;
  ::kill(pid, sig);
  int status = 0;
  ::waitpid(pid, &status, 0);
  pid = -1;
  return status;
}

// patina-server as a child process.
class ServerProcess {
 public:
  ServerProcess() = default;
  ~ServerProcess() { stop(SIGKILL); }
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  // Starts `patina-server --data DIR --port 0 ARGS...` and waits for its "listening" line.
  void start(const fs::path& data_dir, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = serverCommand(data_dir, extra);
    std::vector<char*> argv;
    argv.reserve(args.size() + 1);
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int out[2];
    if (::pipe(out) != 0) throw std::runtime_error("pipe");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    if (posix_spawn(&pid_, args[0].c_str(), &actions, nullptr, argv.data(), environ) != 0) {
      throw std::runtime_error("cannot spawn " + args[0]);
    }
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    std::string line;
    char c = 0;
    while (::read(out[0], &c, 1) == 1 && c != '\n') line += c;
    ::close(out[0]);
    auto colon = line.rfind(':');
    if (line.find("listening on") == std::string::npos || colon == std::string::npos) {
      stop(SIGKILL);
      throw std::runtime_error("patina-server did not start: '" + line + "'");
    }
    port_ = static_cast<unsigned short>(std::stoi(line.substr(colon + 1)));
  }

  // Sends `sig` and reaps the process; returns its wait status (or -1 when not running).
  int stop(int sig = SIGTERM) { return stopChild(pid_, sig); }

  pid_t pid() const { return pid_; }
  unsigned short port() const { return port_; }

  // The server's resident set size (VmRSS in /proc), in kB; -1 when it cannot be read.
  long rssKb() const {
    std::ifstream in("/proc/" + std::to_string(pid_) + "/status");
    std::string line;
    while (std::getline(in, line)) {
      if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    }
    return -1;
  }

  // The server's child processes (its supervised workers).
  std::vector<pid_t> children() const {
    std::vector<pid_t> out;
    std::error_code ec;
    for (const auto& task : fs::directory_iterator("/proc/" + std::to_string(pid_) + "/task", ec)) {
      std::ifstream in(task.path() / "children");
      pid_t child = 0;
      while (in >> child) out.push_back(child);
    }
    return out;
  }

 private:
  pid_t pid_ = -1;
  unsigned short port_ = 0;
};

struct HttpResult {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  nlohmann::json json() const { return nlohmann::json::parse(body, nullptr, false); }
  std::string header(const std::string& name) const {
    auto it = headers.find(name);
    return it == headers.end() ? "" : it->second;
  }
};

// One request on a fresh connection.
inline HttpResult httpRequest(unsigned short port, http::verb method, const std::string& target,
                              const std::string& body = "", const std::map<std::string, std::string>& headers = {}) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.expires_after(std::chrono::seconds(60));
  stream.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  http::request<http::string_body> req{method, target, 11};
  req.set(http::field::host, "127.0.0.1");
  for (const auto& [k, v] : headers) req.set(k, v);
  req.body() = body;
  if (!body.empty() || method == http::verb::post || method == http::verb::put || method == http::verb::patch) {
    req.prepare_payload();
  }
  http::write(stream, req);
  beast::flat_buffer buffer;
  http::response_parser<http::string_body> parser;
  parser.body_limit(1ull << 32);
  parser.skip(method == http::verb::head);
  http::read(stream, buffer, parser);
  HttpResult out;
  out.status = parser.get().result_int();
  for (const auto& f : parser.get()) {
    std::string name(f.name_string());
    for (auto& ch : name) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    // A repeated header (Set-Cookie) keeps every value, one a line.
    auto [it, inserted] = out.headers.emplace(name, std::string(f.value()));
    if (!inserted) it->second += "\n" + std::string(f.value());
  }
  out.body = parser.get().body();
  beast::error_code ec;
  stream.socket().shutdown(tcp::socket::shutdown_both, ec);
  return out;
}

using patina::testsupport::readFile;

// Sends raw bytes, then reads whatever comes back until the server closes or `timeout` passes
// (then the connection is dropped, like a client that gives up). Async reads under run_for:
// synchronous Asio reads would ignore the deadline.
inline std::string rawExchange(unsigned short port, const std::string& bytes,
                               std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  beast::error_code ec;
  net::write(socket, net::buffer(bytes), ec);
  std::string out;
  std::array<char, 8192> buf{};
  std::function<void(beast::error_code, std::size_t)> on_read = [&](beast::error_code e, std::size_t n) {
    if (e) return;
    out.append(buf.data(), n);
    socket.async_read_some(net::buffer(buf), on_read);
  };
  socket.async_read_some(net::buffer(buf), on_read);
  ioc.run_for(timeout);
  return out;
}

// Every row of every table, in a stable order: what the catalog holds. The server's bookkeeping
// of requests is left out — the audit log (one row per write, refused ones included: asserted by
// staff_integration_test) and a token's last use — so "a refused request changes nothing" can
// be asserted by comparing two dumps.
inline std::string dumpCatalog(const fs::path& file) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  std::string out;
  std::vector<std::string> tables;
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name", -1, &s, nullptr);
  while (sqlite3_step(s) == SQLITE_ROW) tables.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
  sqlite3_finalize(s);
  for (const std::string& t : tables) {
    if (t == "audit") continue;
    std::string select = "SELECT id, hash, role, label, created_ms, expires_ms, revoked_ms FROM tokens";
    if (t != "tokens") select.assign("SELECT * FROM \"").append(t).append("\"");
    select.append(" ORDER BY rowid");
    sqlite3_prepare_v2(db, select.c_str(), -1, &s, nullptr);
    while (sqlite3_step(s) == SQLITE_ROW) {
      out += t + ":";
      for (int c = 0; c < sqlite3_column_count(s); ++c) {
        const unsigned char* v = sqlite3_column_text(s, c);
        out += " " + std::string(v ? reinterpret_cast<const char*>(v) : "NULL");
      }
      out += "\n";
    }
    sqlite3_finalize(s);
  }
  sqlite3_close_v2(db);
  return out;
}

// A synchronous WebSocket client for /api/ws.
class WsClient {
 public:
  // `receive_buffer_bytes` > 0 sets SO_RCVBUF before connecting: a client that reads nothing
  // then holds little in its kernel buffers, so the server's send queue fills up quickly.
  // With a `token`, the socket authenticates by a first message {"type":"auth","token":...} and
  // waits for its answer. `headers` go on the upgrade request (Cookie, Origin).
  WsClient(unsigned short port, const std::string& token = "", int receive_buffer_bytes = 0,
           const std::map<std::string, std::string>& headers = {})
      : ws_(ioc_) {
    auto& socket = beast::get_lowest_layer(ws_).socket();
    socket.open(tcp::v4());
    if (receive_buffer_bytes > 0) socket.set_option(net::socket_base::receive_buffer_size(receive_buffer_bytes));
    beast::get_lowest_layer(ws_).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::decorator([headers](websocket::request_type& req) {
      for (const auto& [k, v] : headers) req.set(k, v);
    }));
    ws_.handshake(handshake_response_, "127.0.0.1", "/api/ws");
    if (!token.empty()) {
      send({{"type", "auth"}, {"token", token}});
      Message answer = read();
      if (answer.header.value("type", "") != "auth") {
        throw std::runtime_error("WebSocket auth refused: " + answer.header.dump());
      }
      role_ = answer.header.value("role", "");
    }
  }
  // The role the auth message's answer named ("" without a token).
  const std::string& role() const { return role_; }
  void send(const nlohmann::json& message) {
    ws_.text(true);
    ws_.write(net::buffer(message.dump()));
  }
  // The next message: text as-is; binary frames split into header JSON + payload.
  struct Message {
    bool binary = false;
    nlohmann::json header;
    std::string payload;
  };
  Message read(std::chrono::milliseconds timeout = std::chrono::milliseconds(30000)) {
    beast::get_lowest_layer(ws_).expires_after(timeout);
    beast::flat_buffer buffer;
    ws_.read(buffer);
    beast::get_lowest_layer(ws_).expires_never();
    return decode(beast::buffers_to_string(buffer.data()));
  }
  // The next message, or nullopt when the connection is closed or broken or nothing arrives
  // within `timeout` (the client is unusable then). Async under run_for, so the deadline holds.
  std::optional<Message> tryRead(std::chrono::milliseconds timeout = std::chrono::milliseconds(5000)) {
    beast::flat_buffer buffer;
    beast::error_code result = net::error::timed_out;
    bool done = false;
    ws_.async_read(buffer, [&](beast::error_code ec, std::size_t) {
      result = ec;
      done = true;
    });
    ioc_.restart();
    ioc_.run_for(timeout);
    if (!done) {
      beast::error_code ignored;
      beast::get_lowest_layer(ws_).socket().cancel(ignored);
      ioc_.restart();
      ioc_.run();
      return std::nullopt;
    }
    if (result) return std::nullopt;
    return decode(beast::buffers_to_string(buffer.data()));
  }
  void close() {
    beast::error_code ec;
    ws_.close(websocket::close_code::normal, ec);
  }
  // The close frame the server sent (code 0 and no reason when none came).
  websocket::close_reason closeReason() const { return ws_.reason(); }
  // The answer to the upgrade (101).
  const websocket::response_type& handshakeResponse() const { return handshake_response_; }

 private:
  Message decode(const std::string& data) const {
    Message m;
    m.binary = ws_.got_binary();
    if (!m.binary) {
      m.header = nlohmann::json::parse(data, nullptr, false);
      return m;
    }
    std::uint32_t n = 0;
    for (int k = 0; k < 4; ++k) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(data[k])) << (8 * k);
    m.header = nlohmann::json::parse(data.substr(4, n), nullptr, false);
    m.payload = data.substr(4 + n);
    return m;
  }

 private:
  net::io_context ioc_;
  websocket::stream<beast::tcp_stream> ws_;
  websocket::response_type handshake_response_;
  std::string role_;
};

// Polls GET /api/jobs/{id} until the job is in a final state (or `timeout`); returns the last JSON.
inline nlohmann::json waitForJob(unsigned short port, const std::string& token, std::int64_t job,
                                 std::chrono::seconds timeout = std::chrono::seconds(120)) {
  auto deadline = std::chrono::steady_clock::now() + timeout;
  nlohmann::json last;
  while (std::chrono::steady_clock::now() < deadline) {
    auto r = httpRequest(port, http::verb::get, "/api/jobs/" + std::to_string(job), "",
                         {{"Authorization", "Bearer " + token}});
    last = r.json();
    std::string state = last.value("state", "");
    if (state == "done" || state == "failed" || state == "cancelled") return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return last;
}

}  // namespace patina::testing
