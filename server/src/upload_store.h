// Uploaded bytes on disk, content-addressed (DESIGN.md "Storage"): DATA/uploads/<sha256>.
// A PUT streams into DATA/uploads/tmp/<random>.part while hashing, so memory does not depend on
// the upload's size; only a complete body is renamed into place (an early close leaves no
// file). A tus upload appends to DATA/uploads/partial/<id> and is hashed once complete.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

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

// SHA-256 of a file, streamed (64 KiB at a time).
protocol::StatusOr<std::string> sha256OfFile(const std::filesystem::path& file);

class StreamingUpload {
 public:
  // Creates the temporary file. `limit` bytes at most are accepted.
  static protocol::StatusOr<std::unique_ptr<StreamingUpload>> create(const std::filesystem::path& data_dir,
                                                                     std::uint64_t limit);
  ~StreamingUpload();  // removes the temporary file unless committed
  protocol::Status write(const char* data, std::size_t size);
  // Moves the file to DATA/uploads/<sha256> (an identical earlier upload is kept as is).
  protocol::Status commit();
  void abort();
  const std::string& sha256() const { return sha256_; }
  std::uint64_t size() const { return size_; }

 private:
  StreamingUpload() = default;
  std::filesystem::path data_dir_;
  std::filesystem::path temp_;
  int fd_ = -1;
  std::uint64_t size_ = 0;
  std::uint64_t limit_ = 0;
  Sha256 hash_;
  std::string sha256_;
  bool committed_ = false;
};

// DATA/uploads/partial/<id>: the staging file of a tus upload.
std::filesystem::path partialUploadPath(const std::filesystem::path& data_dir, const std::string& id);

}  // namespace patina::server
