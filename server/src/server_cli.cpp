// patina-server's command line:
//   patina-server --data DIR [--catalog URL] [--port P] [--bind ADDR] [--workers N] [--web DIR] [--threads N]
//                 [--cors ORIGIN] [--max-upload-bytes N] [--worker-arg ARG]...
//                 [--rate-per-minute N] [--rate-burst N] [--open-versions N]
//   patina-server token create --data DIR [--catalog URL] --role viewer|staff|admin [--label L]
// Exit codes: 0 ok, 64 usage, 65 invalid argument, 74 I/O error (e.g. the port is taken).
#include <signal.h>

#include <charconv>
#include <iostream>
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
         "                     [--open-versions N (published versions kept open at once; default 128)]\n"
         "       patina-server token create --data DIR [--catalog URL] --role viewer|staff|admin [--label L]\n"
         "--catalog: sqlite:PATH (default sqlite:DATA/patina.sqlite) or postgresql://...\n";
}

int tokenCreate(const std::vector<std::string>& args) {
  std::string data, role_name, label, catalog_url;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (i + 1 >= args.size()) {
      usage(std::cerr);
      return kExitUsage;
    }
    if (args[i] == "--data") data = args[++i];
    else if (args[i] == "--role") role_name = args[++i];
    else if (args[i] == "--label") label = args[++i];
    else if (args[i] == "--catalog") catalog_url = args[++i];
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
  auto created = opened.value()->createToken(*role, label);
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
