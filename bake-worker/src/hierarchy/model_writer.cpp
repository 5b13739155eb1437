#include "hierarchy/model_writer.h"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include <openssl/evp.h>
#include <sqlite3.h>

#include "failpoint.h"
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

// The chunks of `contents`, from memory or from the spill, one at a time.
class ChunkSource {
 public:
  explicit ChunkSource(const ModelFileContents& contents) : contents_(contents) {}
  std::size_t count() const {
    if (contents_.chunks) return contents_.chunks->size();
    return contents_.chunk_store ? contents_.chunk_store->count() : 0;
  }
  std::uint64_t size(std::size_t id) const {
    if (contents_.chunks) return (*contents_.chunks)[id].size();
    return contents_.chunk_store->size(id);
  }
  // The bytes of chunk `id`, valid until the next call.
  const std::vector<std::uint8_t>& get(std::size_t id) {
    if (contents_.chunks) return (*contents_.chunks)[id];
    contents_.chunk_store->read(id, buffer_);
    return buffer_;
  }

 private:
  const ModelFileContents& contents_;
  std::vector<std::uint8_t> buffer_;
};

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
    ChunkSource chunks(contents);
    for (std::size_t id = 0; id < chunks.count() && ok; ++id) {
      const auto& chunk = chunks.get(id);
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

// Writes all of `size` bytes to `fd`; the system's reason when it cannot (disk full, a file size
// limit).
protocol::Status writeAll(int fd, const std::uint8_t* data, std::size_t size, const std::filesystem::path& out,
                          const std::string& file) {
  std::size_t done = 0;
  while (done < size) {
    ssize_t n = ::write(fd, data + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      std::string reason = n < 0 ? std::strerror(errno) : "no space written";
      std::string message = out.string();
      message.append(": cannot write ").append(file).append(": ").append(reason);
      return protocol::ioError(message);
    }
    done += static_cast<std::size_t>(n);
  }
  return protocol::Status::ok();
}

// The two files of a pack: the chunks back to back, then the index document; fsynced, closed.
protocol::Status writePackFile(int fd, const std::filesystem::path& out, const std::string& file, ChunkSource* chunks,
                               const std::string* text) {
  protocol::Status status = protocol::Status::ok();
  for (std::size_t id = 0; chunks && id < chunks->count() && status.isOk(); ++id) {
    const auto& chunk = chunks->get(id);
    status = writeAll(fd, chunk.data(), chunk.size(), out, file);
  }
  if (status.isOk() && text)
    status = writeAll(fd, reinterpret_cast<const std::uint8_t*>(text->data()), text->size(), out, file);
  if (status.isOk() && ::fsync(fd) != 0)
    status = protocol::ioError(out.string() + ": cannot fsync " + file + ": " + std::strerror(errno));
  if (::close(fd) != 0 && status.isOk())
    status = protocol::ioError(out.string() + ": cannot close " + file + ": " + std::strerror(errno));
  return status;
}

// An anonymous file in `dir` (O_TMPFILE), or -1 (errno set) where the file system has none.
int anonymousFile(const std::filesystem::path& dir) {
  return ::open(dir.c_str(), O_TMPFILE | O_WRONLY | O_CLOEXEC, 0644);
}

// Gives an anonymous file the name `target` (through /proc/self/fd, no privilege needed).
bool linkAnonymous(int fd, const std::filesystem::path& target) {
  const std::string self = "/proc/self/fd/" + std::to_string(fd);
  return ::linkat(AT_FDCWD, self.c_str(), AT_FDCWD, target.c_str(), AT_SYMLINK_FOLLOW) == 0;
}

protocol::Status writePack(const std::filesystem::path& tmp, const std::filesystem::path& out,
                           const ModelFileContents& contents) {
  ChunkSource chunks(contents);
  std::vector<std::uint64_t> sizes(chunks.count());
  for (std::size_t id = 0; id < sizes.size(); ++id) sizes[id] = chunks.size(id);
  auto packed = packIndex(contents.index, sizes);
  if (!packed.isOk()) return protocol::invalidArgument(out.string() + ": " + packed.status().message());
  nlohmann::json document = packed->toJson();
  if (!contents.scene.is_null()) document["scene"] = contents.scene;
  const std::string index = document.dump();
  const std::string pack_name = protocol::kModelPackChunksFile, index_name = protocol::kModelPackIndexFile;
  std::error_code ec;

  // Both files as anonymous files first: a kill while they are written leaves nothing.
  const std::filesystem::path dir = tmp.parent_path();
  int pack_fd = anonymousFile(dir);
  if (pack_fd >= 0) {
    int index_fd = anonymousFile(dir);
    if (index_fd < 0) {
      ::close(pack_fd);
      return protocol::ioError(out.string() + ": cannot create " + index_name + ": " + std::strerror(errno));
    }
    // Kept open for linkat: duplicates, since writePackFile closes the ones it writes.
    const int pack_keep = ::fcntl(pack_fd, F_DUPFD_CLOEXEC, 0), index_keep = ::fcntl(index_fd, F_DUPFD_CLOEXEC, 0);
    struct Closer {
      int a, b;
      ~Closer() {
        if (a >= 0) ::close(a);
        if (b >= 0) ::close(b);
      }
    } closer{pack_keep, index_keep};
    protocol::Status status = writePackFile(pack_fd, out, pack_name, &chunks, nullptr);
    protocol::Status index_status = writePackFile(index_fd, out, index_name, nullptr, &index);
    PATINA_RETURN_IF_ERROR(status);
    PATINA_RETURN_IF_ERROR(index_status);
    if (pack_keep < 0 || index_keep < 0) return protocol::ioError(out.string() + ": cannot keep the files open");
    failpoint("publish.filesWritten");
    std::filesystem::create_directory(tmp, ec);
    if (ec) return protocol::ioError(out.string() + ": cannot create " + tmp.filename().string() + ": " + ec.message());
    if (!linkAnonymous(pack_keep, tmp / pack_name) || !linkAnonymous(index_keep, tmp / index_name))
      return protocol::ioError(out.string() + ": cannot name the written files: " + std::strerror(errno));
    failpoint("publish.folderLinked");
    return fsyncPath(tmp, true);
  }
  if (errno != EOPNOTSUPP && errno != EISDIR && errno != EINVAL)
    return protocol::ioError(out.string() + ": cannot create " + pack_name + ": " + std::strerror(errno));
  // No O_TMPFILE here: the files are written inside the temporary folder.
  std::filesystem::create_directory(tmp, ec);
  if (ec) return protocol::ioError(out.string() + ": cannot create " + tmp.filename().string() + ": " + ec.message());
  for (const std::string* name : {&pack_name, &index_name}) {
    const std::filesystem::path file = tmp / *name;
    int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) return protocol::ioError(out.string() + ": cannot create " + *name + ": " + std::strerror(errno));
    const bool is_pack = name == &pack_name;
    PATINA_RETURN_IF_ERROR(writePackFile(fd, out, *name, is_pack ? &chunks : nullptr, is_pack ? nullptr : &index));
  }
  return fsyncPath(tmp, true);
}

// Removes the temporaries ".<name>.tmp-<pid>-<n>" of writers to `out` whose process is gone (a
// killed bake); a live writer's (this process or another) is left alone.
void sweepStaleTemporaries(const std::filesystem::path& dir, const std::filesystem::path& out) {
  const std::string prefix = "." + out.filename().string() + ".tmp-";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const std::string rest = name.substr(prefix.size());
    const std::size_t dash = rest.find('-');
    if (dash == 0 || dash == std::string::npos || rest.find_first_not_of("0123456789") != dash) continue;
    const long pid = std::strtol(rest.substr(0, dash).c_str(), nullptr, 10);
    if (pid <= 0 || (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH)) {
      std::error_code remove_ec;
      std::filesystem::remove_all(entry.path(), remove_ec);
    }
  }
}

}  // namespace

protocol::StatusOr<protocol::ModelIndex> packIndex(const protocol::ModelIndex& index,
                                                   const std::vector<std::vector<std::uint8_t>>& chunks) {
  std::vector<std::uint64_t> sizes(chunks.size());
  for (std::size_t id = 0; id < chunks.size(); ++id) sizes[id] = chunks[id].size();
  return packIndex(index, sizes);
}

protocol::StatusOr<protocol::ModelIndex> packIndex(const protocol::ModelIndex& index,
                                                   const std::vector<std::uint64_t>& chunk_bytes) {
  if (index.nodes.size() != chunk_bytes.size()) {
    return protocol::invalidArgument("index: has " + std::to_string(index.nodes.size()) + " nodes but there are " +
                                     std::to_string(chunk_bytes.size()) + " chunks");
  }
  protocol::ModelIndex out = index;
  std::uint64_t offset = 0;
  for (std::size_t id = 0; id < chunk_bytes.size(); ++id) {
    protocol::IndexNode& node = out.nodes[id];
    if (node.bytes != chunk_bytes[id]) {
      return protocol::invalidArgument("index.nodes[" + std::to_string(id) + "].bytes: is not the chunk's " +
                                       std::to_string(chunk_bytes[id]) + " bytes");
    }
    node.offset = offset;
    offset += chunk_bytes[id];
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
  sweepStaleTemporaries(dir, out);
  const std::filesystem::path tmp =
      dir / ("." + out.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(tmp, ec);
  if (out.extension() != ".sqlite") {
    protocol::Status status = writePack(tmp, out, contents);
    if (status.isOk()) {
      // A folder is not renamed over another: an existing one (an earlier bake of this target) is
      // swapped with the new one atomically, so `out` is always one whole version, and then
      // removed under the temporary name; where the exchange is not supported it goes first.
      if (::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, out.c_str(), RENAME_EXCHANGE) == 0) {
        std::filesystem::remove_all(tmp, ec);
        ec.clear();
      } else {
        std::filesystem::remove_all(out, ec);
        std::filesystem::rename(tmp, out, ec);
      }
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
