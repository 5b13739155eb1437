#include "upload_store.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <openssl/rand.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

namespace patina::server {

namespace fs = std::filesystem;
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

StatusOr<std::string> sha256OfFile(const fs::path& file) {
  int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return protocol::ioError(file.string() + ": cannot open: " + std::strerror(errno));
  Sha256 hash;
  std::vector<char> buffer(1 << 16);
  for (;;) {
    ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      return protocol::ioError(file.string() + ": read failed: " + std::strerror(errno));
    }
    if (n == 0) break;
    hash.update(buffer.data(), static_cast<std::size_t>(n));
  }
  ::close(fd);
  return hash.hexDigest();
}

fs::path partialUploadPath(const fs::path& data_dir, const std::string& id) {
  return data_dir / "uploads" / "partial" / id;
}

StatusOr<std::unique_ptr<StreamingUpload>> StreamingUpload::create(const fs::path& data_dir, std::uint64_t limit) {
  std::unique_ptr<StreamingUpload> up(new StreamingUpload());
  up->data_dir_ = data_dir;
  up->limit_ = limit;
  std::error_code ec;
  fs::create_directories(data_dir / "uploads" / "tmp", ec);
  unsigned char r[12];
  RAND_bytes(r, sizeof r);
  std::string name;
  static const char kHex[] = "0123456789abcdef";
  for (unsigned char c : r) {
    name += kHex[c >> 4];
    name += kHex[c & 15];
  }
  up->temp_ = data_dir / "uploads" / "tmp" / (name + ".part");
  up->fd_ = ::open(up->temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (up->fd_ < 0) return protocol::ioError("cannot create " + up->temp_.string() + ": " + std::strerror(errno));
  return up;
}

StreamingUpload::~StreamingUpload() {
  if (!committed_) abort();
}

Status StreamingUpload::write(const char* data, std::size_t size) {
  if (fd_ < 0) return protocol::ioError("upload already closed");
  if (size_ + size > limit_) {
    return protocol::resourceExhausted("upload exceeds the limit of " + std::to_string(limit_) + " bytes");
  }
  hash_.update(data, size);
  std::size_t done = 0;
  while (done < size) {
    ssize_t n = ::write(fd_, data + done, size - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return protocol::ioError("cannot write " + temp_.string() + ": " + std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  size_ += size;
  return Status::ok();
}

Status StreamingUpload::commit() {
  if (fd_ < 0) return protocol::ioError("upload already closed");
  if (::fsync(fd_) != 0 || ::close(fd_) != 0) {
    fd_ = -1;
    return protocol::ioError("cannot flush " + temp_.string() + ": " + std::strerror(errno));
  }
  fd_ = -1;
  sha256_ = hash_.hexDigest();
  fs::path final_path = data_dir_ / "uploads" / sha256_;
  std::error_code ec;
  if (fs::exists(final_path, ec)) {
    fs::remove(temp_, ec);  // same bytes already stored
  } else {
    fs::rename(temp_, final_path, ec);
    if (ec) return protocol::ioError("cannot store upload " + final_path.string() + ": " + ec.message());
  }
  committed_ = true;
  return Status::ok();
}

void StreamingUpload::abort() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  std::error_code ec;
  if (!committed_) fs::remove(temp_, ec);
}

}  // namespace patina::server
