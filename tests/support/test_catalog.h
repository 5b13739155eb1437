// The catalog the integration tests run patina-server and its workers on
// (tests/integration/server_harness.h): by default the server's own default, the SQLite file
// DATA/patina.sqlite; with PATINA_TEST_CATALOG=postgresql (ctest's `pg.` registrations) a
// PostgreSQL server started once per test process (sharedPostgres()) and a fresh database for
// each data directory, so a test that restarts its server on the same directory finds its rows.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "patina/catalog/catalog.h"

namespace patina::testsupport {

// True when PATINA_TEST_CATALOG is "postgresql". Any other non-empty value is a mistake in the
// test registration and throws std::runtime_error naming it.
bool catalogIsPostgres();
// The catalog URL for `data_dir`: "sqlite:DATA/patina.sqlite", or on PostgreSQL the URL of the
// database created for this directory at the first call (the same URL at every later call).
// Throws std::runtime_error when PostgreSQL cannot start or the database cannot be created.
std::string catalogUrlFor(const std::filesystem::path& data_dir);
// The command-line arguments that select that catalog for patina-server and patina-bake:
// {} on SQLite (their default), {"--catalog", URL} on PostgreSQL.
std::vector<std::string> catalogArgsFor(const std::filesystem::path& data_dir);
// catalog::openCatalog(catalogUrlFor(data_dir)).
protocol::StatusOr<std::unique_ptr<catalog::Catalog>> openCatalogFor(const std::filesystem::path& data_dir);

// Runs one worker, `bake --data DIR --exit-when-idle` (lease 1 s, heartbeats every 200 ms, polls
// every 50 ms) on the test's catalog, with `extra` arguments, to its end; PATINA_FAILPOINT is
// `failpoint` (none when empty: an inherited one is dropped). Returns the wait status.
int runWorkerOnce(const std::filesystem::path& bake, const std::filesystem::path& data_dir,
                  const std::string& failpoint, const std::vector<std::string>& extra = {});

}  // namespace patina::testsupport
