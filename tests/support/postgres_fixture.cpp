// PostgresFixture (postgres_fixture.h): initdb once into a cached template, then per start a copy
// of it and `pg_ctl start` on a free loopback port.
#include "postgres_fixture.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <vector>

#include "test_files.h"

extern char** environ;

namespace patina::testsupport {

namespace fs = std::filesystem;

namespace {

std::string binDir() {
  const char* env = std::getenv("PATINA_PG_BIN");
  return env != nullptr && *env != 0 ? env : "/usr/lib/postgresql/15/bin";
}

// The system user the server runs as when we are root (initdb and postgres refuse root).
const passwd* serverUser() {
  if (::geteuid() != 0) return nullptr;
  return ::getpwnam("postgres");
}

// Runs argv (as the server user when root) with stdout+stderr appended to `log`; its exit code.
int run(std::vector<std::string> argv, const std::string& log) {
  if (const passwd* user = serverUser()) {
    argv.insert(argv.begin(), {"/usr/sbin/runuser", "-u", user->pw_name, "--"});
  }
  std::vector<char*> args;
  args.reserve(argv.size() + 1);
  for (std::string& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  pid_t pid = 0;
  int rc = posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return 127;
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid) return 127;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

void giveToServerUser(const fs::path& path) {
  if (const passwd* user = serverUser()) {
    std::error_code ec;
    for (const auto& e : fs::recursive_directory_iterator(path, ec)) {
      [[maybe_unused]] int rc = ::lchown(e.path().c_str(), user->pw_uid, user->pw_gid);
    }
    [[maybe_unused]] int rc = ::chown(path.c_str(), user->pw_uid, user->pw_gid);
  }
}

int freeLoopbackPort() {
  int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = 0;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0) {
    port = ntohs(addr.sin_port);
  }
  ::close(fd);
  return port;
}

// An initdb'd cluster to copy (initdb costs seconds, a copy milliseconds); built once per
// machine and user under a lock, then reused.
std::string templateCluster(std::string* error) {
  fs::path root = fs::temp_directory_path() / ("patina-pg15-template-" + std::to_string(::geteuid()));
  fs::path ready = root / "data" / "PG_VERSION";
  std::error_code ec;
  fs::create_directories(root, ec);
  giveToServerUser(root);
  int lock = ::open((root / "lock").c_str(), O_RDWR | O_CREAT, 0644);
  ::flock(lock, LOCK_EX);
  if (!fs::exists(ready)) {
    fs::remove_all(root / "building", ec);
    fs::create_directories(root / "building", ec);
    giveToServerUser(root / "building");
    std::string log = (root / "initdb.log").string();
    int rc = run({binDir() + "/initdb", "-D", (root / "building" / "data").string(), "-U", "patina", "--auth=trust",
                  "-E", "UTF8", "--no-locale", "--no-sync"},
                 log);
    if (rc != 0) {
      *error = "initdb failed (" + std::to_string(rc) + "): " + readFile(log);
    } else {
      fs::rename(root / "building" / "data", root / "data", ec);
      if (ec) *error = "cannot keep the initdb template: " + ec.message();
    }
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  return error->empty() ? (root / "data").string() : "";
}

}  // namespace

PostgresFixture::~PostgresFixture() { stop(); }

std::string PostgresFixture::urlFor(const std::string& database) const {
  return "postgresql://patina@127.0.0.1:" + std::to_string(port_) + "/" + database;
}

std::string PostgresFixture::start() {
  stop();
  error_.clear();
  std::string source = templateCluster(&error_);
  if (source.empty()) return "";
  std::error_code ec;
  dir_ = (fs::temp_directory_path() / ("patina-pg-" + std::to_string(::getpid()) + "-" +
                                       std::to_string(reinterpret_cast<std::uintptr_t>(this) & 0xffffff)))
             .string();
  fs::remove_all(dir_, ec);
  fs::create_directories(dir_, ec);
  fs::copy(source, fs::path(dir_) / "data", fs::copy_options::recursive, ec);
  if (ec) {
    error_ = "cannot copy the initdb template: " + ec.message();
    return "";
  }
  // Only the owner may read a data directory (postgres checks).
  fs::permissions(fs::path(dir_) / "data", fs::perms::owner_all, ec);
  giveToServerUser(dir_);
  port_ = freeLoopbackPort();
  if (!startServer()) return "";
  url_ = urlFor("postgres");
  return url_;
}

bool PostgresFixture::startServer() {
  std::string options =
      "-k " + dir_ + " -h 127.0.0.1 -p " + std::to_string(port_) + " -F -c max_connections=200 -c shared_buffers=32MB";
  std::string log = dir_ + "/pg_ctl.log";
  int rc = run({binDir() + "/pg_ctl", "-D", dir_ + "/data", "-l", dir_ + "/server.log", "-w", "-t", "60", "-o", options,
                "start"},
               log);
  if (rc != 0) {
    error_ = "pg_ctl start failed (" + std::to_string(rc) + "): " + readFile(log) + readFile(dir_ + "/server.log");
    return false;
  }
  running_ = true;
  return true;
}

bool PostgresFixture::stopServer() {
  if (!running_) return true;
  int rc =
      run({binDir() + "/pg_ctl", "-D", dir_ + "/data", "-m", "fast", "-w", "-t", "60", "stop"}, dir_ + "/pg_ctl.log");
  if (rc != 0) {
    error_ = "pg_ctl stop failed (" + std::to_string(rc) + "): " + readFile(dir_ + "/pg_ctl.log");
    return false;
  }
  running_ = false;
  return true;
}

bool PostgresFixture::restart() { return stopServer() && startServer(); }

void PostgresFixture::stop() {
  if (dir_.empty()) return;
  if (running_) {
    // If a stop fails (it should not), kill it so no server outlives the test.
    if (!stopServer()) {
      run({binDir() + "/pg_ctl", "-D", dir_ + "/data", "-m", "immediate", "-w", "stop"}, dir_ + "/pg_ctl.log");
      running_ = false;
    }
  }
  std::error_code ec;
  fs::remove_all(dir_, ec);
  dir_.clear();
  url_.clear();
}

std::string PostgresFixture::createDatabase(const std::string& name) {
  if (name.empty() || name.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789_") != std::string::npos) {
    error_ = "bad database name " + name;
    return "";
  }
  PGconn* conn = PQconnectdb(url_.c_str());
  if (PQstatus(conn) != CONNECTION_OK) {
    error_ = std::string("cannot connect: ") + PQerrorMessage(conn);
    PQfinish(conn);
    return "";
  }
  // CREATE DATABASE takes no parameters; the name is checked above to be a plain identifier.
  std::string sql = "CREATE DATABASE " + name;
  PGresult* r = PQexec(conn, sql.c_str());
  bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  if (!ok) error_ = std::string("CREATE DATABASE failed: ") + PQresultErrorMessage(r);
  PQclear(r);
  PQfinish(conn);
  return ok ? urlFor(name) : "";
}

PostgresFixture& sharedPostgres() {
  static PostgresFixture server;
  static const bool kStarted = !server.start().empty();
  (void)kStarted;
  return server;
}

std::string freshDatabase(const std::string& prefix) {
  PostgresFixture& server = sharedPostgres();
  if (server.url().empty()) return "";
  static int counter = 0;
  return server.createDatabase(prefix + std::to_string(::getpid()) + "_" + std::to_string(++counter));
}

}  // namespace patina::testsupport
