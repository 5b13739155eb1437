// VersionCache: published versions opened once, their chunks kept up to a byte budget; at most
// max_open_ versions open (least recently used closed first); a model's row re-read once an
// entry is older than kVisibilityRecheckMs.
#include "version_cache.h"

#include <algorithm>
#include <chrono>

#include "http_util.h"

namespace patina::server {

namespace fs = std::filesystem;
using protocol::StatusOr;

namespace {
std::int64_t steadyMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Frees what an entry's chunks took of the budget (under the cache's mutex).
std::size_t dropChunks(OpenVersion& version) {
  std::unique_lock chunks_lock(version.chunks_mutex);
  version.evicted = true;
  std::size_t bytes = 0;
  for (const auto& [id, chunk] : version.chunks) bytes += chunk.bytes->size();
  version.chunks.clear();
  return bytes;
}
}  // namespace

StatusOr<std::shared_ptr<OpenVersion>> VersionCache::get(catalog::Catalog& catalog, const fs::path& data_dir,
                                                         std::int64_t model_id, int number) {
  const std::int64_t now = steadyMs();
  std::shared_ptr<OpenVersion> known;
  {
    std::lock_guard lock(mutex_);
    auto it = versions_.find({model_id, number});
    if (it != versions_.end()) {
      it->second.used = ++tick_;
      known = it->second.version;
    }
  }
  if (known) {
    std::int64_t checked = known->checked_ms.load();
    // One caller re-reads the row; the others answer from what was known until it has.
    if (now - checked < kVisibilityRecheckMs || !known->checked_ms.compare_exchange_strong(checked, now)) return known;
    auto model = catalog.model(model_id);
    if (model.isOk()) {
      known->is_public = model->is_public;
      return known;
    }
    if (model.status().code() != protocol::StatusCode::kNotFound) return known;  // the catalog is away: keep serving
    forgetModel(model_id);
    return model.status();
  }
  PATINA_ASSIGN_OR_RETURN(catalog::Model model, catalog.model(model_id));
  PATINA_ASSIGN_OR_RETURN(catalog::Version version, catalog.versionByNumber(model_id, number));
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<catalog::ModelFile> file, catalog::ModelFile::open(data_dir / version.path));
  auto open = std::make_shared<OpenVersion>();
  open->model_id = model_id;
  open->number = number;
  open->is_public = model.is_public;
  open->checked_ms = now;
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
    const std::size_t bytes = dropChunks(*gone);
    cached_bytes_ -= std::min(bytes, cached_bytes_.load());
  }
}

void VersionCache::setVisibility(std::int64_t model_id, bool is_public) {
  std::lock_guard lock(mutex_);
  for (auto it = versions_.lower_bound({model_id, 0}); it != versions_.end() && it->first.first == model_id; ++it) {
    it->second.version->is_public = is_public;
  }
}

void VersionCache::forgetModel(std::int64_t model_id) {
  std::lock_guard lock(mutex_);
  auto it = versions_.lower_bound({model_id, 0});
  while (it != versions_.end() && it->first.first == model_id) {
    const std::size_t bytes = dropChunks(*it->second.version);
    cached_bytes_ -= std::min(bytes, cached_bytes_.load());
    it = versions_.erase(it);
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
