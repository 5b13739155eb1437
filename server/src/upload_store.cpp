#include "upload_store.h"

#include <openssl/evp.h>
#include <openssl/rand.h>

#include <algorithm>

namespace patina::server {

using protocol::Status;
using protocol::StatusOr;

Sha256::Sha256() {
  auto* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  ctx_ = ctx;
}

Sha256::~Sha256() { EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(ctx_)); }

void Sha256::update(const char* data, std::size_t size) {
  EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(ctx_), data, size);
}

std::string Sha256::hexDigest() {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(ctx_), digest, &n);
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < n; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

std::string uploadKey(const std::string& sha256) { return "uploads/" + sha256; }

std::string partialUploadKey(const std::string& name) { return "uploads/partial/" + name; }

StatusOr<std::string> sha256OfBlob(const blobstore::BlobReader& blob) {
  constexpr std::uint64_t kBlock = 1u << 20;
  Sha256 hash;
  for (std::uint64_t at = 0; at < blob.size(); at += kBlock) {
    PATINA_ASSIGN_OR_RETURN(std::string bytes, blob.read(at, std::min(kBlock, blob.size() - at)));
    hash.update(bytes.data(), bytes.size());
  }
  return hash.hexDigest();
}

StreamingUpload::StreamingUpload(blobstore::BlobStore& blobs, std::string pending_key, std::uint64_t limit)
    : blobs_(blobs), pending_key_(std::move(pending_key)), limit_(limit) {}

StatusOr<std::unique_ptr<StreamingUpload>> StreamingUpload::create(blobstore::BlobStore& blobs, std::uint64_t limit) {
  unsigned char r[12];
  RAND_bytes(r, sizeof r);
  std::string name = "put-";
  static const char kHex[] = "0123456789abcdef";
  for (unsigned char c : r) {
    name.push_back(kHex[c >> 4]);
    name.push_back(kHex[c & 15]);
  }
  std::unique_ptr<StreamingUpload> up(new StreamingUpload(blobs, partialUploadKey(name), limit));
  PATINA_RETURN_IF_ERROR(blobs.createPending(up->pending_key_));
  auto writer = blobs.appendPending(up->pending_key_, 0);
  if (!writer.isOk()) {
    (void)blobs.removePending(up->pending_key_);
    up->done_ = true;
    return writer.status();
  }
  up->writer_ = std::move(writer).value();
  return up;
}

StreamingUpload::~StreamingUpload() { abort(); }

Status StreamingUpload::write(const char* data, std::size_t size) {
  if (done_) return protocol::ioError("upload already closed");
  if (size_ + size > limit_) {
    return protocol::resourceExhausted("upload exceeds the limit of " + std::to_string(limit_) + " bytes");
  }
  hash_.update(data, size);
  PATINA_RETURN_IF_ERROR(writer_->write(data, size));
  size_ += size;
  return Status::ok();
}

Status StreamingUpload::commit() {
  if (done_) return protocol::ioError("upload already closed");
  writer_.reset();
  sha256_ = hash_.hexDigest();
  Status committed = blobs_.commitPending(pending_key_, uploadKey(sha256_));
  if (!committed.isOk()) {
    abort();
    return committed;
  }
  done_ = true;
  return Status::ok();
}

void StreamingUpload::abort() {
  if (done_) return;
  done_ = true;
  writer_.reset();
  (void)blobs_.removePending(pending_key_);
}

Status createPartialUpload(blobstore::BlobStore& blobs, const std::string& id) {
  return blobs.createPending(partialUploadKey(id));
}

StatusOr<std::unique_ptr<blobstore::PendingWriter>> resumePartialUpload(blobstore::BlobStore& blobs,
                                                                        const std::string& id, std::uint64_t offset) {
  auto writer = blobs.appendPending(partialUploadKey(id), offset);
  if (writer.status().code() == protocol::StatusCode::kNotFound && offset == 0) {
    PATINA_RETURN_IF_ERROR(blobs.createPending(partialUploadKey(id)));
    return blobs.appendPending(partialUploadKey(id), 0);
  }
  return writer;
}

StatusOr<std::string> completePartialUpload(blobstore::BlobStore& blobs, const std::string& id) {
  std::string sha;
  {
    PATINA_ASSIGN_OR_RETURN(std::unique_ptr<blobstore::BlobReader> bytes, blobs.openPending(partialUploadKey(id)));
    PATINA_ASSIGN_OR_RETURN(sha, sha256OfBlob(*bytes));
  }
  PATINA_RETURN_IF_ERROR(blobs.commitPending(partialUploadKey(id), uploadKey(sha)));
  return sha;
}

Status removePartialUpload(blobstore::BlobStore& blobs, const std::string& id) {
  return blobs.removePending(partialUploadKey(id));
}

}  // namespace patina::server
