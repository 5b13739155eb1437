// Writer of one published, immutable baked version (protocol/model_file_format.h; read by
// catalog/model_file.h), in one of two formats chosen by the name of `out`:
//
// `patina-model/2` (any `out` not ending in ".sqlite", the worker's format): a folder `out/`
// holding `index.json` (packIndex() of the index, serialised once with the scene as its "scene"
// member) and
// `chunks.pack` (the chunks back to back, in node order). Written into a temporary folder beside
// `out`, both files fsynced, and renamed to `out`; on failure nothing is left at `out`. The stage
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

#include "patina/protocol/model_index.h"
#include "patina/protocol/status.h"

namespace patina::bake {

struct ModelFileContents {
  protocol::ModelIndex index;  // a patina-model/1 index, as the encoder builds it
  nlohmann::json scene;
  const std::vector<std::vector<std::uint8_t>>* chunks = nullptr;  // by node id
  nlohmann::json stats = nlohmann::json::array();                  // protocol::StageRecord list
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

// Lowercase hex SHA-256 of bytes.
std::string sha256Hex(const std::uint8_t* data, std::size_t size);

}  // namespace patina::bake
