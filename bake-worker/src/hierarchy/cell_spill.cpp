#include "hierarchy/cell_spill.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

namespace patina::bake::spill {

namespace fs = std::filesystem;

fs::path spillFolder(const fs::path& dir) {
  if (!dir.empty()) return dir;
  const char* tmp = std::getenv("TMPDIR");
  return tmp && *tmp ? fs::path(tmp) : fs::path("/tmp");
}

namespace {

// Moves `size` bytes by pread/pwrite calls (`io(done)` moves from byte `done` on), retrying an
// interrupted call; a call that moves nothing is an I/O error, reported with the errno text.
template <typename Io>
void transferAll(std::size_t size, const char* verb, const std::string& name, Io io) {
  for (std::size_t done = 0; done < size;) {
    const ssize_t n = io(done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw std::runtime_error(std::string("cannot ") + verb + " the spill file " + name + ": " +
                               std::strerror(n < 0 ? errno : EIO));
    done += static_cast<std::size_t>(n);
  }
}

}  // namespace

int openAnonymousFile(const fs::path& dir, const std::string& name) {
  int fd = ::open(dir.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd < 0 && (errno == EOPNOTSUPP || errno == EISDIR || errno == EINVAL)) {
    std::string pattern = (dir / ("." + name + "-XXXXXX")).string();
    fd = ::mkostemp(pattern.data(), O_CLOEXEC);
    if (fd >= 0) ::unlink(pattern.c_str());
  }
  return fd;
}

File::File(const fs::path& folder, const std::string& name, std::uint64_t reserved) {
  const fs::path dir = spillFolder(folder);
  name_ = (dir / name).string();
  fd_ = openAnonymousFile(dir, name);
  if (fd_ < 0) throw std::runtime_error("cannot create a spill file in " + dir.string() + ": " + std::strerror(errno));
  if (reserved > 0 && ::ftruncate(fd_, static_cast<off_t>(reserved)) != 0) {
    const int error = errno;
    ::close(fd_);  // the destructor does not run for a constructor that throws
    throw std::runtime_error("cannot size the spill file " + name_ + ": " + std::strerror(error));
  }
  end_ = reserved;
}

File::~File() {
  if (fd_ >= 0) ::close(fd_);
}

Extent File::append(const void* data, std::size_t size) {
  const std::uint64_t offset = end_.fetch_add(size);
  writeAt(offset, data, size);
  return {offset, size};
}

void File::write(const Extent& extent, const void* data) {
  // Past the end, a write would land where a concurrent append puts its bytes.
  if (extent.offset + extent.size > end_.load())
    throw std::runtime_error("cannot write past the end of the spill file " + name_);
  writeAt(extent.offset, data, extent.size);
}

void File::writeAt(std::uint64_t offset, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  transferAll(size, "write", name_, [&](std::size_t done) {
    return ::pwrite(fd_, p + done, size - done, static_cast<off_t>(offset + done));
  });
}

void File::read(const Extent& extent, void* out) const {
  char* p = static_cast<char*>(out);
  transferAll(extent.size, "read", name_, [&](std::size_t done) {
    return ::pread(fd_, p + done, extent.size - done, static_cast<off_t>(extent.offset + done));
  });
}

Extent writeBlock(File& file, const std::vector<Vertex>& vertices, const std::vector<Triangle>& triangles) {
  const std::uint32_t header[2] = {static_cast<std::uint32_t>(vertices.size()),
                                   static_cast<std::uint32_t>(triangles.size())};
  std::vector<char> bytes(sizeof(header) + vertices.size() * sizeof(Vertex) + triangles.size() * sizeof(Triangle));
  std::memcpy(bytes.data(), header, sizeof(header));
  std::memcpy(bytes.data() + sizeof(header), vertices.data(), vertices.size() * sizeof(Vertex));
  std::memcpy(bytes.data() + sizeof(header) + vertices.size() * sizeof(Vertex), triangles.data(),
              triangles.size() * sizeof(Triangle));
  return file.append(bytes.data(), bytes.size());
}

CellGeometry readCell(const File& file, const std::vector<Extent>& blocks) {
  CellGeometry cell;
  std::uint64_t bytes = 0;
  for (const Extent& e : blocks) bytes = std::max(bytes, e.size);
  std::vector<char> buffer(bytes);
  std::vector<Vertex> all;
  for (const Extent& e : blocks) {
    file.read(e, buffer.data());
    std::uint32_t header[2];
    std::memcpy(header, buffer.data(), sizeof(header));
    if (sizeof(header) + std::uint64_t(header[0]) * sizeof(Vertex) + std::uint64_t(header[1]) * sizeof(Triangle) !=
        e.size)
      throw std::runtime_error("spill block of the wrong size");
    const std::uint32_t base = static_cast<std::uint32_t>(all.size());
    const std::size_t t0 = cell.triangles.size();
    all.resize(all.size() + header[0]);
    std::memcpy(all.data() + base, buffer.data() + sizeof(header), header[0] * sizeof(Vertex));
    cell.triangles.resize(t0 + header[1]);
    std::memcpy(cell.triangles.data() + t0, buffer.data() + sizeof(header) + header[0] * sizeof(Vertex),
                header[1] * sizeof(Triangle));
    for (std::size_t i = t0; i < cell.triangles.size(); ++i)
      for (std::uint32_t& v : cell.triangles[i].v) v += base;
  }
  // Blocks share vertices: keep one per id, sorted, and renumber the triangles (one sort of
  // (id, index) keys: cheaper than sorting the 32-byte records).
  std::vector<std::uint64_t> keys(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) keys[i] = (std::uint64_t(all[i].id) << 32) | i;
  std::sort(keys.begin(), keys.end());
  std::vector<std::uint32_t> remap(all.size());
  cell.vertices.reserve(all.size());
  for (std::size_t k = 0; k < keys.size(); ++k) {
    const auto i = static_cast<std::uint32_t>(keys[k]);
    if (k == 0 || (keys[k] >> 32) != (keys[k - 1] >> 32)) cell.vertices.push_back(all[i]);
    remap[i] = static_cast<std::uint32_t>(cell.vertices.size() - 1);
  }
  for (Triangle& t : cell.triangles)
    for (std::uint32_t& v : t.v) v = remap[v];
  return cell;
}

Router::Router(File& file, std::size_t cells, std::size_t buffer_triangles)
    : file_(file), capacity_(std::max<std::size_t>(1, buffer_triangles)), buffers_(cells), blocks_(cells),
      counts_(cells, 0) {}

void Router::add(std::uint32_t cell, const Vertex& a, const Vertex& b, const Vertex& c, std::uint32_t source) {
  std::vector<Corner>& buffer = buffers_[cell];
  if (buffer.capacity() < capacity_) buffer.reserve(capacity_);
  buffer.push_back({{a, b, c}, source});
  ++counts_[cell];
  if (buffer.size() >= capacity_) flush(cell);
}

void Router::flush(std::uint32_t cell) {
  std::vector<Corner>& buffer = buffers_[cell];
  if (buffer.empty()) return;
  // Sort (id, corner) keys once: the distinct vertices in id order and every corner's index.
  scratch_keys_.resize(buffer.size() * 3);
  for (std::size_t t = 0; t < buffer.size(); ++t)
    for (int k = 0; k < 3; ++k) scratch_keys_[3 * t + k] = (std::uint64_t(buffer[t].v[k].id) << 32) | (3 * t + k);
  std::sort(scratch_keys_.begin(), scratch_keys_.end());
  scratch_vertices_.clear();
  scratch_triangles_.resize(buffer.size());
  for (std::size_t k = 0; k < scratch_keys_.size(); ++k) {
    const auto corner = static_cast<std::uint32_t>(scratch_keys_[k]);
    if (k == 0 || (scratch_keys_[k] >> 32) != (scratch_keys_[k - 1] >> 32))
      scratch_vertices_.push_back(buffer[corner / 3].v[corner % 3]);
    scratch_triangles_[corner / 3].v[corner % 3] = static_cast<std::uint32_t>(scratch_vertices_.size() - 1);
  }
  for (std::size_t t = 0; t < buffer.size(); ++t) scratch_triangles_[t].source = buffer[t].source;
  blocks_[cell].push_back(writeBlock(file_, scratch_vertices_, scratch_triangles_));
  buffer.clear();
}

void Router::finish() {
  for (std::uint32_t c = 0; c < buffers_.size(); ++c) {
    flush(c);
    std::vector<Corner>().swap(buffers_[c]);
  }
}

}  // namespace patina::bake::spill
