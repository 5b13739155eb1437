// Reader for published patina-model/1 files: see model_file.h.
#include "patina/catalog/model_file.h"

#include <sqlite3.h>

#include "patina/protocol/model_file_format.h"
#include "sqlite_statement.h"

namespace patina::catalog {

using protocol::Status;
using protocol::StatusOr;

ModelFile::ModelFile(sqlite3* db, std::string index_json, std::string scene_json)
    : db_(db), index_json_(std::move(index_json)), scene_json_(std::move(scene_json)) {}

ModelFile::~ModelFile() { sqlite3_close_v2(db_); }

StatusOr<std::unique_ptr<ModelFile>> ModelFile::open(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    return protocol::notFound(file.string() + ": no such model file");
  }
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
    std::string message = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close_v2(db);
    return protocol::ioError(file.string() + ": cannot open: " + message);
  }
  std::string format, index, scene;
  {
    Statement s(db, "SELECT key, value FROM meta WHERE key IN (?, ?, ?)");
    s.bind(1, std::string(protocol::kModelMetaFormat))
        .bind(2, std::string(protocol::kModelMetaIndex))
        .bind(3, std::string(protocol::kModelMetaScene));
    while (s.step()) {
      std::string key = s.text(0);
      if (key == protocol::kModelMetaFormat) format = s.text(1);
      if (key == protocol::kModelMetaIndex) index = s.text(1);
      if (key == protocol::kModelMetaScene) scene = s.text(1);
    }
    if (!s.ok() || s.failed()) {
      Status st = protocol::unsupported(file.string() + ": not a " + protocol::kModelFileFormat + " file (" +
                                        sqlite3_errmsg(db) + ")");
      sqlite3_close_v2(db);
      return st;
    }
  }
  if (format != protocol::kModelFileFormat) {
    sqlite3_close_v2(db);
    return protocol::unsupported(file.string() + ": format '" + format + "' is not " + protocol::kModelFileFormat);
  }
  return std::unique_ptr<ModelFile>(new ModelFile(db, std::move(index), std::move(scene)));
}

StatusOr<Chunk> ModelFile::chunk(std::int64_t node_id) {
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT chunk, sha256 FROM nodes WHERE id = ?");
  s.bind(1, node_id);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read node " + std::to_string(node_id));
    return protocol::notFound("node " + std::to_string(node_id) + " not found");
  }
  Chunk c;
  c.bytes = std::make_shared<const std::string>(s.blob(0));
  c.sha256 = s.text(1);
  return c;
}

}  // namespace patina::catalog
