// The bake cache (issue 7 "effects economy", issue 4 "reruns only what changed", issue 6 "only
// bakeColor re-runs"): what a stage produced in an earlier bake of the same model, stored as one
// file per stage and key, so runBake() can load it instead of running the stage again. The
// pipeline (pipeline.cpp) decides keys and what to reuse; this file only knows bytes:
//   * content hashes (SHA-256) of input files,
//   * the (de)serialization of a whole PatchDag and of the per-node attributes and index
//     members one attribute stage added,
//   * entries, blobs `<prefix><stage>-<key>.bin` of a blob store (the worker's: prefix
//     "cache/model<id>/", docs/blob_store.md; `patina-bake bake --cache DIR`: a LocalBlobStore at
//     DIR, no prefix): a 56-byte header (magic "PATINACB", format version, payload size, SHA-256
//     of the payload) and the payload, written by a BlobWriter that commits only when the whole
//     bake succeeded (commit()), so a bake killed mid-write leaves no entry, only the store's
//     temporary (swept).
// A missing, truncated or corrupt entry is a miss with a reason, never an error; a failure to
// write one never fails a bake. Payloads are little-endian (the layouts below); the format
// version changes whenever a layout or a field of PatchNode / VertexAttribute does.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "patina/blobstore/blob_store.h"
#include "patina/protocol/status.h"

namespace patina::bake {

// Bumped with every change of the entry header or a payload layout (2: the hierarchy entry in
// length-prefixed records, streamed node by node).
inline constexpr std::uint32_t kBakeCacheFormat = 2;
inline constexpr std::size_t kBakeCacheHeaderBytes = 56;

// Lowercase hex SHA-256 of a file's bytes, read in 1 MiB blocks (memory independent of size).
// Errors: kNotFound "<file>: no such file", kIoError "<file>: cannot read".
protocol::StatusOr<std::string> fileSha256(const std::filesystem::path& file);
// Lowercase hex SHA-256 of a string.
std::string textSha256(std::string_view text);
// fileSha256 of a file; for a folder (a patina-model/2 version), the SHA-256 of the text
// "folder" + "\n<relative name> <fileSha256>" for each regular file below it in name order, so
// two folders with the same files and bytes hash alike wherever they are. Errors as fileSha256's,
// or kIoError "<folder>: cannot list: <reason>".
protocol::StatusOr<std::string> pathSha256(const std::filesystem::path& path);

// What one attribute stage added to the state: the attributes it appended to every node (same
// order as dag.nodes) and the index_extensions members it added or changed.
struct StageOutputs {
  std::vector<std::vector<VertexAttribute>> node_attributes;
  nlohmann::json index_extensions = nlohmann::json::object();
};

// Receives a payload piece by piece.
using PayloadSink = std::function<protocol::Status(std::span<const std::uint8_t>)>;
// Where a payload is read from in order; read() is false when fewer than `size` bytes are left.
class PayloadSource {
 public:
  virtual ~PayloadSource() = default;
  virtual bool read(void* out, std::size_t size) = 0;
  virtual std::uint64_t remaining() const = 0;
};

// Payload layouts. `metrics` (the stage's report metrics) travels with every entry.
// The hierarchy entry piece by piece (one node record at a time: a streamed DAG is read back
// from its store, never held), and whole.
protocol::Status writeHierarchyEntry(const nlohmann::json& metrics, const PatchDag& dag, const PayloadSink& sink);
std::vector<std::uint8_t> encodeHierarchyEntry(const nlohmann::json& metrics, const PatchDag& dag);
std::vector<std::uint8_t> encodeStageEntry(const nlohmann::json& metrics, const StageOutputs& outputs);
std::vector<std::uint8_t> encodeMetricsEntry(const nlohmann::json& metrics);
// Decoders of (checksummed) payloads; they still check every length and return
// kInvalidArgument "<what>: <reason>" rather than trust it. decodeStageEntry checks the
// attributes against `dag` (same node count, data size = vertices x components x type size).
protocol::Status decodeHierarchyEntry(std::span<const std::uint8_t> payload, nlohmann::json& metrics, PatchDag& dag);
// The same from a source, one node at a time; with `spill_dir` the DAG comes back streamed (its
// geometry in a new store in that folder, "" = $TMPDIR), else in memory.
protocol::Status readHierarchyEntry(PayloadSource& source, nlohmann::json& metrics, PatchDag& dag,
                                    const std::filesystem::path* spill_dir);
protocol::Status decodeStageEntry(std::span<const std::uint8_t> payload, const PatchDag& dag, nlohmann::json& metrics,
                                  StageOutputs& outputs);
protocol::Status decodeMetricsEntry(std::span<const std::uint8_t> payload, nlohmann::json& metrics);

// One model's cache: the entries under a key prefix of a blob store. Not thread-safe; one
// BakeCache per bake.
class BakeCache {
 public:
  // The entries `<prefix><stage>-<key>.bin` of `store` (prefix "" or ending in '/').
  BakeCache(blobstore::BlobStore& store, std::string prefix);
  // A plain folder: a LocalBlobStore at `dir`, no prefix.
  explicit BakeCache(const std::filesystem::path& dir);
  ~BakeCache();  // abandon()s pending entries
  BakeCache(const BakeCache&) = delete;
  BakeCache& operator=(const BakeCache&) = delete;

  // Where the entries are, for messages: the folder, or the store's key prefix.
  const std::string& where() const { return where_; }
  // "<stage>-<key>.bin"
  static std::string entryName(std::string_view stage, std::string_view key);

  // Cheap check: the entry exists and its header is valid with the file size it announces.
  // On false, `why` says why (absent: "absent").
  bool probe(std::string_view stage, std::string_view key, std::string* why = nullptr) const;
  // The verified payload. Errors (a miss, never fatal): kNotFound "absent", kInvalidArgument
  // "<name>: truncated (N of M bytes)", "<name>: not a bake cache entry", "<name>: format
  // version V, expected 1", "<name>: checksum mismatch".
  protocol::StatusOr<std::vector<std::uint8_t>> read(std::string_view stage, std::string_view key) const;
  // The verified payload as a source read in 1 MiB blocks (memory independent of its size): the
  // checksum is checked in a first pass over the blob. Errors as read()'s.
  protocol::StatusOr<std::unique_ptr<PayloadSource>> openPayload(std::string_view stage, std::string_view key) const;
  // Writes the entry through a BlobWriter; it becomes visible at commit(). Errors: the store's
  // status as "<where()>: <key>: <reason>" (the caller goes on without it).
  protocol::Status stage(std::string_view stage, std::string_view key, std::span<const std::uint8_t> payload);
  // stage() for a payload too large to hold: `produce` is called twice, to checksum the payload
  // and to write it, and must give the same bytes both times.
  protocol::Status stageStream(std::string_view stage, std::string_view key,
                               const std::function<protocol::Status(const PayloadSink&)>& produce);
  // Marks an existing entry as used by this bake (kept by commit()).
  void keep(std::string_view stage, std::string_view key);
  // After a successful bake: commits the pending entries, then removes every other entry
  // (`*.bin`) under the prefix, so it holds exactly this bake's set. Returns the number of
  // entries removed; failures are ignored (the next bake retries). A writer killed mid-way
  // leaves only the store's temporary, never an entry (BlobStore::sweepAbandonedWrites).
  int commit();
  // After a failed bake: aborts the pending writers; the cache is as it was.
  void abandon();

 private:
  std::unique_ptr<blobstore::BlobStore> owned_;  // the folder's store (the path constructor)
  blobstore::BlobStore& store_;
  std::string prefix_;
  std::string where_;
  std::vector<std::pair<std::string, std::unique_ptr<blobstore::BlobWriter>>> pending_;  // name, writer
  std::set<std::string> used_;                                                           // entry names
};

}  // namespace patina::bake
