// Version files under DATA (version_files.h).
#include "version_files.h"

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <system_error>
#include <vector>

#include "patina/blobstore/blob_store.h"

namespace patina::catalog {

namespace fs = std::filesystem;

std::string versionRelativePath(const fs::path& data_dir, const fs::path& placed) {
  return placed.lexically_normal().lexically_relative(data_dir.lexically_normal()).generic_string();
}

protocol::StatusOr<int> inPlaceVersionNumber(const fs::path& data_dir, std::int64_t model_id, int next_number,
                                             const fs::path& staged_file) {
  // The publisher owns n (it created those keys); n is past the last version, or another
  // publisher took it since (then it must try again). Numbers an unswept orphan holds are skipped.
  const fs::path model_folder = (data_dir / "models" / std::to_string(model_id)).lexically_normal();
  const fs::path staged = staged_file.lexically_normal();
  std::string name = staged.filename().string();
  if (name.ends_with(".sqlite")) name.resize(name.size() - 7);
  const bool numbered = !name.empty() && name.size() < 10 && name.find_first_not_of("0123456789") == std::string::npos;
  if (staged.parent_path() != model_folder || !numbered) {
    return protocol::failedPrecondition("catalog: a version is published in place, under " + model_folder.string() +
                                        "/<number> (through the blob store, or publishStagedVersion), not at " +
                                        staged.string());
  }
  const int claimed = std::stoi(name);
  if (claimed < next_number) {
    return protocol::failedPrecondition("catalog: version " + std::to_string(next_number) +
                                        " is the next version of model " + std::to_string(model_id) + ", not " +
                                        staged.filename().string());
  }
  return claimed;
}

namespace {

std::int64_t nowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// "job<digits>" → the id.
std::optional<std::int64_t> jobIdOfFolder(const std::string& name) {
  if (!name.starts_with("job") || name.size() <= 3 || name.size() >= 19 ||
      name.find_first_not_of("0123456789", 3) != std::string::npos) {
    return std::nullopt;
  }
  return static_cast<std::int64_t>(std::stoll(name.substr(3)));
}

// The newest write time of anything under `folder` (itself included), in Unix ms.
std::int64_t newestWriteMs(const fs::path& folder) {
  std::int64_t newest = 0;
  auto note = [&](const fs::path& p) {
    struct stat st {};
    if (::lstat(p.c_str(), &st) != 0) return;
    newest = std::max<std::int64_t>(newest,
                                    static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000 + st.st_mtim.tv_nsec / 1000000);
  };
  note(folder);
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(folder, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    note(it->path());
  }
  return newest;
}

}  // namespace

protocol::StatusOr<int> sweepOrphans(blobstore::BlobStore& blobs, const fs::path& scratch_dir,
                                     const OrphanQueries& queries, std::int64_t grace_ms) {
  const std::int64_t now = nowMs();
  auto old = [&](std::int64_t modified_ms) { return grace_ms <= 0 || now - modified_ms >= grace_ms; };
  int removed = 0;

  // models/<model>/<entry>[/...]: an entry (a version's folder or file) is one unit, as old as
  // its newest blob.
  PATINA_ASSIGN_OR_RETURN(std::vector<blobstore::BlobInfo> models, blobs.list("models/"));
  std::map<std::string, std::vector<blobstore::BlobInfo>> entries;
  for (blobstore::BlobInfo& blob : models) {
    const std::size_t model_end = blob.key.find('/', 7);
    if (model_end == std::string::npos) continue;  // a blob directly under models/: not a version's
    const std::size_t entry_end = blob.key.find('/', model_end + 1);
    entries[blob.key.substr(0, entry_end)].push_back(std::move(blob));
  }
  for (const auto& [entry, members] : entries) {
    PATINA_ASSIGN_OR_RETURN(bool owned, queries.version_named(entry));
    if (owned) continue;
    std::int64_t newest = 0;
    for (const blobstore::BlobInfo& blob : members) newest = std::max(newest, blob.modified_ms);
    if (!old(newest)) continue;
    bool all = true;
    for (const blobstore::BlobInfo& blob : members) all = blobs.remove(blob.key).isOk() && all;
    if (all) ++removed;
  }

  // uploads/<sha256>: bytes an upload row has; anything else there is an orphan.
  PATINA_ASSIGN_OR_RETURN(std::vector<blobstore::BlobInfo> uploads, blobs.list("uploads/"));
  for (const blobstore::BlobInfo& blob : uploads) {
    if (!old(blob.modified_ms)) continue;
    const std::string name = blob.key.substr(8);
    bool owned = false;
    if (name.find('/') == std::string::npos) {
      PATINA_ASSIGN_OR_RETURN(owned, queries.upload_stored(name));
    }
    if (!owned && blobs.remove(blob.key).isOk()) ++removed;
  }
  // uploads/partial/<name>: a partial upload row's bytes, else a cut-off PUT's or a dropped one's.
  PATINA_ASSIGN_OR_RETURN(std::vector<blobstore::BlobInfo> pending, blobs.listPending("uploads/"));
  for (const blobstore::BlobInfo& blob : pending) {
    bool owned = false;
    if (blob.key.starts_with("uploads/partial/") && blob.key.find('/', 16) == std::string::npos) {
      PATINA_ASSIGN_OR_RETURN(owned, queries.upload_partial(blob.key.substr(16)));
    }
    if (owned || !old(blob.modified_ms)) continue;
    if (blobs.removePending(blob.key).isOk()) ++removed;
  }
  // cache/model<id>/…, images/<id>/…, exports/<id>/… of models that are gone, prints/<id>/… of
  // prints that are gone: what a model delete interrupted between its transaction and its removals left.
  struct OwnedPrefix {
    const char* prefix;
    const std::function<protocol::StatusOr<bool>(std::int64_t)>* exists;
  };
  const OwnedPrefix owned_prefixes[] = {{"cache/model", &queries.model_exists},
                                        {"images/", &queries.model_exists},
                                        {"exports/", &queries.model_exists},
                                        {"prints/", &queries.print_exists}};
  for (const OwnedPrefix& owned : owned_prefixes) {
    if (!*owned.exists) continue;
    PATINA_ASSIGN_OR_RETURN(std::vector<blobstore::BlobInfo> blobs_there, blobs.list(owned.prefix));
    std::map<std::int64_t, bool> known;
    const std::size_t start = std::string_view(owned.prefix).size();
    for (const blobstore::BlobInfo& blob : blobs_there) {
      const std::size_t end = blob.key.find('/', start);
      if (end == std::string::npos || end == start || end - start > 18) continue;
      const std::string digits = blob.key.substr(start, end - start);
      if (digits.find_first_not_of("0123456789") != std::string::npos) continue;
      const std::int64_t id = std::stoll(digits);
      auto it = known.find(id);
      if (it == known.end()) {
        PATINA_ASSIGN_OR_RETURN(bool exists, (*owned.exists)(id));
        it = known.emplace(id, exists).first;
      }
      if (it->second || !old(blob.modified_ms)) continue;
      if (blobs.remove(blob.key).isOk()) ++removed;
    }
  }

  PATINA_ASSIGN_OR_RETURN(int abandoned, blobs.sweepAbandonedWrites(grace_ms));
  removed += abandoned;

  // The worker's scratch: job<id>/ of jobs not running under a live lease.
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(scratch_dir, ec)) {
    const std::optional<std::int64_t> job = jobIdOfFolder(entry.path().filename().string());
    bool keep = false;
    if (job) {
      PATINA_ASSIGN_OR_RETURN(keep, queries.job_live(*job));
    }
    if (keep || !old(newestWriteMs(entry.path()))) continue;
    std::error_code rm;
    fs::remove_all(entry.path(), rm);
    if (!rm) ++removed;
  }
  return removed;
}

}  // namespace patina::catalog
