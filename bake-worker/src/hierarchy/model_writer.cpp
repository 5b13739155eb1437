#include "hierarchy/model_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include <openssl/evp.h>
#include <sqlite3.h>

#include "patina/protocol/model_file_format.h"
#include "patina/protocol/stage_report.h"

namespace patina::bake {
namespace {

protocol::Status sqliteError(const std::filesystem::path& out, sqlite3* db, const std::string& what) {
  return protocol::ioError(out.string() + ": " + what + ": " + (db ? sqlite3_errmsg(db) : "out of memory"));
}

protocol::Status fsyncPath(const std::filesystem::path& path, bool directory) {
  int fd = ::open(path.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return protocol::ioError(path.string() + ": cannot open for fsync");
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return protocol::ioError(path.string() + ": fsync failed");
  return protocol::Status::ok();
}

protocol::Status writeDatabase(const std::filesystem::path& tmp, const std::filesystem::path& out,
                               const ModelFileContents& contents) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(tmp.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr) !=
      SQLITE_OK) {
    protocol::Status s = sqliteError(out, db, "cannot create " + tmp.filename().string());
    sqlite3_close_v2(db);
    return s;
  }
  struct Closer {
    sqlite3* db;
    ~Closer() { sqlite3_close_v2(db); }
  } closer{db};
  const std::string schema =
      std::string("PRAGMA journal_mode=OFF; PRAGMA synchronous=OFF;") + protocol::kModelFileSchemaSql + "BEGIN;";
  if (sqlite3_exec(db, schema.c_str(), nullptr, nullptr, nullptr) != SQLITE_OK) return sqliteError(out, db, "schema");
  auto prepare = [&](const char* sql, sqlite3_stmt** stmt) {
    return sqlite3_prepare_v2(db, sql, -1, stmt, nullptr) == SQLITE_OK;
  };
  {
    sqlite3_stmt* stmt = nullptr;
    if (!prepare("INSERT INTO meta(key, value) VALUES(?, ?)", &stmt)) return sqliteError(out, db, "meta");
    const std::string index = contents.index.toJson().dump();
    const std::string scene = contents.scene.dump();
    const std::pair<const char*, const std::string*> rows[] = {{protocol::kModelMetaIndex, &index},
                                                               {protocol::kModelMetaScene, &scene}};
    bool ok = true;
    auto insert = [&](const char* key, const std::string& value) {
      sqlite3_bind_text(stmt, 1, key, -1, SQLITE_STATIC);
      sqlite3_bind_text(stmt, 2, value.data(), static_cast<int>(value.size()), SQLITE_STATIC);
      ok = ok && sqlite3_step(stmt) == SQLITE_DONE;
      sqlite3_reset(stmt);
    };
    insert(protocol::kModelMetaFormat, std::string(protocol::kModelFileFormat));
    for (const auto& [key, value] : rows) insert(key, *value);
    sqlite3_finalize(stmt);
    if (!ok) return sqliteError(out, db, "meta");
  }
  {
    sqlite3_stmt* stmt = nullptr;
    if (!prepare("INSERT INTO nodes(id, chunk, sha256) VALUES(?, ?, ?)", &stmt)) return sqliteError(out, db, "nodes");
    bool ok = true;
    for (std::size_t id = 0; contents.chunks && id < contents.chunks->size() && ok; ++id) {
      const auto& chunk = (*contents.chunks)[id];
      const std::string hash = sha256Hex(chunk.data(), chunk.size());
      sqlite3_bind_int64(stmt, 1, static_cast<sqlite3_int64>(id));
      sqlite3_bind_blob64(stmt, 2, chunk.data(), chunk.size(), SQLITE_STATIC);
      sqlite3_bind_text(stmt, 3, hash.c_str(), -1, SQLITE_TRANSIENT);
      ok = sqlite3_step(stmt) == SQLITE_DONE;
      sqlite3_reset(stmt);
    }
    sqlite3_finalize(stmt);
    if (!ok) return sqliteError(out, db, "nodes");
  }
  {
    sqlite3_stmt* stmt = nullptr;
    if (!prepare("INSERT INTO stats(stage, seconds, metrics) VALUES(?, ?, ?)", &stmt))
      return sqliteError(out, db, "stats");
    bool ok = true;
    for (std::size_t i = 0; i < contents.stats.size(); ++i) {
      auto record = protocol::StageRecord::fromJson(contents.stats[i], "stats[" + std::to_string(i) + "]");
      if (!record.isOk()) {
        sqlite3_finalize(stmt);
        return protocol::invalidArgument(out.string() + ": " + record.status().message());
      }
      const std::string& name = record->name;
      const std::string metrics = record->metrics.value_or(nlohmann::json::object()).dump();
      sqlite3_bind_text(stmt, 1, name.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_double(stmt, 2, record->seconds);
      sqlite3_bind_text(stmt, 3, metrics.c_str(), -1, SQLITE_TRANSIENT);
      ok = ok && sqlite3_step(stmt) == SQLITE_DONE;
      sqlite3_reset(stmt);
    }
    sqlite3_finalize(stmt);
    if (!ok) return sqliteError(out, db, "stats");
  }
  if (sqlite3_exec(db, "COMMIT;", nullptr, nullptr, nullptr) != SQLITE_OK) return sqliteError(out, db, "commit");
  return protocol::Status::ok();
}

// Writes `bytes` pieces to a new file `file` and fsyncs it; a short write (disk full, a file size
// limit) fails with the system's reason.
protocol::Status writeWholeFile(const std::filesystem::path& out, const std::filesystem::path& file,
                                const std::vector<std::pair<const std::uint8_t*, std::size_t>>& pieces) {
  int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0)
    return protocol::ioError(out.string() + ": cannot create " + file.filename().string() + ": " +
                             std::strerror(errno));
  for (const auto& [data, size] : pieces) {
    std::size_t done = 0;
    while (done < size) {
      ssize_t n = ::write(fd, data + done, size - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        std::string reason = n < 0 ? std::strerror(errno) : "no space written";
        ::close(fd);
        return protocol::ioError(out.string() + ": cannot write " + file.filename().string() + ": " + reason);
      }
      done += static_cast<std::size_t>(n);
    }
  }
  if (::fsync(fd) != 0) {
    std::string reason = std::strerror(errno);
    ::close(fd);
    return protocol::ioError(out.string() + ": cannot fsync " + file.filename().string() + ": " + reason);
  }
  if (::close(fd) != 0) {
    return protocol::ioError(out.string() + ": cannot close " + file.filename().string() + ": " + std::strerror(errno));
  }
  return protocol::Status::ok();
}

protocol::Status writePack(const std::filesystem::path& tmp, const std::filesystem::path& out,
                           const ModelFileContents& contents) {
  static const std::vector<std::vector<std::uint8_t>> kNoChunks;
  const auto& chunks = contents.chunks ? *contents.chunks : kNoChunks;
  auto packed = packIndex(contents.index, chunks);
  if (!packed.isOk()) return protocol::invalidArgument(out.string() + ": " + packed.status().message());
  nlohmann::json document = packed->toJson();
  if (!contents.scene.is_null()) document["scene"] = contents.scene;
  std::error_code ec;
  std::filesystem::create_directory(tmp, ec);
  if (ec) return protocol::ioError(out.string() + ": cannot create " + tmp.filename().string() + ": " + ec.message());
  std::vector<std::pair<const std::uint8_t*, std::size_t>> pieces;
  pieces.reserve(chunks.size());
  for (const auto& chunk : chunks) pieces.emplace_back(chunk.data(), chunk.size());
  PATINA_RETURN_IF_ERROR(writeWholeFile(out, tmp / protocol::kModelPackChunksFile, pieces));
  const std::string index = document.dump();
  PATINA_RETURN_IF_ERROR(writeWholeFile(out, tmp / protocol::kModelPackIndexFile,
                                        {{reinterpret_cast<const std::uint8_t*>(index.data()), index.size()}}));
  return fsyncPath(tmp, true);
}

}  // namespace

protocol::StatusOr<protocol::ModelIndex> packIndex(const protocol::ModelIndex& index,
                                                   const std::vector<std::vector<std::uint8_t>>& chunks) {
  if (index.nodes.size() != chunks.size()) {
    return protocol::invalidArgument("index: has " + std::to_string(index.nodes.size()) + " nodes but there are " +
                                     std::to_string(chunks.size()) + " chunks");
  }
  protocol::ModelIndex out = index;
  std::uint64_t offset = 0;
  for (std::size_t id = 0; id < chunks.size(); ++id) {
    protocol::IndexNode& node = out.nodes[id];
    if (node.bytes != chunks[id].size()) {
      return protocol::invalidArgument("index.nodes[" + std::to_string(id) + "].bytes: is not the chunk's " +
                                       std::to_string(chunks[id].size()) + " bytes");
    }
    node.offset = offset;
    offset += chunks[id].size();
  }
  out.format = protocol::kModelPackFormat;
  out.pack = protocol::kModelPackChunksFile;
  return out;
}

std::string sha256Hex(const std::uint8_t* data, std::size_t size) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(data, size, digest, &length, EVP_sha256(), nullptr);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 15]);
  }
  return hex;
}

protocol::Status writeModelFile(const std::filesystem::path& out, const ModelFileContents& contents) {
  static std::atomic<unsigned> counter{0};
  std::filesystem::path dir = out.parent_path().empty() ? std::filesystem::path(".") : out.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return protocol::ioError(out.string() + ": folder does not exist");
  const std::filesystem::path tmp =
      dir / ("." + out.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(tmp, ec);
  if (out.extension() != ".sqlite") {
    protocol::Status status = writePack(tmp, out, contents);
    if (status.isOk()) {
      // A folder is not renamed over another: a leftover of an earlier attempt goes first.
      std::filesystem::remove_all(out, ec);
      std::filesystem::rename(tmp, out, ec);
      if (ec) status = protocol::ioError(out.string() + ": cannot rename into place: " + ec.message());
    }
    if (!status.isOk()) {
      std::filesystem::remove_all(tmp, ec);
      return status;
    }
    return fsyncPath(dir, true);
  }
  protocol::Status status = writeDatabase(tmp, out, contents);
  if (status.isOk()) status = fsyncPath(tmp, false);
  if (status.isOk()) {
    std::filesystem::rename(tmp, out, ec);
    if (ec) status = protocol::ioError(out.string() + ": cannot rename into place: " + ec.message());
  }
  if (!status.isOk()) {
    std::filesystem::remove(tmp, ec);
    return status;
  }
  return fsyncPath(dir, true);
}

}  // namespace patina::bake
