// Writer of one published, immutable baked version: a `patina-model/1` SQLite file
// (protocol/model_file_format.h: format name and schema; read by catalog/model_file.h):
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

#include "patina/protocol/status.h"

namespace patina::bake {

struct ModelFileContents {
  nlohmann::json index;
  nlohmann::json scene;
  const std::vector<std::vector<std::uint8_t>>* chunks = nullptr;  // by node id
  nlohmann::json stats = nlohmann::json::array();                  // protocol::StageRecord list
};

// Errors: kIoError "<out>: <what>: <reason>"; kInvalidArgument "<out>: stats[2].name: missing"
// when a stats entry is no protocol::StageRecord.
protocol::Status writeModelFile(const std::filesystem::path& out, const ModelFileContents& contents);

// Lowercase hex SHA-256 of bytes.
std::string sha256Hex(const std::uint8_t* data, std::size_t size);

}  // namespace patina::bake
