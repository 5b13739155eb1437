// The file side of publishing and sweeping, shared by every catalog implementation: where a
// version's file lives under DATA, moving a staged bake there and back, and deleting the files
// no row owns. The implementations call these while they hold their publish lock (SQLite's
// write lock, PostgreSQL's advisory lock), and decide with their own queries what is owned.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "patina/blobstore/blob_store.h"
#include "patina/protocol/status.h"

namespace patina::catalog {

// A version's path relative to DATA, as its row stores it ("models/<model>/<n>" for a
// patina-model/2 folder, "models/<model>/<n>.sqlite" for a patina-model/1 file), from where it
// is: lexical, no file is touched.
std::string versionRelativePath(const std::filesystem::path& data_dir, const std::filesystem::path& placed);
// When `staged_file` is already DATA/models/<model>/<n> or <n>.sqlite (the blob store's publish
// wrote the version's files under their final keys first, or publishStagedVersion moved them
// there): n, the version's number, or failedPrecondition "catalog: version N is the next version
// of model M, not n" when n < `next_number` (another publisher took it). failedPrecondition
// naming the path when it is anywhere else: the catalog never moves a file itself.
protocol::StatusOr<int> inPlaceVersionNumber(const std::filesystem::path& data_dir, std::int64_t model_id,
                                             int next_number, const std::filesystem::path& staged_file);
// What the orphan sweep asks the catalog (each implementation answers with its own queries).
struct OrphanQueries {
  // A version row's path is "models/<model>/<entry>".
  std::function<protocol::StatusOr<bool>(const std::string&)> version_named;
  // Job `id` is running under a live lease.
  std::function<protocol::StatusOr<bool>(std::int64_t)> job_live;
  // An upload row has this sha256.
  std::function<protocol::StatusOr<bool>(const std::string&)> upload_stored;
  // A partial upload row has this id.
  std::function<protocol::StatusOr<bool>(const std::string&)> upload_partial;
  // A model row has this id (cache/model<id>/, images/<id>/ are its).
  std::function<protocol::StatusOr<bool>(std::int64_t)> model_exists;
  // A print row has this id (prints/<id>/ are its files).
  std::function<protocol::StatusOr<bool>(std::int64_t)> print_exists;
};
// The sweep of Catalog::sweepOrphanFiles through `blobs` (and the local scratch folder): removes
// what the queries say no row owns, once older than `grace_ms`. Returns how many were removed
// (a version's folder, a scratch folder, each blob elsewhere); the first failing query's
// status otherwise.
protocol::StatusOr<int> sweepOrphans(blobstore::BlobStore& blobs, const std::filesystem::path& scratch_dir,
                                     const OrphanQueries& queries, std::int64_t grace_ms);

}  // namespace patina::catalog
