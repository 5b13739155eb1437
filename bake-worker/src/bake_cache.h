// The bake cache (issue 7 "effects economy", issue 4 "reruns only what changed", issue 6 "only
// bakeColor re-runs"): what a stage produced in an earlier bake of the same model, stored as one
// file per stage and key, so runBake() can load it instead of running the stage again. The
// pipeline (pipeline.cpp) decides keys and what to reuse; this file only knows bytes:
//   * content hashes (SHA-256) of input files,
//   * the (de)serialization of a whole PatchDag and of the per-node attributes and index
//     members one attribute stage added,
//   * entry files `<dir>/<stage>-<key>.bin`: a 56-byte header (magic "PATINACB", format
//     version, payload size, SHA-256 of the payload) and the payload, written under a temporary
//     name and renamed into place only when the whole bake succeeded (commit()).
// A missing, truncated or corrupt entry is a miss with a reason, never an error; a failure to
// write one never fails a bake. Payloads are little-endian (the layouts below); the format
// version changes whenever a layout or a field of PatchNode / VertexAttribute does.
#pragma once

#include <cstdint>
#include <filesystem>
#include <set>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/hierarchy.h"
#include "patina/protocol/status.h"

namespace patina::bake {

// Bumped with every change of the entry header or a payload layout.
inline constexpr std::uint32_t kBakeCacheFormat = 1;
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

// Payload layouts. `metrics` (the stage's report metrics) travels with every entry.
std::vector<std::uint8_t> encodeHierarchyEntry(const nlohmann::json& metrics, const PatchDag& dag);
std::vector<std::uint8_t> encodeStageEntry(const nlohmann::json& metrics, const StageOutputs& outputs);
std::vector<std::uint8_t> encodeMetricsEntry(const nlohmann::json& metrics);
// Decoders of (checksummed) payloads; they still check every length and return
// kInvalidArgument "<what>: <reason>" rather than trust it. decodeStageEntry checks the
// attributes against `dag` (same node count, data size = vertices x components x type size).
protocol::Status decodeHierarchyEntry(std::span<const std::uint8_t> payload, nlohmann::json& metrics, PatchDag& dag);
protocol::Status decodeStageEntry(std::span<const std::uint8_t> payload, const PatchDag& dag, nlohmann::json& metrics,
                                  StageOutputs& outputs);
protocol::Status decodeMetricsEntry(std::span<const std::uint8_t> payload, nlohmann::json& metrics);

// One model's cache folder. Not thread-safe; one BakeCache per bake.
class BakeCache {
 public:
  explicit BakeCache(std::filesystem::path dir);
  ~BakeCache();  // abandon()s pending entries
  BakeCache(const BakeCache&) = delete;
  BakeCache& operator=(const BakeCache&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  // "<stage>-<key>.bin"
  static std::string entryName(std::string_view stage, std::string_view key);

  // Cheap check: the entry exists and its header is valid with the file size it announces.
  // On false, `why` says why (absent: "absent").
  bool probe(std::string_view stage, std::string_view key, std::string* why = nullptr) const;
  // The verified payload. Errors (a miss, never fatal): kNotFound "absent", kInvalidArgument
  // "<name>: truncated (N of M bytes)", "<name>: not a bake cache entry", "<name>: format
  // version V, expected 1", "<name>: checksum mismatch".
  protocol::StatusOr<std::vector<std::uint8_t>> read(std::string_view stage, std::string_view key) const;
  // Writes the entry under a temporary name in dir() (creating dir() when needed); it becomes
  // visible at commit(). Errors: kIoError "<file>: <reason>" (the caller goes on without it).
  protocol::Status stage(std::string_view stage, std::string_view key, std::span<const std::uint8_t> payload);
  // Marks an existing entry as used by this bake (kept by commit()).
  void keep(std::string_view stage, std::string_view key);
  // After a successful bake: renames the pending entries into place, then deletes every other
  // entry (and stray temporary) in dir(), so the folder holds exactly this bake's set. Returns
  // the number of files deleted; failures are ignored (the next bake retries).
  int commit();
  // After a failed bake: removes the pending temporaries; the folder is as it was.
  void abandon();

 private:
  std::filesystem::path dir_;
  std::vector<std::pair<std::filesystem::path, std::filesystem::path>> pending_;  // temp -> final
  std::set<std::string> used_;                                                    // entry names
};

}  // namespace patina::bake
