// Reader for one published, immutable baked version, in either format of
// protocol/model_file_format.h:
//   patina-model/1: a SQLite file, meta(key, value) with 'format', 'index', 'scene';
//                   nodes(id, chunk, sha256);
//   patina-model/2: a folder with index.json (the index, its "pack" and node offsets, the scene
//                   as its "scene" member) and chunks.pack (the chunks at those offsets).
// Opened read-only; safe to share between threads. The bytes come from our own bake workers, but
// a file that is neither format (or a pack shorter than its index says) is rejected with a Status,
// never asserted on.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "patina/protocol/model_file_format.h"
#include "patina/protocol/status.h"

struct sqlite3;

namespace patina::catalog {

inline constexpr const char* kModelFileFormat = protocol::kModelFileFormat;  // protocol/model_file_format.h

struct Chunk {
  std::shared_ptr<const std::string> bytes;  // the node's Draco patches, concatenated
  std::string sha256;                        // hex; the strong ETag is "\"<sha256>\""
};

// Where one node's chunk lies in a patina-model/2 pack.
struct PackRange {
  std::uint64_t offset = 0;
  std::uint64_t size = 0;
};

class ModelFile {
 public:
  // `file` is a patina-model/1 SQLite file or a patina-model/2 folder. Fails with notFound when
  // it is absent; unsupported when a file's meta.format is not patina-model/1 ("<file>: format
  // 'x' is not patina-model/1"), when a folder's index is not a valid patina-model/2 index
  // ("<dir>/index.json: ...") or when its pack is shorter than a node's range ("<dir>/chunks.pack:
  // node 3 ends at byte N, past the pack's M bytes").
  static protocol::StatusOr<std::unique_ptr<ModelFile>> open(const std::filesystem::path& file);
  ~ModelFile();
  ModelFile(const ModelFile&) = delete;
  ModelFile& operator=(const ModelFile&) = delete;

  // kModelFileFormat or protocol::kModelPackFormat.
  const std::string& format() const { return format_; }
  const std::string& indexJson() const { return index_json_; }
  const std::string& sceneJson() const { return scene_json_; }
  // The chunk of node `node_id`; notFound "node 12 not found" when absent.
  protocol::StatusOr<Chunk> chunk(std::int64_t node_id);
  // The hex SHA-256 of node `node_id`'s chunk (its strong ETag): for a pack read and hashed once,
  // then remembered. notFound as chunk().
  protocol::StatusOr<std::string> chunkSha256(std::int64_t node_id);

  // patina-model/2 only (nullopt / -1 for patina-model/1): the node's range in the pack, the
  // pack's open descriptor (read-only, owned by this object; for pread and sendfile) and size.
  std::optional<PackRange> packRange(std::int64_t node_id) const;
  int packDescriptor() const { return pack_fd_; }
  std::uint64_t packSize() const { return pack_size_; }
  // The hex SHA-256 of the whole pack file (its strong ETag), computed on first use.
  protocol::StatusOr<std::string> packSha256();

 private:
  ModelFile() = default;
  static protocol::StatusOr<std::unique_ptr<ModelFile>> openPack(const std::filesystem::path& dir);
  protocol::StatusOr<std::string> readPack(std::uint64_t offset, std::uint64_t size) const;

  std::string format_;
  sqlite3* db_ = nullptr;  // patina-model/1
  std::mutex mutex_;
  std::string index_json_;
  std::string scene_json_;
  std::filesystem::path pack_path_;  // patina-model/2
  int pack_fd_ = -1;
  std::uint64_t pack_size_ = 0;
  std::vector<PackRange> ranges_;          // by node id
  std::vector<std::string> chunk_sha256_;  // by node id; empty until computed (under mutex_)
  std::string pack_sha256_;                // under mutex_
};

}  // namespace patina::catalog
