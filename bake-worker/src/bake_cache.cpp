// The bake cache: see bake_cache.h.
#include "bake_cache.h"

#include "failpoint.h"

#include <openssl/evp.h>

#include <algorithm>
#include <array>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <type_traits>

namespace patina::bake {

namespace fs = std::filesystem;
using protocol::Status;
using protocol::StatusOr;

namespace {

constexpr char kMagic[8] = {'P', 'A', 'T', 'I', 'N', 'A', 'C', 'B'};

std::string hex(const unsigned char* digest, unsigned int length) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned int i = 0; i < length; ++i) {
    out.push_back(kHex[digest[i] >> 4]);
    out.push_back(kHex[digest[i] & 15]);
  }
  return out;
}

class Sha256 {
 public:
  Sha256() : ctx_(EVP_MD_CTX_new(), EVP_MD_CTX_free) { EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr); }
  void update(const void* data, std::size_t size) { EVP_DigestUpdate(ctx_.get(), data, size); }
  std::array<unsigned char, 32> digest() {
    std::array<unsigned char, 32> out{};
    unsigned int length = 0;
    EVP_DigestFinal_ex(ctx_.get(), out.data(), &length);
    return out;
  }

 private:
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> ctx_;
};

// --- payload writer / reader (little-endian host; x86-64 and arm64 both are) ---

class Writer {
 public:
  std::vector<std::uint8_t> bytes;
  template <typename T>
  void pod(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    bytes.insert(bytes.end(), p, p + sizeof(T));
  }
  template <typename T>
  void array(const std::vector<T>& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    pod(std::uint64_t(v.size()));
    const auto* p = reinterpret_cast<const std::uint8_t*>(v.data());
    bytes.insert(bytes.end(), p, p + v.size() * sizeof(T));
  }
  void text(const std::string& s) {
    pod(std::uint64_t(s.size()));
    bytes.insert(bytes.end(), s.begin(), s.end());
  }
};

class Reader {
 public:
  explicit Reader(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  template <typename T>
  bool pod(T& v) {
    if (bytes_.size() - at_ < sizeof(T)) return false;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return true;
  }
  template <typename T>
  bool array(std::vector<T>& v) {
    std::uint64_t n = 0;
    if (!pod(n) || n > (bytes_.size() - at_) / sizeof(T)) return false;
    v.resize(std::size_t(n));
    std::memcpy(v.data(), bytes_.data() + at_, std::size_t(n) * sizeof(T));
    at_ += std::size_t(n) * sizeof(T);
    return true;
  }
  bool text(std::string& s) {
    std::uint64_t n = 0;
    if (!pod(n) || n > bytes_.size() - at_) return false;
    s.assign(reinterpret_cast<const char*>(bytes_.data() + at_), std::size_t(n));
    at_ += std::size_t(n);
    return true;
  }
  bool json(nlohmann::json& j) {
    std::string s;
    if (!text(s)) return false;
    j = nlohmann::json::parse(s, nullptr, false);
    return !j.is_discarded();
  }
  bool atEnd() const { return at_ == bytes_.size(); }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
};

Status bad(const std::string& what) { return protocol::invalidArgument(what); }

void writeAttribute(Writer& w, const VertexAttribute& a) {
  w.text(a.name);
  w.pod(std::uint8_t(a.type));
  w.pod(std::int32_t(a.components));
  w.array(a.data);
  w.text(a.encoding.dump());
}

bool readAttribute(Reader& r, VertexAttribute& a) {
  std::uint8_t type = 0;
  std::int32_t components = 0;
  if (!r.text(a.name) || !r.pod(type) || !r.pod(components) || !r.array(a.data) || !r.json(a.encoding)) return false;
  if (type > std::uint8_t(AttributeType::kFloat32) || components < 1 || components > 16) return false;
  a.type = AttributeType(type);
  a.components = components;
  return true;
}

void writeAttributes(Writer& w, const std::vector<VertexAttribute>& list) {
  w.pod(std::uint32_t(list.size()));
  for (const VertexAttribute& a : list) writeAttribute(w, a);
}

bool readAttributes(Reader& r, std::vector<VertexAttribute>& list) {
  std::uint32_t n = 0;
  if (!r.pod(n) || n > 1024) return false;
  list.resize(n);
  for (VertexAttribute& a : list)
    if (!readAttribute(r, a)) return false;
  return true;
}

bool attributeFits(const VertexAttribute& a, std::size_t vertices) {
  return a.data.size() == vertices * std::size_t(a.components) * attributeTypeSize(a.type);
}

}  // namespace

StatusOr<std::string> fileSha256(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    std::error_code ec;
    if (!fs::exists(file, ec)) return protocol::notFound(file.string() + ": no such file");
    return protocol::ioError(file.string() + ": cannot read");
  }
  Sha256 sha;
  std::vector<char> block(1 << 20);
  while (in) {
    in.read(block.data(), std::streamsize(block.size()));
    if (in.gcount() > 0) sha.update(block.data(), std::size_t(in.gcount()));
  }
  if (in.bad()) return protocol::ioError(file.string() + ": cannot read");
  const auto d = sha.digest();
  return hex(d.data(), unsigned(d.size()));
}

std::string textSha256(std::string_view text) {
  Sha256 sha;
  sha.update(text.data(), text.size());
  const auto d = sha.digest();
  return hex(d.data(), unsigned(d.size()));
}

StatusOr<std::string> pathSha256(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) return fileSha256(path);
  // Every regular file below, by its relative name (generic form: the same on every system).
  std::vector<std::pair<std::string, fs::path>> files;
  for (fs::recursive_directory_iterator it(path, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code type_ec;
    if (it->is_regular_file(type_ec)) files.emplace_back(it->path().lexically_relative(path).generic_string(), *it);
  }
  if (ec) return protocol::ioError(path.string() + ": cannot list: " + ec.message());
  std::sort(files.begin(), files.end());
  std::string listing = "folder";
  for (const auto& [name, file] : files) {
    PATINA_ASSIGN_OR_RETURN(std::string sha, fileSha256(file));
    listing.append("\n").append(name).append(" ").append(sha);
  }
  return textSha256(listing);
}

// --- payloads ---
// hierarchy: records, each u64 length + bytes: first the header (metrics, origin[3] f64,
//            has_colors u8, roots, stats (3 u64, i32, array u64, f64), u32 node count, u8 has
//            finest bounds, bounds[2][3] f32), then one per node (id u32, level i32, positions,
//            normals, colors, source_vertices, triangles, patches, attributes, error f64,
//            sphere[4] f64, children, parents). Arrays are u64 count + raw elements.
// stage:     metrics, index members (JSON text), u32 node count, per node: u32 vertex count,
//            attributes (u32 count, each name, type u8, components i32, data, encoding JSON).
// metrics:   metrics.

namespace {

Status emitRecord(const PayloadSink& sink, const std::vector<std::uint8_t>& record) {
  const std::uint64_t size = record.size();
  PATINA_RETURN_IF_ERROR(sink(std::span(reinterpret_cast<const std::uint8_t*>(&size), sizeof size)));
  return sink(record);
}

// One length-prefixed record of a source; false when cut short.
bool readRecord(PayloadSource& source, std::vector<std::uint8_t>& record) {
  std::uint64_t size = 0;
  if (!source.read(&size, sizeof size) || size > source.remaining()) return false;
  record.resize(std::size_t(size));
  return source.read(record.data(), record.size());
}

class SpanSource : public PayloadSource {
 public:
  explicit SpanSource(std::span<const std::uint8_t> bytes) : bytes_(bytes) {}
  bool read(void* out, std::size_t size) override {
    if (bytes_.size() - at_ < size) return false;
    std::memcpy(out, bytes_.data() + at_, size);
    at_ += size;
    return true;
  }
  std::uint64_t remaining() const override { return bytes_.size() - at_; }

 private:
  std::span<const std::uint8_t> bytes_;
  std::size_t at_ = 0;
};

}  // namespace

Status writeHierarchyEntry(const nlohmann::json& metrics, const PatchDag& dag, const PayloadSink& sink) {
  Writer w;
  w.text(metrics.dump());
  w.pod(dag.origin);
  w.pod(std::uint8_t(dag.has_colors));
  w.array(dag.roots);
  w.pod(dag.stats.input_triangles);
  w.pod(dag.stats.stored_triangles);
  w.pod(dag.stats.stored_vertices);
  w.pod(std::int32_t(dag.stats.levels));
  w.array(dag.stats.triangles_per_level);
  w.pod(dag.stats.seconds);
  w.pod(std::uint32_t(dag.nodes.size()));
  w.pod(std::uint8_t(dag.finest_bounds.has_value()));
  w.pod(dag.finest_bounds.value_or(std::array<Vec3f, 2>{}));
  PATINA_RETURN_IF_ERROR(emitRecord(sink, w.bytes));
  for (const PatchNode& stored : dag.nodes) {
    PatchNode loaded;
    const PatchNode* n = &stored;
    if (dag.streamed()) {
      loaded = stored;
      try {
        dag.loadGeometry(loaded);
      } catch (const std::exception& e) {
        return protocol::ioError(std::string("hierarchy entry: ") + e.what());
      }
      n = &loaded;
    }
    w.bytes.clear();
    w.pod(n->id);
    w.pod(std::int32_t(n->level));
    w.array(n->positions);
    w.array(n->normals);
    w.array(n->colors);
    w.array(n->source_vertices);
    w.array(n->triangles);
    w.array(n->patches);
    writeAttributes(w, n->attributes);
    w.pod(n->error);
    w.pod(n->sphere);
    w.array(n->children);
    w.array(n->parents);
    PATINA_RETURN_IF_ERROR(emitRecord(sink, w.bytes));
  }
  return Status::ok();
}

std::vector<std::uint8_t> encodeHierarchyEntry(const nlohmann::json& metrics, const PatchDag& dag) {
  std::vector<std::uint8_t> out;
  const Status written = writeHierarchyEntry(metrics, dag, [&](std::span<const std::uint8_t> piece) {
    out.insert(out.end(), piece.begin(), piece.end());
    return Status::ok();
  });
  if (!written.isOk()) throw std::runtime_error(written.message());
  return out;
}

Status readHierarchyEntry(PayloadSource& source, nlohmann::json& metrics, PatchDag& dag, const fs::path* spill_dir) {
  std::vector<std::uint8_t> record;
  if (!readRecord(source, record)) return bad("hierarchy entry: header cut short");
  Reader r(record);
  PatchDag out;
  std::uint8_t colors = 0, has_bounds = 0;
  std::int32_t levels = 0;
  std::uint32_t nodes = 0;
  std::array<Vec3f, 2> bounds{};
  if (!r.json(metrics) || !r.pod(out.origin) || !r.pod(colors) || !r.array(out.roots) ||
      !r.pod(out.stats.input_triangles) || !r.pod(out.stats.stored_triangles) || !r.pod(out.stats.stored_vertices) ||
      !r.pod(levels) || !r.array(out.stats.triangles_per_level) || !r.pod(out.stats.seconds) || !r.pod(nodes) ||
      !r.pod(has_bounds) || !r.pod(bounds) || !r.atEnd()) {
    return bad("hierarchy entry: header cut short");
  }
  out.has_colors = colors != 0;
  out.stats.levels = levels;
  if (has_bounds) out.finest_bounds = bounds;
  // Every node record is at least its 8-byte length.
  if (nodes > source.remaining() / 8) return bad("hierarchy entry: node count " + std::to_string(nodes) + " too large");
  if (spill_dir) {
    try {
      out.geometry = std::make_shared<RecordStore>(*spill_dir, "nodes");
    } catch (const std::runtime_error& e) {
      return protocol::ioError(std::string("hierarchy entry: ") + e.what());
    }
  }
  out.nodes.resize(nodes);
  for (std::uint32_t i = 0; i < nodes; ++i) {
    const std::string where = "hierarchy entry: node " + std::to_string(i);
    if (!readRecord(source, record)) return bad(where + ": cut short");
    Reader nr(record);
    PatchNode& n = out.nodes[i];
    std::int32_t level = 0;
    if (!nr.pod(n.id) || !nr.pod(level) || !nr.array(n.positions) || !nr.array(n.normals) || !nr.array(n.colors) ||
        !nr.array(n.source_vertices) || !nr.array(n.triangles) || !nr.array(n.patches) ||
        !readAttributes(nr, n.attributes) || !nr.pod(n.error) || !nr.pod(n.sphere) || !nr.array(n.children) ||
        !nr.array(n.parents) || !nr.atEnd()) {
      return bad(where + ": cut short");
    }
    n.level = level;
    const std::size_t v = n.positions.size();
    if (n.id != i || (n.normals.size() != v && !n.normals.empty()) || (n.colors.size() != v && !n.colors.empty()) ||
        n.source_vertices.size() != v || v > 65535) {
      return bad(where + ": inconsistent sizes");
    }
    for (const Triangle16& t : n.triangles)
      for (const std::uint16_t k : t)
        if (k >= v) return bad(where + ": vertex index out of range");
    for (const VertexAttribute& a : n.attributes)
      if (!attributeFits(a, v)) return bad(where + ": attribute size");
    n.vertex_count = static_cast<std::uint32_t>(v);
    n.triangle_count = static_cast<std::uint32_t>(n.triangles.size());
    if (out.geometry) {
      try {
        out.geometry->put(i, encodeNodeGeometry(n));
      } catch (const std::runtime_error& e) {
        return protocol::ioError(where + ": " + e.what());
      }
      out.releaseGeometry(n);
    }
  }
  for (const std::uint32_t root : out.roots)
    if (root >= nodes) return bad("hierarchy entry: root out of range");
  if (source.remaining() != 0) return bad("hierarchy entry: trailing bytes");
  dag = std::move(out);
  return Status::ok();
}

Status decodeHierarchyEntry(std::span<const std::uint8_t> payload, nlohmann::json& metrics, PatchDag& dag) {
  SpanSource source(payload);
  return readHierarchyEntry(source, metrics, dag, nullptr);
}

std::vector<std::uint8_t> encodeStageEntry(const nlohmann::json& metrics, const StageOutputs& outputs) {
  Writer w;
  w.text(metrics.dump());
  w.text(outputs.index_extensions.dump());
  w.pod(std::uint32_t(outputs.node_attributes.size()));
  for (const std::vector<VertexAttribute>& list : outputs.node_attributes) {
    // The vertex count the data was made for (checked against the DAG on load).
    const std::size_t vertices =
        list.empty() ? 0 : list[0].data.size() / (std::size_t(list[0].components) * attributeTypeSize(list[0].type));
    w.pod(std::uint32_t(vertices));
    writeAttributes(w, list);
  }
  return std::move(w.bytes);
}

Status decodeStageEntry(std::span<const std::uint8_t> payload, const PatchDag& dag, nlohmann::json& metrics,
                        StageOutputs& outputs) {
  Reader r(payload);
  StageOutputs out;
  std::uint32_t nodes = 0;
  if (!r.json(metrics) || !r.json(out.index_extensions) || !out.index_extensions.is_object() || !r.pod(nodes)) {
    return bad("stage entry: header cut short");
  }
  if (nodes != dag.nodes.size()) {
    return bad("stage entry: " + std::to_string(nodes) + " nodes, the hierarchy has " +
               std::to_string(dag.nodes.size()));
  }
  out.node_attributes.resize(nodes);
  for (std::uint32_t i = 0; i < nodes; ++i) {
    std::uint32_t vertices = 0;
    if (!r.pod(vertices) || !readAttributes(r, out.node_attributes[i])) {
      return bad("stage entry: node " + std::to_string(i) + ": cut short");
    }
    for (const VertexAttribute& a : out.node_attributes[i])
      if (!attributeFits(a, dag.nodes[i].vertexCount()))
        return bad("stage entry: node " + std::to_string(i) + ": attribute " + a.name + " does not fit the node");
  }
  if (!r.atEnd()) return bad("stage entry: trailing bytes");
  outputs = std::move(out);
  return Status::ok();
}

std::vector<std::uint8_t> encodeMetricsEntry(const nlohmann::json& metrics) {
  Writer w;
  w.text(metrics.dump());
  return std::move(w.bytes);
}

Status decodeMetricsEntry(std::span<const std::uint8_t> payload, nlohmann::json& metrics) {
  Reader r(payload);
  if (!r.json(metrics) || !r.atEnd()) return bad("metrics entry: malformed");
  return Status::ok();
}

// --- entry files ---
// header: magic[8], u32 format, u32 reserved (0), u64 payload bytes, sha256(payload)[32].

BakeCache::BakeCache(blobstore::BlobStore& store, std::string prefix)
    : store_(store), prefix_(std::move(prefix)), where_(prefix_.empty() ? std::string("the bake cache") : prefix_) {}

BakeCache::BakeCache(const fs::path& dir)
    : owned_(std::make_unique<blobstore::LocalBlobStore>(dir)), store_(*owned_), where_(dir.string()) {}

BakeCache::~BakeCache() { abandon(); }

std::string BakeCache::entryName(std::string_view stage, std::string_view key) {
  return std::string(stage) + "-" + std::string(key) + ".bin";
}

namespace {

struct Header {
  char magic[8];
  std::uint32_t format;
  std::uint32_t reserved;
  std::uint64_t payload;
  unsigned char sha[32];
};
static_assert(sizeof(Header) == kBakeCacheHeaderBytes);

// Reads and checks the header against the blob's size; "" when fine, else the reason.
std::string checkHeader(const blobstore::BlobReader& blob, const std::string& name, Header& h) {
  const std::uint64_t size = blob.size();
  if (size < sizeof(Header)) {
    return name + ": truncated (" + std::to_string(size) + " of " + std::to_string(sizeof(Header)) + " header bytes)";
  }
  auto bytes = blob.read(0, sizeof(Header));
  if (!bytes.isOk()) return name + ": cannot read";
  std::memcpy(&h, bytes->data(), sizeof h);
  if (std::memcmp(h.magic, kMagic, sizeof kMagic) != 0) return name + ": not a bake cache entry";
  if (h.format != kBakeCacheFormat) {
    return name + ": format version " + std::to_string(h.format) + ", expected " + std::to_string(kBakeCacheFormat);
  }
  if (h.payload != size - sizeof(Header)) {
    return name + ": truncated (" + std::to_string(size - sizeof(Header)) + " of " + std::to_string(h.payload) +
           " payload bytes)";
  }
  return "";
}

// The entry `name` (blob `key`) opened, its header read into `h` and checked: notFound "absent"
// when there is no such blob, bad(reason) when its header is wrong. What probe, read and
// openPayload start with.
StatusOr<std::unique_ptr<blobstore::BlobReader>> openEntry(blobstore::BlobStore& store, const std::string& key,
                                                           const std::string& name, Header& h) {
  auto blob = store.open(key);
  if (!blob.isOk()) return protocol::notFound("absent");
  const std::string reason = checkHeader(**blob, name, h);
  if (!reason.empty()) return bad(reason);
  return std::move(blob).value();
}

}  // namespace

bool BakeCache::probe(std::string_view stage, std::string_view key, std::string* why) const {
  const std::string name = entryName(stage, key);
  Header h{};
  const auto entry = openEntry(store_, prefix_ + name, name, h);
  if (why) *why = entry.status().message();  // "" when it is fine
  return entry.isOk();
}

StatusOr<std::vector<std::uint8_t>> BakeCache::read(std::string_view stage, std::string_view key) const {
  const std::string name = entryName(stage, key);
  Header h{};
  PATINA_ASSIGN_OR_RETURN(const std::unique_ptr<blobstore::BlobReader> blob,
                          openEntry(store_, prefix_ + name, name, h));
  auto bytes = blob->read(sizeof(Header), h.payload);
  if (!bytes.isOk()) return bad(name + ": truncated");
  std::vector<std::uint8_t> payload(bytes->begin(), bytes->end());
  Sha256 sha;
  sha.update(payload.data(), payload.size());
  if (sha.digest() != std::to_array(h.sha)) return bad(name + ": checksum mismatch");
  return payload;
}

namespace {

// A verified payload read from its blob in blocks.
class BlobSource : public PayloadSource {
 public:
  BlobSource(std::unique_ptr<blobstore::BlobReader> blob, std::uint64_t offset, std::uint64_t size)
      : blob_(std::move(blob)), at_(offset), end_(offset + size) {}
  bool read(void* out, std::size_t size) override {
    auto* p = static_cast<std::uint8_t*>(out);
    while (size > 0) {
      if (used_ == buffer_.size()) {
        if (at_ == end_) return false;
        auto block = blob_->read(at_, std::min<std::uint64_t>(kBlock, end_ - at_));
        if (!block.isOk()) return false;
        buffer_.assign(block->begin(), block->end());
        at_ += buffer_.size();
        used_ = 0;
      }
      const std::size_t n = std::min(size, buffer_.size() - used_);
      std::memcpy(p, buffer_.data() + used_, n);
      used_ += n;
      p += n;
      size -= n;
    }
    return true;
  }
  std::uint64_t remaining() const override { return end_ - at_ + (buffer_.size() - used_); }

 private:
  static constexpr std::uint64_t kBlock = 1 << 20;
  std::unique_ptr<blobstore::BlobReader> blob_;
  std::uint64_t at_, end_;
  std::vector<std::uint8_t> buffer_;
  std::size_t used_ = 0;
};

}  // namespace

StatusOr<std::unique_ptr<PayloadSource>> BakeCache::openPayload(std::string_view stage, std::string_view key) const {
  const std::string name = entryName(stage, key);
  Header h{};
  PATINA_ASSIGN_OR_RETURN(std::unique_ptr<blobstore::BlobReader> blob, openEntry(store_, prefix_ + name, name, h));
  Sha256 sha;
  for (std::uint64_t at = 0; at < h.payload;) {
    auto block = blob->read(sizeof(Header) + at, std::min<std::uint64_t>(1 << 20, h.payload - at));
    if (!block.isOk() || block->empty()) return bad(name + ": truncated");
    sha.update(block->data(), block->size());
    at += block->size();
  }
  if (sha.digest() != std::to_array(h.sha)) return bad(name + ": checksum mismatch");
  return std::unique_ptr<PayloadSource>(std::make_unique<BlobSource>(std::move(blob), sizeof(Header), h.payload));
}

Status BakeCache::stageStream(std::string_view stage, std::string_view key,
                              const std::function<Status(const PayloadSink&)>& produce) {
  const std::string name = entryName(stage, key);
  auto failed = [&](const Status& st) { return protocol::Status(st.code(), where_ + ": " + st.message()); };
  Header h{};
  std::memcpy(h.magic, kMagic, sizeof kMagic);
  h.format = kBakeCacheFormat;
  {
    Sha256 sha;
    std::uint64_t size = 0;
    PATINA_RETURN_IF_ERROR(produce([&](std::span<const std::uint8_t> piece) {
      sha.update(piece.data(), piece.size());
      size += piece.size();
      return Status::ok();
    }));
    h.payload = size;
    const auto digest = sha.digest();
    std::memcpy(h.sha, digest.data(), digest.size());
  }
  auto writer = store_.create(prefix_ + name);
  if (!writer.isOk()) return failed(writer.status());
  Status written = (*writer)->write(&h, sizeof h);
  std::uint64_t done = 0;
  bool halfway = false;
  if (written.isOk()) {
    written = produce([&](std::span<const std::uint8_t> piece) {
      if (!halfway && done >= h.payload / 2) {
        halfway = true;
        failpoint("bakeCache.midWrite");
      }
      done += piece.size();
      return (*writer)->write(piece.data(), piece.size());
    });
  }
  if (written.isOk() && done != h.payload)
    written = protocol::internalError(name + ": the payload changed while written");
  if (!written.isOk()) return failed(written);  // the writer aborts: nothing is left
  pending_.emplace_back(name, std::move(writer).value());
  used_.insert(name);
  return Status::ok();
}

Status BakeCache::stage(std::string_view stage, std::string_view key, std::span<const std::uint8_t> payload) {
  const std::string name = entryName(stage, key);
  auto failed = [&](const Status& st) { return protocol::Status(st.code(), where_ + ": " + st.message()); };
  auto writer = store_.create(prefix_ + name);
  if (!writer.isOk()) return failed(writer.status());
  Header h{};
  std::memcpy(h.magic, kMagic, sizeof kMagic);
  h.format = kBakeCacheFormat;
  h.payload = payload.size();
  Sha256 sha;
  sha.update(payload.data(), payload.size());
  const auto digest = sha.digest();
  std::memcpy(h.sha, digest.data(), digest.size());
  Status written = (*writer)->write(&h, sizeof h);
  const std::size_t half = payload.size() / 2;
  if (written.isOk()) written = (*writer)->write(payload.data(), half);
  failpoint("bakeCache.midWrite");
  if (written.isOk()) written = (*writer)->write(payload.data() + half, payload.size() - half);
  if (!written.isOk()) return failed(written);  // the writer aborts: nothing is left
  pending_.emplace_back(name, std::move(writer).value());
  used_.insert(name);
  return Status::ok();
}

void BakeCache::keep(std::string_view stage, std::string_view key) { used_.insert(entryName(stage, key)); }

int BakeCache::commit() {
  for (auto& [name, writer] : pending_) {
    if (!writer->commit().isOk()) used_.erase(name);
  }
  pending_.clear();
  int removed = 0;
  auto entries = store_.list(prefix_);
  if (!entries.isOk()) return removed;
  for (const blobstore::BlobInfo& entry : *entries) {
    const std::string name = entry.key.substr(prefix_.size());
    if (name.find('/') != std::string::npos || !name.ends_with(".bin") || used_.count(name)) continue;
    if (store_.remove(entry.key).isOk()) ++removed;
  }
  return removed;
}

void BakeCache::abandon() {
  for (auto& [name, writer] : pending_) writer->abort();
  pending_.clear();
}

}  // namespace patina::bake
