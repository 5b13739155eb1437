// Reader for published patina-model/1 files and patina-model/2 folders: see model_file.h.
#include "patina/catalog/model_file.h"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>

#include <openssl/evp.h>

#include "patina/catalog/catalog.h"
#include "patina/protocol/model_file_format.h"
#include "patina/protocol/model_index.h"
#include "sqlite_statement.h"

namespace patina::catalog {

using protocol::Status;
using protocol::StatusOr;

namespace {

// An index larger than this is not one our workers wrote (a 10^8-triangle scan has ~10^4 nodes).
constexpr std::uintmax_t kMaxIndexBytes = 256u << 20;

std::string hexOf(const unsigned char* digest, unsigned int length) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  for (unsigned int i = 0; i < length; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 15]);
  }
  return hex;
}

}  // namespace

ModelFile::~ModelFile() {
  if (db_) sqlite3_close_v2(db_);
  if (pack_fd_ >= 0) ::close(pack_fd_);
}

StatusOr<std::unique_ptr<ModelFile>> ModelFile::open(const std::filesystem::path& file) {
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) return openPack(file);
  if (!std::filesystem::is_regular_file(file, ec)) {
    return protocol::notFound(file.string() + ": no such model file");
  }
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, nullptr) != SQLITE_OK) {
    std::string message = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close_v2(db);
    return protocol::ioError(file.string() + ": cannot open: " + message);
  }
  std::string format, index, scene;
  {
    Statement s(db, "SELECT key, value FROM meta WHERE key IN (?, ?, ?)");
    s.bind(1, std::string(protocol::kModelMetaFormat))
        .bind(2, std::string(protocol::kModelMetaIndex))
        .bind(3, std::string(protocol::kModelMetaScene));
    while (s.step()) {
      std::string key = s.text(0);
      if (key == protocol::kModelMetaFormat) format = s.text(1);
      if (key == protocol::kModelMetaIndex) index = s.text(1);
      if (key == protocol::kModelMetaScene) scene = s.text(1);
    }
    if (!s.ok() || s.failed()) {
      Status st = protocol::unsupported(file.string() + ": not a " + protocol::kModelFileFormat + " file (" +
                                        sqlite3_errmsg(db) + ")");
      sqlite3_close_v2(db);
      return st;
    }
  }
  if (format != protocol::kModelFileFormat) {
    sqlite3_close_v2(db);
    return protocol::unsupported(file.string() + ": format '" + format + "' is not " + protocol::kModelFileFormat);
  }
  std::unique_ptr<ModelFile> model(new ModelFile());
  model->format_ = format;
  model->db_ = db;
  model->index_json_ = std::move(index);
  model->scene_json_ = std::move(scene);
  return model;
}

StatusOr<std::unique_ptr<ModelFile>> ModelFile::openPack(const std::filesystem::path& dir) {
  const std::filesystem::path index_file = dir / protocol::kModelPackIndexFile;
  std::error_code ec;
  const std::uintmax_t index_size = std::filesystem::file_size(index_file, ec);
  if (ec) return protocol::notFound(index_file.string() + ": no such model index");
  if (index_size > kMaxIndexBytes) {
    return protocol::unsupported(index_file.string() + ": " + std::to_string(index_size) + " bytes is more than " +
                                 std::to_string(kMaxIndexBytes) + " bytes");
  }
  std::unique_ptr<ModelFile> model(new ModelFile());
  {
    std::ifstream in(index_file, std::ios::binary);
    model->index_json_.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (!in.good() && !in.eof()) return protocol::ioError(index_file.string() + ": cannot read");
  }
  auto index = protocol::ModelIndex::parse(model->index_json_, index_file.string());
  if (!index.isOk()) return protocol::unsupported(index.status().message());
  if (index->format != protocol::kModelPackFormat) {
    return protocol::unsupported(index_file.string() + ": format '" + index->format + "' is not " +
                                 protocol::kModelPackFormat);
  }
  model->format_ = index->format;
  if (index->extensions.contains("scene")) model->scene_json_ = index->extensions["scene"].dump();
  model->pack_path_ = dir / index->pack;
  model->pack_fd_ = ::open(model->pack_path_.c_str(), O_RDONLY | O_CLOEXEC);
  if (model->pack_fd_ < 0) {
    if (errno == ENOENT) return protocol::notFound(model->pack_path_.string() + ": no such chunk pack");
    return protocol::ioError(model->pack_path_.string() + ": cannot open: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(model->pack_fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    return protocol::unsupported(model->pack_path_.string() + ": not a regular file");
  }
  model->pack_size_ = static_cast<std::uint64_t>(st.st_size);
  for (const protocol::IndexNode& node : index->nodes) {
    const std::uint64_t end = *node.offset + node.bytes;
    if (end > model->pack_size_) {
      return protocol::unsupported(model->pack_path_.string() + ": node " + std::to_string(node.id) + " ends at byte " +
                                   std::to_string(end) + ", past the pack's " + std::to_string(model->pack_size_) +
                                   " bytes");
    }
    model->ranges_.push_back({*node.offset, node.bytes});
  }
  model->chunk_sha256_.resize(model->ranges_.size());
  return model;
}

StatusOr<std::string> ModelFile::readPack(std::uint64_t offset, std::uint64_t size) const {
  std::string bytes(size, '\0');
  std::uint64_t done = 0;
  while (done < size) {
    ssize_t n = ::pread(pack_fd_, bytes.data() + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      return protocol::ioError(pack_path_.string() + ": cannot read " + std::to_string(size) + " bytes at " +
                               std::to_string(offset) + ": " + (n < 0 ? std::strerror(errno) : "end of file"));
    }
    done += static_cast<std::uint64_t>(n);
  }
  return bytes;
}

std::optional<PackRange> ModelFile::packRange(std::int64_t node_id) const {
  if (pack_fd_ < 0 || node_id < 0 || static_cast<std::uint64_t>(node_id) >= ranges_.size()) return std::nullopt;
  return ranges_[static_cast<std::size_t>(node_id)];
}

StatusOr<Chunk> ModelFile::chunk(std::int64_t node_id) {
  if (pack_fd_ >= 0) {
    auto range = packRange(node_id);
    if (!range) return protocol::notFound("node " + std::to_string(node_id) + " not found");
    PATINA_ASSIGN_OR_RETURN(std::string bytes, readPack(range->offset, range->size));
    Chunk c;
    c.sha256 = sha256Hex(bytes);
    {
      std::lock_guard lock(mutex_);
      chunk_sha256_[static_cast<std::size_t>(node_id)] = c.sha256;
    }
    c.bytes = std::make_shared<const std::string>(std::move(bytes));
    return c;
  }
  std::lock_guard lock(mutex_);
  Statement s(db_, "SELECT chunk, sha256 FROM nodes WHERE id = ?");
  s.bind(1, node_id);
  if (!s.step()) {
    if (s.failed()) return s.error("cannot read node " + std::to_string(node_id));
    return protocol::notFound("node " + std::to_string(node_id) + " not found");
  }
  Chunk c;
  c.bytes = std::make_shared<const std::string>(s.blob(0));
  c.sha256 = s.text(1);
  return c;
}

StatusOr<std::string> ModelFile::chunkSha256(std::int64_t node_id) {
  if (pack_fd_ >= 0 && packRange(node_id)) {
    std::lock_guard lock(mutex_);
    const std::string& known = chunk_sha256_[static_cast<std::size_t>(node_id)];
    if (!known.empty()) return known;
  }
  PATINA_ASSIGN_OR_RETURN(Chunk c, chunk(node_id));
  return c.sha256;
}

StatusOr<std::string> ModelFile::packSha256() {
  if (pack_fd_ < 0) return protocol::failedPrecondition("not a " + std::string(protocol::kModelPackFormat) + " model");
  {
    std::lock_guard lock(mutex_);
    if (!pack_sha256_.empty()) return pack_sha256_;
  }
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  if (!ctx) return protocol::internalError("no memory for a SHA-256 context");
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  std::uint64_t offset = 0;
  while (offset < pack_size_) {
    const std::uint64_t size = std::min<std::uint64_t>(1u << 20, pack_size_ - offset);
    auto piece = readPack(offset, size);
    if (!piece.isOk()) {
      EVP_MD_CTX_free(ctx);
      return piece.status();
    }
    EVP_DigestUpdate(ctx, piece->data(), piece->size());
    offset += size;
  }
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_DigestFinal_ex(ctx, digest, &length);
  EVP_MD_CTX_free(ctx);
  std::lock_guard lock(mutex_);
  pack_sha256_ = hexOf(digest, length);
  return pack_sha256_;
}

}  // namespace patina::catalog
