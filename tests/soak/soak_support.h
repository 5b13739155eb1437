// What the soak and fault tests (tests/soak/) share: samples of a process's resources from
// /proc, generated meshes as PLY bytes, tus uploads in pieces, and the check of a data directory
// against its SQLite catalog (every row's files exist and are whole, no file is left that no row
// names, no temporary is left), and the fault tests' server and model set-up. The tests run patina-server and its
// workers as real processes through tests/integration/server_harness.h.
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"

namespace patina::soak {

// The parts appended into one string (no temporaries per `+`).
template <typename... Parts>
std::string concat(const Parts&... parts) {
  std::string out;
  (out.append(parts), ...);
  return out;
}

namespace fs = std::filesystem;
using nlohmann::json;
namespace http = testing::http;

// One reading of /proc/<pid>: resident set (VmRSS, kB), threads, open descriptors. All -1 when
// the process is gone.
struct ProcSample {
  long rss_kb = -1;
  long threads = -1;
  long fds = -1;
};

inline ProcSample sampleProc(pid_t pid) {
  ProcSample s;
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) s.rss_kb = std::stol(line.substr(6));
    if (line.rfind("Threads:", 0) == 0) s.threads = std::stol(line.substr(8));
  }
  std::error_code ec;
  long n = 0;
  for (auto it = fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    ++n;
  }
  if (!ec) s.fds = n;
  return s;
}

// What a process's descriptors point to, counted: "socket" x 12, "/data/patina.sqlite" x 1, ...
// (for the message of a failed leak check).
inline std::string describeFds(pid_t pid) {
  std::map<std::string, int> kinds;
  std::error_code ec;
  for (auto it = fs::directory_iterator("/proc/" + std::to_string(pid) + "/fd", ec);
       !ec && it != fs::directory_iterator(); it.increment(ec)) {
    std::error_code link_ec;
    std::string target = fs::read_symlink(it->path(), link_ec).string();
    if (link_ec) continue;
    auto bracket = target.find(":[");
    if (bracket != std::string::npos) target = target.substr(0, bracket);
    ++kinds[target];
  }
  std::string out;
  for (const auto& [k, n] : kinds) out += k + " x " + std::to_string(n) + "; ";
  return out;
}

// The server's children that run patina-bake (a freshly spawned child still running the server's
// image is not a worker yet).
inline std::vector<pid_t> workerPids(const testing::ServerProcess& server) {
  std::vector<pid_t> out;
  for (pid_t child : server.children()) {
    std::error_code ec;
    auto exe = fs::read_symlink("/proc/" + std::to_string(child) + "/exe", ec);
    if (!ec && exe.filename() == "patina-bake") out.push_back(child);
  }
  return out;
}

// A generated mesh (bake-worker/src/generate, what `patina-bake generate` writes) as binary PLY.
inline std::string generatedPly(const fs::path& scratch, const std::string& kind, std::uint64_t triangles,
                                std::uint64_t seed) {
  auto mesh = bake::generateMesh({kind, triangles, seed});
  if (!mesh.isOk()) throw std::runtime_error("generateMesh: " + mesh.status().message());
  const fs::path file = scratch / ("gen-" + kind + "-" + std::to_string(seed) + ".ply");
  auto written = bake::writePly(*mesh, file);
  if (!written.isOk()) throw std::runtime_error("writePly: " + written.message());
  std::string bytes = testing::readFile(file);
  fs::remove(file);
  return bytes;
}

inline std::map<std::string, std::string> bearer(const std::string& token, std::map<std::string, std::string> h = {}) {
  h["Authorization"] = "Bearer " + token;
  return h;
}

// The server of the fault tests (kill_test, disk_full_test): one worker, no rate limit, and
// leases, heartbeats and polls short enough that a killed worker's job is retried within seconds;
// no orphan grace, so a dead publisher's leftovers are swept at once.
inline void startFaultServer(testing::ServerProcess& server, const fs::path& data_dir) {
  server.start(data_dir, {"--workers",         "1",
                          "--rate-per-minute", "0",
                          "--worker-arg",      "--lease-ms",
                          "--worker-arg",      "1500",
                          "--worker-arg",      "--heartbeat-ms",
                          "--worker-arg",      "200",
                          "--worker-arg",      "--poll-ms",
                          "--worker-arg",      "50",
                          "--worker-arg",      "--orphan-grace-ms",
                          "--worker-arg",      "0"});
}

// A new object model named `name` (POST /api/models as `staff`); its id, or 0 after a failed
// expectation naming the answer.
inline std::int64_t createModel(const testing::ServerProcess& server, const std::string& staff,
                                const std::string& name) {
  auto created = testing::httpRequest(
      server.port(), http::verb::post, "/api/models",
      json{{"name", name}, {"scene", {{"version", 1}, {"kind", "object"}, {"effects", json::object()}}}}.dump(),
      bearer(staff, {{"Content-Type", "application/json"}}));
  EXPECT_EQ(created.status, 201) << created.body;
  return created.json().value("id", std::int64_t{0});
}

inline std::map<std::string, std::string> tusHeaders(const std::string& token,
                                                     std::map<std::string, std::string> h = {}) {
  h["Tus-Resumable"] = "1.0.0";
  return bearer(token, std::move(h));
}

// The status of a raw HTTP exchange's answer ("HTTP/1.1 507 ..."); 0 when none came.
inline int rawStatus(const std::string& answer) {
  if (answer.size() < 12 || !answer.starts_with("HTTP/1.1 ")) return 0;
  return std::atoi(answer.substr(9, 3).c_str());
}

inline std::string rawBody(const std::string& answer) {
  auto end = answer.find("\r\n\r\n");
  return end == std::string::npos ? "" : answer.substr(end + 4);
}

// --- the data directory against its catalog ---------------------------------------------------

// Rows of one query of DATA/patina.sqlite, each column as text ("" for NULL).
inline std::vector<std::vector<std::string>> queryRows(const fs::path& data_dir, const std::string& sql) {
  sqlite3* db = nullptr;
  std::vector<std::vector<std::string>> rows;
  if (sqlite3_open_v2((data_dir / "patina.sqlite").c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close_v2(db);
    throw std::runtime_error("cannot open " + (data_dir / "patina.sqlite").string());
  }
  sqlite3_busy_timeout(db, 5000);
  sqlite3_stmt* s = nullptr;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK) {
    std::string why = sqlite3_errmsg(db);
    sqlite3_close_v2(db);
    throw std::runtime_error("query '" + sql + "': " + why);
  }
  int rc = 0;
  while ((rc = sqlite3_step(s)) == SQLITE_ROW) {
    std::vector<std::string> row;
    for (int c = 0; c < sqlite3_column_count(s); ++c) {
      const unsigned char* v = sqlite3_column_text(s, c);
      row.emplace_back(v ? reinterpret_cast<const char*>(v) : "");
    }
    rows.push_back(std::move(row));
  }
  std::string why = rc == SQLITE_DONE ? "" : sqlite3_errmsg(db);
  sqlite3_finalize(s);
  sqlite3_close_v2(db);
  if (!why.empty()) throw std::runtime_error("query '" + sql + "': " + why);
  return rows;
}

// What a data directory holds, checked against its catalog.
struct DataDirReport {
  std::vector<std::string> broken;   // a row whose files are missing, cut or wrong
  std::vector<std::string> orphans;  // a file no row names, or a temporary
  std::string text() const {
    std::string out;
    for (const auto& b : broken) out += "broken: " + b + "\n";
    for (const auto& o : orphans) out += "orphan: " + o + "\n";
    return out;
  }
};

// Every version row's folder holds an index.json that parses and the chunks.pack it points into
// (as long as the index says); every complete upload's blob uploads/<sha256> exists, has its
// length and hashes to its sha256; every partial upload has its pending blob, no longer than its
// length and at least its recorded offset; each job published at most one version; every file
// of DATA is one of those, the catalog's own, a committed bake-cache entry or something in
// `allowed` (relative paths); no temporary is left (*.tmp-*, a staging folder).
inline DataDirReport checkDataDir(const fs::path& data_dir, const std::set<std::string>& allowed = {}) {
  DataDirReport report;
  std::set<std::string> named;  // files rows name, relative to DATA
  std::set<std::string> version_folders;
  for (const auto& row : queryRows(data_dir, "SELECT model_id, number, path, job_id FROM versions ORDER BY id")) {
    const std::string& path = row[2];
    const std::string what = "version " + row[1] + " of model " + row[0] + " (" + path + ")";
    version_folders.insert(path + "/");
    const fs::path index_file = data_dir / path / "index.json";
    json index = json::parse(testing::readFile(index_file), nullptr, false);
    if (!fs::exists(index_file) || index.is_discarded() || !index.contains("nodes")) {
      report.broken.push_back(what + ": index.json is missing or does not parse");
      continue;
    }
    std::error_code ec;
    const auto pack_size = fs::file_size(data_dir / path / "chunks.pack", ec);
    if (ec) {
      report.broken.push_back(what + ": chunks.pack is missing");
      continue;
    }
    std::uint64_t end = 0;
    for (const auto& node : index["nodes"]) {
      if (node.contains("offset") && node.contains("bytes")) {
        end = std::max(end, node["offset"].get<std::uint64_t>() + node["bytes"].get<std::uint64_t>());
      }
    }
    if (end > pack_size) {
      report.broken.push_back(what + ": chunks.pack has " + std::to_string(pack_size) + " bytes, the index needs " +
                              std::to_string(end));
    }
  }
  for (const auto& row :
       queryRows(data_dir, "SELECT job_id, count(*) FROM versions GROUP BY job_id HAVING count(*) > 1")) {
    report.broken.push_back("job " + row[0] + " published " + row[1] + " versions");
  }
  for (const auto& row : queryRows(data_dir, "SELECT id, state, length, offset, sha256 FROM uploads")) {
    const std::string& id = row[0];
    const std::int64_t length = std::stoll(row[2]);
    const std::int64_t offset = std::stoll(row[3]);
    if (row[1] == "complete") {
      const std::string key = "uploads/" + row[4];
      named.insert(key);
      const std::string bytes = testing::readFile(data_dir / key);
      if (!fs::exists(data_dir / key)) {
        report.broken.push_back(concat("upload ", id, ": ", key, " is missing"));
      } else if (static_cast<std::int64_t>(bytes.size()) != length || catalog::sha256Hex(bytes) != row[4]) {
        report.broken.push_back(concat("upload ", id, ": ", key, " has ", std::to_string(bytes.size()),
                                       " bytes that do not hash to its name (length ", row[2], ")"));
      }
    } else {
      const std::string key = ".pending/uploads/partial/" + id;
      named.insert(key);
      std::error_code ec;
      const auto size = fs::file_size(data_dir / key, ec);
      if (ec) {
        report.broken.push_back(concat("partial upload ", id, ": ", key, " is missing"));
      } else if (static_cast<std::int64_t>(size) < offset || static_cast<std::int64_t>(size) > length) {
        report.broken.push_back(concat("partial upload ", id, ": ", key, " has ", std::to_string(size),
                                       " bytes, offset ", row[3], ", length ", row[2]));
      }
    }
  }
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(data_dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string rel = it->path().lexically_relative(data_dir).generic_string();
    const std::string name = it->path().filename().string();
    if (name.find(".tmp-") != std::string::npos) {
      report.orphans.push_back(rel + " (a writer's temporary)");
      continue;
    }
    if (rel.starts_with("staging/") && it.depth() == 1) {
      report.orphans.push_back(rel + " (a bake's scratch)");
      continue;
    }
    if (!it->is_regular_file()) continue;
    if (named.count(rel) || allowed.count(rel) || rel.starts_with("patina.sqlite")) continue;
    if (rel.starts_with("cache/model") && name.ends_with(".bin")) continue;  // committed bake-cache entries
    bool in_version = false;
    for (const auto& folder : version_folders) in_version = in_version || rel.starts_with(folder);
    if (in_version) continue;
    report.orphans.push_back(rel);
  }
  return report;
}

}  // namespace patina::soak
