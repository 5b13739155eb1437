// The blob store: every file the service keeps (uploads, staging, published versions, the bake
// cache, hot-spot images) under one interface (DESIGN.md "Beyond one machine"), so the catalog
// and the job queue are the only other shared state. A blob is named by a key, a relative path of
// '/'-separated segments ("uploads/<sha256>", "models/3/j7-1a2b/chunks.pack"); a segment never
// starts with '.' (those names are the store's temporaries) and is never ".." or empty.
//
// Writes are atomic per key: a BlobWriter's bytes become visible under the key only at commit(),
// all at once (a reader sees the old blob, or none, or the whole new one, never a part); a writer
// that is aborted, destroyed or killed leaves no blob. There is no rename of a key and no
// transaction across keys: a multi-blob object (a published version) is written under fresh keys
// and then named in one catalog transaction; blobs no row names are swept after a grace period
// (docs/blob_store.md, which also says what an S3-compatible implementation needs).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "patina/protocol/status.h"

namespace patina::blobstore {

struct BlobInfo {
  std::string key;
  std::uint64_t size = 0;
  std::int64_t modified_ms = 0;  // Unix time of the commit
};

// A blob being written (BlobStore::create). Not thread-safe; one writer per object.
class BlobWriter {
 public:
  virtual ~BlobWriter() = default;  // aborts unless committed
  // Appends bytes. Fails (and the blob can only be aborted) on a write error — disk full, a file
  // size limit, the store's quota: kResourceExhausted "<key>: <reason>" or kIoError.
  virtual protocol::Status write(const void* data, std::size_t size) = 0;
  // Makes the bytes written so far the blob under the key, replacing any blob there, durably
  // (fsynced) and atomically.
  virtual protocol::Status commit() = 0;
  // commit(), unless a blob already has the key: then failedPrecondition "<key>: already exists"
  // and nothing changes (the writer is aborted). Two writers racing for one key: exactly one wins.
  virtual protocol::Status commitIfAbsent() = 0;
  virtual void abort() = 0;
};

// An open blob (BlobStore::open): its bytes at the time it was opened, however the key changes
// later. Thread-safe.
class BlobReader {
 public:
  virtual ~BlobReader() = default;
  virtual std::uint64_t size() const = 0;
  // `size` bytes at `offset`; invalidArgument when they pass the end.
  virtual protocol::StatusOr<std::string> read(std::uint64_t offset, std::uint64_t size) const = 0;
  // A read-only descriptor of the bytes when they are a local file (for sendfile(2)), else -1.
  // Owned by the reader.
  virtual int localDescriptor() const { return -1; }
};

// Appends to a pending blob (BlobStore::appendPending). Not thread-safe; one writer per object.
class PendingWriter {
 public:
  virtual ~PendingWriter() = default;  // closes; the bytes written stay in the pending blob
  // Appends bytes at the end. Errors as BlobWriter::write (kResourceExhausted for a full disk or
  // the quota, kIoError).
  virtual protocol::Status write(const void* data, std::size_t size) = 0;
  // The bytes written so far survive a crash of this process (fdatasync).
  virtual protocol::Status sync() = 0;
  // The pending blob's size: the offset it was opened at plus the bytes written since.
  virtual std::uint64_t size() const = 0;
};

class BlobStore {
 public:
  virtual ~BlobStore() = default;
  // A writer for `key` (invalidArgument for a malformed key: checkKey()).
  virtual protocol::StatusOr<std::unique_ptr<BlobWriter>> create(const std::string& key) = 0;
  // notFound "<key>: no such blob".
  virtual protocol::StatusOr<std::unique_ptr<BlobReader>> open(const std::string& key) = 0;
  virtual protocol::StatusOr<BlobInfo> stat(const std::string& key) = 0;
  // Every committed blob whose key starts with `prefix` (a key prefix, not only whole segments),
  // in key order.
  virtual protocol::StatusOr<std::vector<BlobInfo>> list(const std::string& prefix) = 0;
  // Removes the blob; a missing blob is not an error.
  virtual protocol::Status remove(const std::string& key) = 0;
  // Where the blob lives as a local file, for code that must hand a path to a library (the mesh
  // reader, SQLite); nullopt for stores that are not local files.
  virtual std::optional<std::filesystem::path> localPath(const std::string& key) const = 0;

  // --- Pending blobs: a blob written across requests, processes and servers sharing the store
  // (a tus upload, a streamed PUT whose key is its hash, known only at the end). A pending blob is
  // named by a key of its own namespace ("uploads/partial/<id>"): open, stat, list and remove
  // never see it, it outlives the process that wrote it, and commitPending makes its bytes a
  // blob under a key chosen then.
  // Creates an empty pending blob (emptying one that is there).
  virtual protocol::Status createPending(const std::string& key) = 0;
  // A writer that appends to the pending blob from `offset`; bytes past `offset` (written before
  // a crash and never acknowledged) are dropped first. notFound "<key>: no such pending blob";
  // invalidArgument "<key>: offset N passes the end (M bytes)".
  virtual protocol::StatusOr<std::unique_ptr<PendingWriter>> appendPending(const std::string& key,
                                                                           std::uint64_t offset) = 0;
  // The pending blob's bytes (to hash them). notFound "<key>: no such pending blob".
  virtual protocol::StatusOr<std::unique_ptr<BlobReader>> openPending(const std::string& key) = 0;
  // Makes the pending blob the blob `key`, durably and atomically, and ends the pending blob.
  // When `key` has a blob already it is kept as it is (content-addressed keys: the same bytes)
  // and counts as just written (a sweep's grace period starts again). notFound as above.
  virtual protocol::Status commitPending(const std::string& pending_key, const std::string& key) = 0;
  // Ends a pending blob without a blob; a missing one is not an error.
  virtual protocol::Status removePending(const std::string& key) = 0;
  // Every pending blob whose key starts with `prefix`, in key order; modified_ms is its last
  // write (what the orphan sweep compares with its grace period).
  virtual protocol::StatusOr<std::vector<BlobInfo>> listPending(const std::string& prefix) = 0;
  // Removes what writers killed mid-blob left (the store's temporaries: never a blob, never
  // listed) last written more than `grace_ms` ago. Returns how many were removed.
  virtual protocol::StatusOr<int> sweepAbandonedWrites(std::int64_t grace_ms) = 0;

  // create + write the whole file `source` + commit (commitIfAbsent with `if_absent`).
  protocol::Status putFile(const std::string& key, const std::filesystem::path& source, bool if_absent = false);
  // create + write `bytes` + commit.
  protocol::Status putBytes(const std::string& key, std::string_view bytes);
};

// ok, or invalidArgument "blob key '<key>': <why>".
protocol::Status checkKey(std::string_view key);

// Blobs as files under one directory (the data directory): key "a/b/c" is the file root/a/b/c.
// A commit is fsync + rename(2) (commitIfAbsent: link(2), which fails on an existing name) + fsync
// of the folder; a writer's temporary is root/a/b/.c.tmp-<pid>-<n>. Pending blob "a/b/c" is the
// file root/.pending/a/b/c (one hidden tree, never listed; commitPending links it into place). With `quota_bytes`,
// writes fail once the blobs under the root (counted when the store is opened, then by this process's commits, removals
// and writes in flight) would exceed it, as a full disk would fail them.
struct LocalBlobStoreOptions {
  std::uint64_t quota_bytes = 0;  // 0: no quota
};

class LocalBlobStore final : public BlobStore {
 public:
  using Options = LocalBlobStoreOptions;
  explicit LocalBlobStore(std::filesystem::path root, Options options = {});
  ~LocalBlobStore() override;

  protocol::StatusOr<std::unique_ptr<BlobWriter>> create(const std::string& key) override;
  protocol::StatusOr<std::unique_ptr<BlobReader>> open(const std::string& key) override;
  protocol::StatusOr<BlobInfo> stat(const std::string& key) override;
  protocol::StatusOr<std::vector<BlobInfo>> list(const std::string& prefix) override;
  protocol::Status remove(const std::string& key) override;
  std::optional<std::filesystem::path> localPath(const std::string& key) const override;
  protocol::Status createPending(const std::string& key) override;
  protocol::StatusOr<std::unique_ptr<PendingWriter>> appendPending(const std::string& key,
                                                                   std::uint64_t offset) override;
  protocol::StatusOr<std::unique_ptr<BlobReader>> openPending(const std::string& key) override;
  protocol::Status commitPending(const std::string& pending_key, const std::string& key) override;
  protocol::Status removePending(const std::string& key) override;
  protocol::StatusOr<std::vector<BlobInfo>> listPending(const std::string& prefix) override;
  protocol::StatusOr<int> sweepAbandonedWrites(std::int64_t grace_ms) override;

  const std::filesystem::path& root() const { return root_; }
  // Bytes counted against the quota now.
  std::uint64_t usedBytes() const;

 private:
  class Writer;
  class Appender;
  struct Accounting;
  protocol::StatusOr<std::vector<BlobInfo>> listUnder(const std::filesystem::path& base, const std::string& prefix);
  std::filesystem::path root_;
  Options options_;
  std::shared_ptr<Accounting> accounting_;
};

}  // namespace patina::blobstore
