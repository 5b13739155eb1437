// PostgresFixture: a real PostgreSQL 15 server that a test starts for itself and stops at the
// end (Debian postgresql-15, binaries in /usr/lib/postgresql/15/bin or $PATINA_PG_BIN). The
// cluster lives in a fresh temp dir (its unix socket too) and listens on a free 127.0.0.1 port
// with trust auth for user "patina"; no service is left running, nothing outside the temp dir
// is touched except a cached initdb template under the temp directory (initdb once, copy after).
// When the test runs as root, the server runs as the `postgres` system user (initdb refuses
// root).
//
//   patina::testsupport::PostgresFixture pg;
//   std::string url = pg.start();            // "postgresql://patina@127.0.0.1:PORT/postgres"
//   ASSERT_FALSE(url.empty()) << pg.error();
//   std::string db = pg.createDatabase("t1");  // a fresh database's URL
//   pg.restart();                            // fast stop (every connection cut) + start again
//   pg.stop();                               // also done by the destructor
//
// Tests that need one server per process and a database per test use sharedPostgres() and
// freshDatabase() instead.
#pragma once

#include <string>

namespace patina::testsupport {

class PostgresFixture {
 public:
  PostgresFixture() = default;
  ~PostgresFixture();
  PostgresFixture(const PostgresFixture&) = delete;
  PostgresFixture& operator=(const PostgresFixture&) = delete;

  // Starts a fresh cluster; returns the URL of its `postgres` database, "" on failure (error()).
  std::string start();
  // Stops the server (pg_ctl stop -m fast) and deletes the temp dir. Safe to call twice.
  void stop();
  // Stops the server, cutting every connection, and starts it again on the same port and data.
  bool restart();
  // Stops the server without deleting its data (startServer() brings it back).
  bool stopServer();
  bool startServer();
  // CREATE DATABASE `name` ([a-z0-9_]+); returns its URL, "" on failure (error()).
  std::string createDatabase(const std::string& name);

  const std::string& url() const { return url_; }
  int port() const { return port_; }
  const std::string& error() const { return error_; }
  // The folder of the cluster (data/, the socket, server.log).
  const std::string& directory() const { return dir_; }

 private:
  std::string urlFor(const std::string& database) const;

  std::string dir_;
  std::string url_;
  std::string error_;
  int port_ = 0;
  bool running_ = false;
};

// The one PostgreSQL server of this test process (ctest runs each test case as a process of its
// own, so one per case): started on first use, stopped when the process exits. Its url() is ""
// when it did not start (error() says why).
PostgresFixture& sharedPostgres();
// A fresh database on sharedPostgres() named `prefix`<pid>_<n>; its URL, "" when the server did
// not start or the database could not be created (sharedPostgres().error()).
std::string freshDatabase(const std::string& prefix);

}  // namespace patina::testsupport
