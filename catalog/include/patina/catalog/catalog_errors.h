// How a catalog says that its database cannot be reached now: PostgreSQL stopped, restarting,
// or the connection cut under a statement (postgres_catalog.h reconnects on a later call). Such
// a failure is an ioError whose message starts with kUnavailablePrefix; a caller that answers
// clients (patina-server) answers it with 503 and Retry-After instead of 500, since the same
// request succeeds once the catalog is back. SQLite never reports it (its file is local).
#pragma once

#include <string>
#include <string_view>

#include "patina/protocol/status.h"

namespace patina::catalog {

inline constexpr std::string_view kUnavailablePrefix = "catalog: PostgreSQL unavailable: ";

// ioError(kUnavailablePrefix + detail).
protocol::Status unavailableError(const std::string& detail);
// True for a Status made by unavailableError().
bool isUnavailable(const protocol::Status& status);

}  // namespace patina::catalog
