// The published versions the server has opened (OpenVersion), kept with their chunks in
// memory up to a byte budget, at most a number of them open at once (VersionCache).
#pragma once

#include <atomic>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <shared_mutex>
#include <string>
#include <unordered_map>

#include "patina/catalog/catalog.h"
#include "patina/catalog/model_file.h"

namespace patina::server {

// How old (ms) the model row behind an open version may be before get() reads it again: a
// visibility change or a delete made through another server sharing the catalog reaches this
// one's open versions within this time (through this server: at once, setVisibility/forgetModel).
inline constexpr std::int64_t kVisibilityRecheckMs = 1000;

// One published version, opened once and kept: index (and its gzip), ETag, and chunks cached
// in memory up to a byte budget shared by all versions.
struct OpenVersion {
  std::int64_t model_id = 0;
  int number = 0;
  std::atomic<bool> is_public{true};        // the model's visibility (PATCH /api/models/{id} changes it)
  std::atomic<std::int64_t> checked_ms{0};  // steady-clock ms when the model row was last read
  std::unique_ptr<catalog::ModelFile> file;
  std::string index_etag;
  std::string index_gzip;
  std::shared_mutex chunks_mutex;
  std::unordered_map<std::int64_t, catalog::Chunk> chunks;
  bool evicted = false;  // left the cache (under chunks_mutex): its chunks are no longer kept
};

// At most `max_open` versions stay open (a descriptor, the index and its gzip, cached chunks
// each): past that the least recently used one is closed once its last request is done (it is
// opened again when asked for). Without the bound every version ever served stayed open, one
// descriptor each, until the server ran out of them (the soak, tests/soak/soak_test.cpp).
class VersionCache {
 public:
  explicit VersionCache(std::size_t chunk_budget_bytes, std::size_t max_open = 128)
      : budget_(chunk_budget_bytes), max_open_(max_open == 0 ? 1 : max_open) {}
  // The version `number` of `model_id`, opened from DATA/<path>.
  protocol::StatusOr<std::shared_ptr<OpenVersion>> get(catalog::Catalog& catalog, const std::filesystem::path& data_dir,
                                                       std::int64_t model_id, int number);
  // The model row is read again when the entry is older than kVisibilityRecheckMs: a model that
  // became private answers as private, one that is gone is dropped (notFound "model 7 not found").
  protocol::StatusOr<catalog::Chunk> chunk(OpenVersion& version, std::int64_t node_id);
  // PATCH through this server: every open version of the model takes the new visibility now.
  void setVisibility(std::int64_t model_id, bool is_public);
  // DELETE through this server: the model's open versions are closed (their chunks freed).
  void forgetModel(std::int64_t model_id);

 private:
  struct Entry {
    std::shared_ptr<OpenVersion> version;
    std::uint64_t used = 0;  // tick_ at the last get()
  };
  // Drops the least recently used entries past max_open_ (under mutex_).
  void evictLocked();

  std::mutex mutex_;
  std::map<std::pair<std::int64_t, int>, Entry> versions_;
  std::uint64_t tick_ = 0;
  std::size_t budget_;
  std::size_t max_open_;
  std::atomic<std::size_t> cached_bytes_{0};
};

}  // namespace patina::server
