// patina-server's command line:
//   patina-server --data DIR [--catalog URL] [--port P] [--bind ADDR] [--workers N] [--web DIR] [--threads N]
//                 [--cors ORIGIN] [--max-upload-bytes N] [--worker-arg ARG]...
//                 [--rate-per-minute N] [--rate-burst N] [--trust-proxy] [--session-hours N]
//                 [--open-versions N]
//   patina-server token create --data DIR [--catalog URL] --role viewer|staff|admin [--label L]
//                              [--expires DURATION|ISO]
// Exit codes: 0 ok, 64 usage, 65 invalid argument, 74 I/O error (e.g. the port is taken).
#include <signal.h>

#include <time.h>

#include <charconv>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "patina/catalog/catalog.h"
#include "server.h"

namespace patina::server {

namespace {

constexpr int kExitUsage = 64;

int exitFor(const protocol::Status& st) {
  std::cerr << "patina-server: " << st.message() << "\n";
  return st.code() == protocol::StatusCode::kIoError ? 74 : 65;
}

bool parseNumber(const std::string& text, long long& out) {
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), out);
  return ec == std::errc() && p == text.data() + text.size() && out >= 0;
}

void usage(std::ostream& out) {
  out << "usage: patina-server --data DIR [--catalog URL] [--port P] [--bind ADDR] [--workers N]\n"
         "                     [--web DIR] [--threads N] [--cors ORIGIN] [--max-upload-bytes N] [--worker-arg ARG]...\n"
         "                     [--rate-per-minute N (heavy routes, per token and per address; 0: off)] [--rate-burst N]\n"
         "                     [--trust-proxy (X-Forwarded-Proto/-For of a reverse proxy)] [--session-hours N]\n"
         "                     [--open-versions N (published versions kept open at once; default 128)]\n"
         "       patina-server token create --data DIR [--catalog URL] --role viewer|staff|admin [--label L]\n"
         "                                  [--expires 30d|12h|90m|3600s|2027-01-31|2027-01-31T18:00:00Z]\n"
         "--catalog: sqlite:PATH (default sqlite:DATA/patina.sqlite) or postgresql://...\n";
}

// When a token made at `now_ms` stops authenticating: a duration from now (a positive whole number
// and a unit s, m, h or d: "30d") or a UTC date or time in ISO 8601 ("2027-01-31",
// "2027-01-31T18:00:00Z"); nullopt when `text` is neither.
std::optional<std::int64_t> parseExpiry(const std::string& text, std::int64_t now_ms) {
  long long n = 0;
  if (text.size() >= 2 && parseNumber(text.substr(0, text.size() - 1), n) && n > 0 && n <= 100LL * 366 * 86400) {
    const char unit = text.back();
    const long long seconds = unit == 's' ? 1 : unit == 'm' ? 60 : unit == 'h' ? 3600 : unit == 'd' ? 86400 : 0;
    if (seconds != 0 && n * seconds <= 100LL * 366 * 86400) return now_ms + n * seconds * 1000;
  }
  struct tm tm {};
  const char* end = nullptr;
  if (text.size() == 10) end = strptime(text.c_str(), "%Y-%m-%d", &tm);
  else if (text.size() == 20 && text.back() == 'Z') end = strptime(text.c_str(), "%Y-%m-%dT%H:%M:%SZ", &tm);
  if (end == nullptr || *end != '\0') return std::nullopt;
  return static_cast<std::int64_t>(timegm(&tm)) * 1000;
}

int tokenCreate(const std::vector<std::string>& args) {
  std::string data, role_name, label, catalog_url, expires;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (i + 1 >= args.size()) {
      usage(std::cerr);
      return kExitUsage;
    }
    if (args[i] == "--data") data = args[++i];
    else if (args[i] == "--role") role_name = args[++i];
    else if (args[i] == "--label") label = args[++i];
    else if (args[i] == "--catalog") catalog_url = args[++i];
    else if (args[i] == "--expires") expires = args[++i];
    else {
      usage(std::cerr);
      return kExitUsage;
    }
  }
  auto role = catalog::parseRole(role_name);
  if (data.empty() || !role) {
    std::cerr << "patina-server: token create needs --data DIR and --role viewer|staff|admin\n";
    return kExitUsage;
  }
  auto opened = catalog::openCatalog(catalog_url.empty() ? catalog::defaultCatalogUrl(data) : catalog_url);
  if (!opened.isOk()) return exitFor(opened.status());
  std::optional<std::int64_t> expires_ms;
  if (!expires.empty()) {
    const std::int64_t now = opened.value()->nowMs();
    expires_ms = parseExpiry(expires, now);
    if (!expires_ms) {
      std::cerr << "patina-server: --expires " << expires
                << ": want a duration (30d, 12h, 90m, 3600s) or a UTC date (2027-01-31, 2027-01-31T18:00:00Z)\n";
      return kExitUsage;
    }
    if (*expires_ms <= now) {
      std::cerr << "patina-server: --expires " << expires << ": must lie in the future\n";
      return 65;
    }
  }
  auto created = opened.value()->createToken(*role, label, expires_ms);
  if (!created.isOk()) return exitFor(created.status());
  std::cout << created->first << "\n";
  return 0;
}

}  // namespace

int runServerCli(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.size() >= 2 && args[0] == "token" && args[1] == "create") {
    return tokenCreate({args.begin() + 2, args.end()});
  }
  if (!args.empty() && (args[0] == "--help" || args[0] == "-h")) {
    usage(std::cout);
    return 0;
  }
  ServerOptions options;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--trust-proxy") {
      options.trust_proxy = true;
      continue;
    }
    if (i + 1 >= args.size()) {
      std::cerr << "patina-server: " << a << " needs a value\n";
      usage(std::cerr);
      return kExitUsage;
    }
    const std::string& v = args[++i];
    long long n = 0;
    if (a == "--data") options.data_dir = v;
    else if (a == "--catalog") options.catalog_url = v;
    else if (a == "--bind") options.bind = v;
    else if (a == "--web") options.web_dir = v;
    else if (a == "--cors") options.cors_origin = v == "none" ? "" : v;
    else if (a == "--worker-arg") options.worker_args.push_back(v);
    else if (a == "--bake-binary") options.bake_binary = v;
    else if (a == "--port" && parseNumber(v, n) && n <= 65535) options.port = static_cast<unsigned short>(n);
    else if (a == "--workers" && parseNumber(v, n) && n <= 256) options.workers = static_cast<int>(n);
    else if (a == "--threads" && parseNumber(v, n) && n <= 256) options.threads = static_cast<int>(n);
    else if (a == "--max-upload-bytes" && parseNumber(v, n) && n > 0)
      options.limits.upload_bytes = static_cast<std::uint64_t>(n);
    else if (a == "--header-timeout-ms" && parseNumber(v, n) && n > 0)
      options.limits.header_timeout_ms = static_cast<int>(n);
    else if (a == "--idle-timeout-ms" && parseNumber(v, n) && n > 0)
      options.limits.idle_timeout_ms = static_cast<int>(n);
    else if (a == "--body-timeout-ms" && parseNumber(v, n) && n > 0)
      options.limits.body_timeout_ms = static_cast<int>(n);
    else if (a == "--max-connections" && parseNumber(v, n) && n > 0)
      options.limits.max_connections = static_cast<int>(n);
    else if (a == "--rate-per-minute" && parseNumber(v, n) && n <= 1000000)
      options.rate_per_minute = static_cast<double>(n);
    else if (a == "--rate-burst" && parseNumber(v, n) && n >= 1 && n <= 1000000)
      options.rate_burst = static_cast<double>(n);
    else if (a == "--session-hours" && parseNumber(v, n) && n >= 1 && n <= 24 * 366)
      options.session_ms = static_cast<std::int64_t>(n) * 3600 * 1000;
    else if (a == "--open-versions" && parseNumber(v, n) && n >= 1 && n <= 100000)
      options.open_versions = static_cast<std::size_t>(n);
    else {
      std::cerr << "patina-server: bad argument " << a << " " << v << "\n";
      usage(std::cerr);
      return kExitUsage;
    }
  }
  if (options.data_dir.empty()) {
    std::cerr << "patina-server: --data DIR is required\n";
    usage(std::cerr);
    return kExitUsage;
  }
  // Signals are taken by sigwait() below; every thread started from here inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  ::signal(SIGPIPE, SIG_IGN);

  Server server(options);
  protocol::Status started = server.start();
  if (!started.isOk()) return exitFor(started);
  std::cout << "patina-server: listening on http://" << options.bind << ":" << server.port() << "/" << std::endl;
  int sig = 0;
  sigwait(&signals, &sig);
  std::cerr << "patina-server: signal " << sig << ", finishing in-flight requests\n";
  server.stop(10000);
  server.wait();
  return 0;
}

}  // namespace patina::server
