// Uploaded bytes, content-addressed, through the blob store (docs/blob_store.md): the blob
// "uploads/<sha256>". An upload being received is a pending blob "uploads/partial/<name>" (a tus
// upload's name is its catalog id; a PUT's is "put-<random>"), so it outlives the process that
// wrote it: a tus upload resumes on any server sharing the store after a crash, and a PUT cut off
// by one is swept (Catalog::sweepOrphanFiles: no upload row has its name). A PUT is hashed while
// streamed, so memory does not depend on the upload's size; a tus upload is hashed once
// complete. Only complete bytes are ever committed under a content key, and the same bytes
// uploaded twice are stored once.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "patina/blobstore/blob_store.h"
#include "patina/protocol/status.h"

namespace patina::server {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const char* data, std::size_t size);
  std::string hexDigest();  // finalises

 private:
  void* ctx_;
};

// "uploads/<sha256>": the blob of a complete upload.
std::string uploadKey(const std::string& sha256);
// "uploads/partial/<name>": the pending blob of an upload being received.
std::string partialUploadKey(const std::string& name);

// SHA-256 of a blob's bytes, read 1 MiB at a time.
protocol::StatusOr<std::string> sha256OfBlob(const blobstore::BlobReader& blob);

// A whole-file PUT: appended to its pending blob while hashed, committed under its content key.
class StreamingUpload {
 public:
  // Creates the pending blob. `limit` bytes at most are accepted.
  static protocol::StatusOr<std::unique_ptr<StreamingUpload>> create(blobstore::BlobStore& blobs, std::uint64_t limit);
  ~StreamingUpload();  // removes the pending blob unless committed
  StreamingUpload(const StreamingUpload&) = delete;
  StreamingUpload& operator=(const StreamingUpload&) = delete;
  protocol::Status write(const char* data, std::size_t size);
  // Stores the bytes as uploads/<sha256> (an identical earlier upload is kept as is).
  protocol::Status commit();
  void abort();
  const std::string& sha256() const { return sha256_; }
  std::uint64_t size() const { return size_; }

 private:
  StreamingUpload(blobstore::BlobStore& blobs, std::string pending_key, std::uint64_t limit);
  blobstore::BlobStore& blobs_;
  std::string pending_key_;
  std::unique_ptr<blobstore::PendingWriter> writer_;
  std::uint64_t size_ = 0;
  std::uint64_t limit_ = 0;
  Sha256 hash_;
  std::string sha256_;
  bool done_ = false;  // committed or aborted
};

// A tus upload's bytes (server/src/upload_routes.cpp keeps the offset in the catalog).
// The empty pending blob of upload `id`, at its creation.
protocol::Status createPartialUpload(blobstore::BlobStore& blobs, const std::string& id);
// Appends to upload `id` from the catalog's `offset`: bytes past it (written before a crash,
// never recorded) are dropped. An upload created before its bytes went through the store (no
// pending blob) restarts from an empty one when `offset` is 0.
protocol::StatusOr<std::unique_ptr<blobstore::PendingWriter>> resumePartialUpload(blobstore::BlobStore& blobs,
                                                                                  const std::string& id,
                                                                                  std::uint64_t offset);
// Hashes the complete upload `id`, stores it as uploads/<sha256> and returns the hash.
protocol::StatusOr<std::string> completePartialUpload(blobstore::BlobStore& blobs, const std::string& id);
// Drops the bytes of upload `id` (tus termination).
protocol::Status removePartialUpload(blobstore::BlobStore& blobs, const std::string& id);

}  // namespace patina::server
