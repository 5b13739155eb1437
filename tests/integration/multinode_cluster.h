// A Patina cluster on loopback for tests/integration/multinode_test.cpp: two patina-server
// processes (no supervised workers), three stand-alone `patina-bake --data DIR` workers that
// share the servers' catalog and blob root, and Debian's nginx in front of the servers, started
// as a plain process from deploy/nginx/patina.conf with its pid, logs and temp files in the
// test's temp dir. Every child gets SIGKILL when the test process dies (PR_SET_PDEATHSIG), so
// nothing is left running.
#pragma once

#include <sys/prctl.h>

#include <cerrno>
#include <csignal>

#include "server_harness.h"

namespace patina::testing {

// A loopback port nobody listens on now (bound once, then released for the child to take).
inline unsigned short freeLoopbackPort() {
  net::io_context ioc;
  tcp::acceptor acceptor(ioc, tcp::endpoint(net::ip::make_address("127.0.0.1"), 0));
  return acceptor.local_endpoint().port();
}

// One child process, stdout and stderr appended to `log`.
class ChildProcess {
 public:
  ChildProcess() = default;
  ~ChildProcess() { stop(SIGKILL); }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  void start(const std::vector<std::string>& args, const fs::path& log) {
    log_ = log;
    std::vector<std::string> copy = args;
    std::vector<char*> argv;
    argv.reserve(copy.size() + 1);
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd < 0) throw std::runtime_error("cannot open " + log.string());
    const pid_t parent = ::getpid();
    pid_ = ::fork();
    if (pid_ == 0) {  // only async-signal-safe calls until exec
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);
      if (::getppid() != parent) ::_exit(127);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      ::close_range(3, ~0U, 0);  // nothing of the test's (its pipes, sockets) leaks into the child
      ::execve(argv[0], argv.data(), environ);
      ::_exit(127);
    }
    ::close(fd);
    if (pid_ < 0) throw std::runtime_error("cannot fork for " + args[0]);
  }

  // Sends `sig` and reaps the process; returns its wait status (or -1 when not running).
  int stop(int sig = SIGTERM) { return stopChild(pid_, sig); }

  // True while the child has not exited (reaps it when it has).
  bool running() {
    if (pid_ <= 0) return false;
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      return false;
    }
    return true;
  }

  pid_t pid() const { return pid_; }
  const fs::path& log() const { return log_; }

 private:
  pid_t pid_ = -1;
  fs::path log_;
};

// patina-server as a ChildProcess (so it dies with the test), its port read from the
// "listening on http://ADDR:P/" line of its log.
class ClusterServer {
 public:
  void start(const fs::path& data_dir, const fs::path& log, const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = serverCommand(data_dir, extra);
    std::error_code ec;
    fs::remove(log, ec);
    process_.start(args, log);
    for (int i = 0; i < 400 && process_.running(); ++i) {
      std::string text = readFile(log);
      auto at = text.find("listening on http://");
      auto end = text.find('\n', at);
      if (at != std::string::npos && end != std::string::npos) {
        std::string line = text.substr(at, end - at);
        port_ = static_cast<unsigned short>(std::stoi(line.substr(line.rfind(':') + 1)));
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    throw std::runtime_error("patina-server did not start: " + readFile(log));
  }
  int stop(int sig = SIGTERM) { return process_.stop(sig); }
  pid_t pid() const { return process_.pid(); }
  unsigned short port() const { return port_; }
  const fs::path& log() const { return process_.log(); }

 private:
  ChildProcess process_;
  unsigned short port_ = 0;
};

// deploy/nginx/patina.conf with its ${PATINA_…} placeholders filled, as `envsubst` would.
inline std::string nginxConfig(const fs::path& prefix, unsigned short listen_port,
                               const std::vector<unsigned short>& upstream_ports, const fs::path& blob_root) {
  std::string upstreams;
  for (unsigned short port : upstream_ports) {
    upstreams.append("server 127.0.0.1:").append(std::to_string(port)).append(" max_fails=1 fail_timeout=30s;\n    ");
  }
  const char* user = std::getenv("USER");
  std::string conf = readFile(fs::path(PATINA_SOURCE_DIR) / "deploy" / "nginx" / "patina.conf");
  const std::map<std::string, std::string> values = {
      {"PATINA_NGINX_PREFIX", prefix.string()},
      {"PATINA_NGINX_USER", ::geteuid() == 0 ? "root" : (user != nullptr ? user : "nobody")},
      {"PATINA_LISTEN", "127.0.0.1:" + std::to_string(listen_port)},
      {"PATINA_UPSTREAMS", upstreams},
      {"PATINA_BLOB_ROOT", blob_root.string()},
      {"PATINA_MAX_UPLOAD", "1g"}};
  // Line by line; comments are copied as they are (the header's envsubst example names them).
  std::string out;
  std::istringstream lines(conf);
  for (std::string line; std::getline(lines, line);) {
    std::size_t first = line.find_first_not_of(' ');
    std::size_t at = 0;
    if (first != std::string::npos && line[first] == '#') at = line.size();
    out.append(line, 0, at);
    for (std::size_t open = line.find("${", at); open != std::string::npos; open = line.find("${", at)) {
      std::size_t close = line.find('}', open);
      std::string name = line.substr(open + 2, close - open - 2);
      out.append(line, at, open - at);
      auto it = values.find(name);
      if (it == values.end()) throw std::runtime_error("deploy/nginx/patina.conf: unknown placeholder " + name);
      out.append(it->second);
      at = close + 1;
    }
    if (at < line.size()) out.append(line, at, std::string::npos);
    out.append("\n");
  }
  return out;
}

// nginx as a foreground process (`nginx -p DIR -c DIR/nginx.conf -g 'daemon off; master_process off;'`):
// one process, so PR_SET_PDEATHSIG ends all of nginx if the test dies (a master's workers would
// outlive it). The configuration is the deployed one otherwise.
class NginxProcess {
 public:
  void start(const fs::path& prefix, const std::vector<unsigned short>& upstream_ports, const fs::path& blob_root) {
    prefix_ = prefix;
    fs::create_directories(prefix / "tmp");
    port_ = freeLoopbackPort();
    std::ofstream(prefix / "nginx.conf") << nginxConfig(prefix, port_, upstream_ports, blob_root);
    process_.start({"/usr/sbin/nginx", "-p", prefix.string(), "-c", (prefix / "nginx.conf").string(), "-g",
                    "daemon off; master_process off;"},
                   prefix / "nginx.out");
    for (int i = 0; i < 200; ++i) {
      try {
        if (httpRequest(port_, http::verb::get, "/nginx-health").status == 200) return;
      } catch (const std::exception&) {
        // not listening yet
      }
      if (!process_.running()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    throw std::runtime_error("nginx did not start: " + readFile(prefix / "nginx.out") + readFile(prefix / "error.log"));
  }
  void stop() { process_.stop(SIGTERM); }
  unsigned short port() const { return port_; }
  std::string errorLog() const { return readFile(prefix_ / "error.log"); }

 private:
  fs::path prefix_;
  unsigned short port_ = 0;
  ChildProcess process_;
};

// The descriptors of `pid` that are open on a path containing `needle`.
inline bool holdsFile(pid_t pid, const std::string& needle) {
  std::error_code ec;
  for (const auto& fd : fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec)) {
    std::string target = fs::read_symlink(fd.path(), ec).string();
    if (!ec && target.find(needle) != std::string::npos) return true;
  }
  return false;
}

}  // namespace patina::testing
