// VersionCache: published versions opened once, their chunks kept up to a byte budget.
#include "version_cache.h"

#include <algorithm>

#include "http_util.h"

namespace patina::server {

namespace fs = std::filesystem;
using protocol::StatusOr;

StatusOr<std::shared_ptr<OpenVersion>> VersionCache::get(catalog::Catalog& catalog, const fs::path& data_dir,
                                                         std::int64_t model_id, int number) {
  {
    std::lock_guard lock(mutex_);
    auto it = versions_.find({model_id, number});
    if (it != versions_.end()) {
      it->second.used = ++tick_;
      return it->second.version;
    }
  }
  PATINA_ASSIGN_OR_RETURN(catalog::Model model, catalog.model(model_id));
  PATINA_ASSIGN_OR_RETURN(catalog::Version version, catalog.versionByNumber(model_id, number));
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<catalog::ModelFile> file, catalog::ModelFile::open(data_dir / version.path));
  auto open = std::make_shared<OpenVersion>();
  open->model_id = model_id;
  open->number = number;
  open->is_public = model.is_public;
  open->index_etag = strongEtag(catalog::sha256Hex(file->indexJson()));
  open->index_gzip = gzipCompress(file->indexJson());
  open->file = std::move(file);
  std::lock_guard lock(mutex_);
  auto [it, inserted] = versions_.emplace(std::make_pair(model_id, number), Entry{open, 0});
  it->second.used = ++tick_;
  std::shared_ptr<OpenVersion> out = it->second.version;
  evictLocked();
  return out;
}

void VersionCache::evictLocked() {
  while (versions_.size() > max_open_) {
    auto oldest = versions_.begin();
    for (auto it = versions_.begin(); it != versions_.end(); ++it) {
      if (it->second.used < oldest->second.used) oldest = it;
    }
    std::shared_ptr<OpenVersion> gone = std::move(oldest->second.version);
    versions_.erase(oldest);
    // Its chunks leave the budget now; the file closes when the last request holding it ends.
    std::unique_lock chunks_lock(gone->chunks_mutex);
    gone->evicted = true;
    std::size_t bytes = 0;
    for (const auto& [id, chunk] : gone->chunks) bytes += chunk.bytes->size();
    gone->chunks.clear();
    cached_bytes_ -= std::min(bytes, cached_bytes_.load());
  }
}

StatusOr<catalog::Chunk> VersionCache::chunk(OpenVersion& version, std::int64_t node_id) {
  {
    std::shared_lock lock(version.chunks_mutex);
    auto it = version.chunks.find(node_id);
    if (it != version.chunks.end()) return it->second;
  }
  PATINA_ASSIGN_OR_RETURN(catalog::Chunk chunk, version.file->chunk(node_id));
  // Published versions are immutable: a cached chunk never goes stale. Past the budget, chunks
  // are read from the file each time instead.
  if (cached_bytes_.load() + chunk.bytes->size() <= budget_) {
    std::unique_lock lock(version.chunks_mutex);
    if (!version.evicted && version.chunks.emplace(node_id, chunk).second) cached_bytes_ += chunk.bytes->size();
  }
  return chunk;
}

}  // namespace patina::server
