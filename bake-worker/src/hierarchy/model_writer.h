// Writer of one published, immutable baked version (protocol/model_file_format.h; read by
// catalog/model_file.h), in one of two formats chosen by the name of `out`:
//
// `patina-model/2` (any `out` not ending in ".sqlite", the worker's format): a folder `out/`
// holding `index.json` (packIndex() of the index, serialised once with the scene as its "scene"
// member) and
// `chunks.pack` (the chunks back to back, in node order). Both files are written as anonymous
// files (O_TMPFILE) in `out`'s folder and fsynced, then linked into a temporary folder beside
// `out` that is renamed to `out`: on failure nothing is left at `out`, and a kill while the files
// are written leaves nothing at all. (Where the file system has no O_TMPFILE the files are
// written in the temporary folder itself.) A temporary of a writer that was killed (its process
// is gone) is removed by the next write into the same folder. An existing `out` is replaced by
// an atomic exchange (renameat2 RENAME_EXCHANGE), so readers and kills see the old or the new
// version, whole. The stage
// statistics are not part of the folder (a static server would publish them): the job keeps them.
//
// `patina-model/1` (`out` ending in ".sqlite", kept for offline bakes and old tools):
//   meta(key, value): 'format' = 'patina-model/1', 'index' = the index JSON, 'scene' = the scene
//   nodes(id, chunk, sha256): one chunk per node, sha256 lowercase hex (the strong ETag)
//   stats(stage, seconds, metrics): the build statistics of the stages that ran
// The file is written under a temporary name in the same folder, in one transaction, fsynced,
// and renamed over `out` (atomic on POSIX); on any failure the temporary file is removed and
// `out` is untouched.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "hierarchy/node_store.h"
#include "patina/protocol/model_index.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct ModelFileContents {
  protocol::ModelIndex index;  // a patina-model/1 index, as the encoder builds it
  nlohmann::json scene;
  const std::vector<std::vector<std::uint8_t>>* chunks = nullptr;  // by node id
  // The chunks streamed from a spill (EncodedModel::chunk_store), one at a time; used when
  // `chunks` is null.
  const RecordStore* chunk_store = nullptr;
  nlohmann::json stats = nlohmann::json::array();  // protocol::StageRecord list
};

// Errors: kIoError "<out>: <what>: <reason>"; kInvalidArgument "<out>: stats[2].name: missing"
// when a stats entry is no protocol::StageRecord.
protocol::Status writeModelFile(const std::filesystem::path& out, const ModelFileContents& contents);

// The patina-model/2 index of `index` (a patina-model/1 index as the encoder builds it) for
// `chunks` packed back to back in node order: format kModelPackFormat, pack kModelPackChunksFile,
// each node's offset. Fails with kInvalidArgument "index: has 3 nodes but there are 2 chunks" or
// "index.nodes[1].bytes: is not the chunk's 120 bytes".
protocol::StatusOr<protocol::ModelIndex> packIndex(const protocol::ModelIndex& index,
                                                   const std::vector<std::vector<std::uint8_t>>& chunks);
// The same from the chunks' sizes.
protocol::StatusOr<protocol::ModelIndex> packIndex(const protocol::ModelIndex& index,
                                                   const std::vector<std::uint64_t>& chunk_bytes);

// Lowercase hex SHA-256 of bytes.
std::string sha256Hex(const std::uint8_t* data, std::size_t size);

}  // namespace patina::bake
