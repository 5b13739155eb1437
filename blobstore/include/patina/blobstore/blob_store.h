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

  // create + write the whole file `source` + commit (commitIfAbsent with `if_absent`).
  protocol::Status putFile(const std::string& key, const std::filesystem::path& source, bool if_absent = false);
  // create + write `bytes` + commit.
  protocol::Status putBytes(const std::string& key, std::string_view bytes);
};

// ok, or invalidArgument "blob key '<key>': <why>".
protocol::Status checkKey(std::string_view key);

// Blobs as files under one directory (the data directory): key "a/b/c" is the file root/a/b/c.
// A commit is fsync + rename(2) (commitIfAbsent: link(2), which fails on an existing name) + fsync
// of the folder. With `quota_bytes`, writes fail once the
// blobs under the root (counted when the store is opened, then by this process's commits,
// removals and writes in flight) would exceed it, as a full disk would fail them.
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

  const std::filesystem::path& root() const { return root_; }
  // Bytes counted against the quota now.
  std::uint64_t usedBytes() const;

 private:
  class Writer;
  struct Accounting;
  std::filesystem::path root_;
  Options options_;
  std::shared_ptr<Accounting> accounting_;
};

}  // namespace patina::blobstore
