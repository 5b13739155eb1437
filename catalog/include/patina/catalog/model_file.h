// Reader for one published, immutable baked version: a `patina-model/1` SQLite file
// (docs/architecture.md): meta(key, value) with 'format', 'index', 'scene'; nodes(id, chunk,
// sha256). Opened read-only; safe to share between threads. The bytes come from our own bake
// workers, but a file that is not patina-model/1 is rejected with a Status, never asserted on.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>

#include "patina/protocol/model_file_format.h"
#include "patina/protocol/status.h"

struct sqlite3;

namespace patina::catalog {

inline constexpr const char* kModelFileFormat = protocol::kModelFileFormat;  // protocol/model_file_format.h

struct Chunk {
  std::shared_ptr<const std::string> bytes;  // the node's Draco patches, concatenated
  std::string sha256;                        // hex; the strong ETag is "\"<sha256>\""
};

class ModelFile {
 public:
  // Fails with notFound when `file` is absent, unsupported when its meta.format is not
  // patina-model/1 ("<file>: format 'x' is not patina-model/1").
  static protocol::StatusOr<std::unique_ptr<ModelFile>> open(const std::filesystem::path& file);
  ~ModelFile();
  ModelFile(const ModelFile&) = delete;
  ModelFile& operator=(const ModelFile&) = delete;

  const std::string& indexJson() const { return index_json_; }
  const std::string& sceneJson() const { return scene_json_; }
  // The chunk of node `node_id`; notFound "node 12 not found" when absent.
  protocol::StatusOr<Chunk> chunk(std::int64_t node_id);

 private:
  ModelFile(sqlite3* db, std::string index_json, std::string scene_json);
  sqlite3* db_;
  std::mutex mutex_;
  std::string index_json_;
  std::string scene_json_;
};

}  // namespace patina::catalog
