// The blob store interface's shared parts and LocalBlobStore: see blob_store.h.
#include "patina/blobstore/blob_store.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>

namespace patina::blobstore {

namespace fs = std::filesystem;
using protocol::Status;
using protocol::StatusOr;

Status checkKey(std::string_view key) {
  auto bad = [&](const std::string& why) {
    std::string message = "blob key '";
    message.append(key).append("': ").append(why);
    return protocol::invalidArgument(message);
  };
  if (key.empty()) return bad("is empty");
  if (key.size() > 1024) return bad("is longer than 1024 bytes");
  std::size_t start = 0;
  while (start <= key.size()) {
    std::size_t end = key.find('/', start);
    if (end == std::string_view::npos) end = key.size();
    std::string_view segment = key.substr(start, end - start);
    if (segment.empty()) return bad("has an empty segment");
    if (segment.front() == '.') return bad("has a segment that starts with '.'");
    for (char c : segment) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                      c == '-' || c == '_' || c == '~' || c == '+';
      if (!ok) return bad("has a character other than A-Z a-z 0-9 . - _ ~ +");
    }
    start = end + 1;
  }
  return Status::ok();
}

Status BlobStore::putFile(const std::string& key, const fs::path& source, bool if_absent) {
  int fd = ::open(source.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return protocol::ioError(key + ": cannot open " + source.string() + ": " + std::strerror(errno));
  auto writer = create(key);
  if (!writer.isOk()) {
    ::close(fd);
    return writer.status();
  }
  std::vector<char> buffer(1 << 20);
  while (true) {
    ssize_t n = ::read(fd, buffer.data(), buffer.size());
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      Status st = protocol::ioError(key + ": cannot read " + source.string() + ": " + std::strerror(errno));
      ::close(fd);
      return st;
    }
    if (n == 0) break;
    Status st = (*writer)->write(buffer.data(), static_cast<std::size_t>(n));
    if (!st.isOk()) {
      ::close(fd);
      return st;
    }
  }
  ::close(fd);
  return if_absent ? (*writer)->commitIfAbsent() : (*writer)->commit();
}

Status BlobStore::putBytes(const std::string& key, std::string_view bytes) {
  PATINA_ASSIGN_OR_RETURN(auto writer, create(key));
  PATINA_RETURN_IF_ERROR(writer->write(bytes.data(), bytes.size()));
  return writer->commit();
}

// ---------------------------------------------------------------------------------------------
// LocalBlobStore

namespace {

std::int64_t modifiedMs(const struct stat& st) {
  return static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000 + st.st_mtim.tv_nsec / 1000000;
}

Status fsyncFolder(const fs::path& dir, const std::string& key) {
  int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return protocol::ioError(key + ": cannot open its folder for fsync: " + std::strerror(errno));
  int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return protocol::ioError(key + ": cannot fsync its folder: " + std::strerror(errno));
  return Status::ok();
}

// Writes all of `size` bytes at the descriptor's offset; ENOSPC/EFBIG/EDQUOT are kResourceExhausted.
Status writeAll(int fd, const void* data, std::size_t size, const std::string& key) {
  const char* p = static_cast<const char*>(data);
  std::size_t done = 0;
  while (done < size) {
    ssize_t n = ::write(fd, p + done, size - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == ENOSPC || errno == EFBIG || errno == EDQUOT)) {
      return protocol::resourceExhausted(key + ": cannot write: " + std::strerror(errno));
    }
    if (n <= 0) return protocol::ioError(key + ": cannot write: " + (n < 0 ? std::strerror(errno) : "no progress"));
    done += static_cast<std::size_t>(n);
  }
  return Status::ok();
}

std::string quotaFull(const std::string& key, std::uint64_t quota) {
  return key + ": the blob store's quota of " + std::to_string(quota) + " bytes is full";
}

// Removes the empty folders from `dir` up to (never including) `stop`.
void removeEmptyFolders(fs::path dir, const fs::path& stop) {
  std::error_code ec;
  for (; dir != stop && dir.string().size() > stop.string().size(); dir = dir.parent_path()) {
    if (!fs::is_empty(dir, ec) || ec) break;
    fs::remove(dir, ec);
  }
}

class LocalReader final : public BlobReader {
 public:
  LocalReader(int fd, std::uint64_t size, std::string key) : fd_(fd), size_(size), key_(std::move(key)) {}
  ~LocalReader() override { ::close(fd_); }
  std::uint64_t size() const override { return size_; }
  int localDescriptor() const override { return fd_; }
  StatusOr<std::string> read(std::uint64_t offset, std::uint64_t size) const override {
    if (offset > size_ || size > size_ - offset) {
      return protocol::invalidArgument(key_ + ": bytes " + std::to_string(offset) + "+" + std::to_string(size) +
                                       " pass the end (" + std::to_string(size_) + " bytes)");
    }
    std::string bytes(size, '\0');
    std::uint64_t done = 0;
    while (done < size) {
      ssize_t n = ::pread(fd_, bytes.data() + done, size - done, static_cast<off_t>(offset + done));
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return protocol::ioError(key_ + ": cannot read: " + (n < 0 ? std::strerror(errno) : "end of file"));
      done += static_cast<std::uint64_t>(n);
    }
    return bytes;
  }

 private:
  int fd_;
  std::uint64_t size_;
  std::string key_;
};

}  // namespace

struct LocalBlobStore::Accounting {
  std::atomic<std::uint64_t> used{0};
};

class LocalBlobStore::Writer final : public BlobWriter {
 public:
  Writer(std::shared_ptr<Accounting> accounting, std::uint64_t quota, std::string key, fs::path final_path,
         fs::path temp, int fd)
      : accounting_(std::move(accounting)), quota_(quota), key_(std::move(key)), final_(std::move(final_path)),
        temp_(std::move(temp)), fd_(fd) {}
  ~Writer() override { abort(); }

  Status write(const void* data, std::size_t size) override {
    if (fd_ < 0) return protocol::failedPrecondition(key_ + ": the writer is closed");
    if (quota_ != 0) {
      const std::uint64_t before = accounting_->used.fetch_add(size);
      reserved_ += size;
      if (before + size > quota_) return protocol::resourceExhausted(quotaFull(key_, quota_));
    }
    PATINA_RETURN_IF_ERROR(writeAll(fd_, data, size, key_));
    written_ += size;
    return Status::ok();
  }

  Status commit() override { return finish(false); }
  Status commitIfAbsent() override { return finish(true); }

  Status finish(bool if_absent) {
    if (fd_ < 0) return protocol::failedPrecondition(key_ + ": the writer is closed");
    if (::fsync(fd_) != 0) return protocol::ioError(key_ + ": cannot fsync: " + std::strerror(errno));
    if (::close(fd_) != 0) {
      fd_ = -1;
      return protocol::ioError(key_ + ": cannot close: " + std::strerror(errno));
    }
    fd_ = -1;
    // The replaced blob's bytes leave the quota's count.
    struct stat old {};
    const bool replaced = !if_absent && ::stat(final_.c_str(), &old) == 0;
    if (if_absent) {
      if (::link(temp_.c_str(), final_.c_str()) != 0) {
        const int error = errno;
        abort();
        if (error == EEXIST) return protocol::failedPrecondition(key_ + ": already exists");
        return protocol::ioError(key_ + ": cannot link into place: " + std::strerror(error));
      }
      ::unlink(temp_.c_str());
    } else if (::rename(temp_.c_str(), final_.c_str()) != 0) {
      Status st = protocol::ioError(key_ + ": cannot rename into place: " + std::strerror(errno));
      ::unlink(temp_.c_str());
      return st;
    }
    committed_ = true;
    if (quota_ != 0 && replaced)
      accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), old.st_size));
    // Bytes reserved beyond those written (a failed write) go back.
    if (quota_ != 0 && reserved_ > written_) accounting_->used.fetch_sub(reserved_ - written_);
    reserved_ = written_;
    return fsyncFolder(final_.parent_path(), key_);
  }

  void abort() override {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
    if (!committed_) {
      ::unlink(temp_.c_str());
      if (quota_ != 0) accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), reserved_));
      reserved_ = 0;
      committed_ = true;  // nothing more to undo
    }
  }

 private:
  std::shared_ptr<Accounting> accounting_;
  std::uint64_t quota_;
  std::string key_;
  fs::path final_;
  fs::path temp_;
  int fd_;
  std::uint64_t written_ = 0;
  std::uint64_t reserved_ = 0;
  bool committed_ = false;
};

LocalBlobStore::LocalBlobStore(fs::path root, Options options)
    : root_(std::move(root)), options_(options), accounting_(std::make_shared<Accounting>()) {
  if (options_.quota_bytes != 0) {
    std::error_code ec;
    std::uint64_t used = 0;
    for (auto it = fs::recursive_directory_iterator(root_, fs::directory_options::skip_permission_denied, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      std::error_code size_ec;
      if (it->is_regular_file(size_ec)) {
        const auto size = it->file_size(size_ec);
        if (!size_ec) used += size;
      }
    }
    accounting_->used = used;
  }
}

LocalBlobStore::~LocalBlobStore() = default;

std::uint64_t LocalBlobStore::usedBytes() const { return accounting_->used.load(); }

StatusOr<std::unique_ptr<BlobWriter>> LocalBlobStore::create(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  static std::atomic<unsigned> counter{0};
  const fs::path final_path = root_ / key;
  std::error_code ec;
  fs::create_directories(final_path.parent_path(), ec);
  if (ec) return protocol::ioError(key + ": cannot create its folder: " + ec.message());
  const fs::path temp = final_path.parent_path() / ("." + final_path.filename().string() + ".tmp-" +
                                                    std::to_string(::getpid()) + "-" + std::to_string(counter++));
  int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return protocol::ioError(key + ": cannot create: " + std::strerror(errno));
  return std::unique_ptr<BlobWriter>(new Writer(accounting_, options_.quota_bytes, key, final_path, temp, fd));
}

StatusOr<std::unique_ptr<BlobReader>> LocalBlobStore::open(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path path = root_ / key;
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) return protocol::notFound(key + ": no such blob");
    return protocol::ioError(key + ": cannot open: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return protocol::notFound(key + ": no such blob");
  }
  return std::unique_ptr<BlobReader>(new LocalReader(fd, static_cast<std::uint64_t>(st.st_size), key));
}

StatusOr<BlobInfo> LocalBlobStore::stat(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  struct stat st {};
  if (::stat((root_ / key).c_str(), &st) != 0 || !S_ISREG(st.st_mode)) {
    return protocol::notFound(key + ": no such blob");
  }
  return BlobInfo{key, static_cast<std::uint64_t>(st.st_size), modifiedMs(st)};
}

StatusOr<std::vector<BlobInfo>> LocalBlobStore::list(const std::string& prefix) { return listUnder(root_, prefix); }

StatusOr<std::vector<BlobInfo>> LocalBlobStore::listUnder(const fs::path& base, const std::string& prefix) {
  // Walk the deepest folder the prefix names whole, then filter by the full prefix.
  const std::size_t slash = prefix.rfind('/');
  const std::string folder = slash == std::string::npos ? std::string() : prefix.substr(0, slash);
  if (!folder.empty()) PATINA_RETURN_IF_ERROR(checkKey(folder));
  std::vector<BlobInfo> out;
  const fs::path start = folder.empty() ? base : base / folder;
  std::error_code ec;
  if (!fs::is_directory(start, ec)) return out;
  for (auto it = fs::recursive_directory_iterator(start, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.starts_with(".")) {
      if (it->is_directory()) it.disable_recursion_pending();
      continue;  // the store's temporaries, its pending tree and anything hidden
    }
    std::error_code type_ec;
    if (!it->is_regular_file(type_ec)) continue;
    const std::string key = it->path().lexically_relative(base).generic_string();
    if (!key.starts_with(prefix) || !checkKey(key).isOk()) continue;
    struct stat st {};
    if (::stat(it->path().c_str(), &st) != 0) continue;
    out.push_back({key, static_cast<std::uint64_t>(st.st_size), modifiedMs(st)});
  }
  if (ec) return protocol::ioError(prefix + ": cannot list: " + ec.message());
  std::sort(out.begin(), out.end(), [](const BlobInfo& a, const BlobInfo& b) { return a.key < b.key; });
  return out;
}

Status LocalBlobStore::remove(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path path = root_ / key;
  struct stat st {};
  const bool existed = ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) {
    return protocol::ioError(key + ": cannot remove: " + std::strerror(errno));
  }
  if (existed && options_.quota_bytes != 0) {
    accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), st.st_size));
  }
  // Empty folders left behind go too (never the root).
  removeEmptyFolders(path.parent_path(), root_);
  return Status::ok();
}

std::optional<fs::path> LocalBlobStore::localPath(const std::string& key) const {
  if (!checkKey(key).isOk()) return std::nullopt;
  return root_ / key;
}

// ---------------------------------------------------------------------------------------------
// Pending blobs: root/.pending/<key>

namespace {

constexpr const char* kPendingFolder = ".pending";

Status noSuchPending(const std::string& key) { return protocol::notFound(key + ": no such pending blob"); }

}  // namespace

class LocalBlobStore::Appender final : public PendingWriter {
 public:
  Appender(std::shared_ptr<Accounting> accounting, std::uint64_t quota, std::string key, int fd, std::uint64_t size)
      : accounting_(std::move(accounting)), quota_(quota), key_(std::move(key)), fd_(fd), size_(size) {}
  ~Appender() override { ::close(fd_); }

  Status write(const void* data, std::size_t size) override {
    if (quota_ != 0) {
      const std::uint64_t before = accounting_->used.fetch_add(size);
      if (before + size > quota_) {
        accounting_->used.fetch_sub(size);
        return protocol::resourceExhausted(quotaFull(key_, quota_));
      }
    }
    Status written = writeAll(fd_, data, size, key_);
    if (!written.isOk()) {
      // What did reach the file stays counted with it; the rest goes back.
      struct stat st {};
      const std::uint64_t now = ::fstat(fd_, &st) == 0 ? static_cast<std::uint64_t>(st.st_size) : size_;
      if (quota_ != 0) accounting_->used.fetch_sub(size - std::min<std::uint64_t>(size, now - size_));
      size_ = now;
      return written;
    }
    size_ += size;
    return Status::ok();
  }

  Status sync() override {
    if (::fdatasync(fd_) != 0) return protocol::ioError(key_ + ": cannot flush: " + std::strerror(errno));
    return Status::ok();
  }

  std::uint64_t size() const override { return size_; }

 private:
  std::shared_ptr<Accounting> accounting_;
  std::uint64_t quota_;
  std::string key_;
  int fd_;
  std::uint64_t size_;
};

Status LocalBlobStore::createPending(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path path = root_ / kPendingFolder / key;
  std::error_code ec;
  fs::create_directories(path.parent_path(), ec);
  if (ec) return protocol::ioError(key + ": cannot create its folder: " + ec.message());
  struct stat old {};
  const bool existed = ::stat(path.c_str(), &old) == 0 && S_ISREG(old.st_mode);
  int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) return protocol::ioError(key + ": cannot create: " + std::strerror(errno));
  ::close(fd);
  if (existed && options_.quota_bytes != 0) {
    accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), old.st_size));
  }
  return fsyncFolder(path.parent_path(), key);
}

StatusOr<std::unique_ptr<PendingWriter>> LocalBlobStore::appendPending(const std::string& key, std::uint64_t offset) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path path = root_ / kPendingFolder / key;
  int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) return noSuchPending(key);
    return protocol::ioError(key + ": cannot open: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const int error = errno;
    ::close(fd);
    return protocol::ioError(key + ": cannot stat: " + std::strerror(error));
  }
  const auto size = static_cast<std::uint64_t>(st.st_size);
  if (offset > size) {
    ::close(fd);
    return protocol::invalidArgument(key + ": offset " + std::to_string(offset) + " passes the end (" +
                                     std::to_string(size) + " bytes)");
  }
  if (offset < size) {
    if (::ftruncate(fd, static_cast<off_t>(offset)) != 0) {
      const int error = errno;
      ::close(fd);
      return protocol::ioError(key + ": cannot truncate: " + std::strerror(error));
    }
    if (options_.quota_bytes != 0) accounting_->used.fetch_sub(std::min(accounting_->used.load(), size - offset));
  }
  if (::lseek(fd, static_cast<off_t>(offset), SEEK_SET) < 0) {
    const int error = errno;
    ::close(fd);
    return protocol::ioError(key + ": cannot seek: " + std::strerror(error));
  }
  return std::unique_ptr<PendingWriter>(new Appender(accounting_, options_.quota_bytes, key, fd, offset));
}

StatusOr<std::unique_ptr<BlobReader>> LocalBlobStore::openPending(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path path = root_ / kPendingFolder / key;
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat st {};
  if (fd < 0 || ::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const int error = errno;
    if (fd >= 0) ::close(fd);
    if (fd >= 0 || error == ENOENT || error == ENOTDIR) return noSuchPending(key);
    return protocol::ioError(key + ": cannot open: " + std::strerror(error));
  }
  return std::unique_ptr<BlobReader>(new LocalReader(fd, static_cast<std::uint64_t>(st.st_size), key));
}

Status LocalBlobStore::commitPending(const std::string& pending_key, const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(pending_key));
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path pending = root_ / kPendingFolder / pending_key;
  const fs::path final_path = root_ / key;
  int fd = ::open(pending.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    if (errno == ENOENT || errno == ENOTDIR) return noSuchPending(pending_key);
    return protocol::ioError(pending_key + ": cannot open: " + std::strerror(errno));
  }
  struct stat st {};
  const bool synced = ::fstat(fd, &st) == 0 && ::fsync(fd) == 0;
  const int sync_error = errno;
  ::close(fd);
  if (!synced) return protocol::ioError(pending_key + ": cannot fsync: " + std::strerror(sync_error));
  std::error_code ec;
  fs::create_directories(final_path.parent_path(), ec);
  if (ec) return protocol::ioError(key + ": cannot create its folder: " + ec.message());
  if (::link(pending.c_str(), final_path.c_str()) != 0) {
    const int error = errno;
    if (error != EEXIST) return protocol::ioError(key + ": cannot link into place: " + std::strerror(error));
    // The same content is stored already: it stays, fresh again for the sweep's grace period.
    if (::utimensat(AT_FDCWD, final_path.c_str(), nullptr, 0) != 0) {
      return protocol::ioError(key + ": cannot touch: " + std::strerror(errno));
    }
    if (options_.quota_bytes != 0) {
      accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), st.st_size));
    }
  }
  PATINA_RETURN_IF_ERROR(fsyncFolder(final_path.parent_path(), key));
  ::unlink(pending.c_str());
  removeEmptyFolders(pending.parent_path(), root_ / kPendingFolder);
  return Status::ok();
}

Status LocalBlobStore::removePending(const std::string& key) {
  PATINA_RETURN_IF_ERROR(checkKey(key));
  const fs::path path = root_ / kPendingFolder / key;
  struct stat st {};
  const bool existed = ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
  if (::unlink(path.c_str()) != 0 && errno != ENOENT && errno != ENOTDIR) {
    return protocol::ioError(key + ": cannot remove: " + std::strerror(errno));
  }
  if (existed && options_.quota_bytes != 0) {
    accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), st.st_size));
  }
  removeEmptyFolders(path.parent_path(), root_ / kPendingFolder);
  return Status::ok();
}

StatusOr<std::vector<BlobInfo>> LocalBlobStore::listPending(const std::string& prefix) {
  return listUnder(root_ / kPendingFolder, prefix);
}

StatusOr<int> LocalBlobStore::sweepAbandonedWrites(std::int64_t grace_ms) {
  const auto now =
      std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
          .count();
  int removed = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root_, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    const std::string name = it->path().filename().string();
    std::error_code type_ec;
    if (it->is_directory(type_ec)) {
      if (name == kPendingFolder) it.disable_recursion_pending();
      continue;
    }
    if (!name.starts_with(".") || name.find(".tmp-") == std::string::npos) continue;
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (grace_ms > 0 && now - modifiedMs(st) < grace_ms) continue;  // a live writer's, perhaps
    if (::unlink(it->path().c_str()) != 0) continue;
    if (options_.quota_bytes != 0) {
      accounting_->used.fetch_sub(std::min<std::uint64_t>(accounting_->used.load(), st.st_size));
    }
    ++removed;
  }
  if (ec) return protocol::ioError(std::string("cannot walk the blob store for abandoned writes: ") + ec.message());
  return removed;
}

}  // namespace patina::blobstore
