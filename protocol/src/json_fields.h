// Internal helpers of the protocol documents (job inputs, model index, stage reports, print and
// export job inputs): read one
// member of an untrusted JSON object with its JSON path in every message, the same message forms
// as scene.cpp ("<path>: must be an integer in [0, 65535], got -1").
#pragma once

#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol::json_fields {

// A JSON value as it appears in a message: compact, at most ~60 bytes, valid UTF-8.
std::string describe(const nlohmann::json& value);
// "inputs" + "mesh" -> "inputs.mesh"; keys that are not plain identifiers are quoted: inputs["a b"].
std::string member(const std::string& path, std::string_view key);
// "index.nodes" + 3 -> "index.nodes[3]".
std::string element(const std::string& path, std::size_t i);

Status typeError(const std::string& path, const std::string& expectation, const nlohmann::json& got);
Status requireObject(const nlohmann::json& value, const std::string& path);
Status requireArray(const nlohmann::json& value, const std::string& path);
// Every member of `object` is one of `known` ("<path>.x: unknown field (expected one of a, b)").
Status checkFields(const nlohmann::json& object, const std::string& path,
                   std::initializer_list<std::string_view> known);
// "<path>.<name>: missing" when absent.
Status requireMember(const nlohmann::json& object, const std::string& path, std::string_view name);

Status readString(const nlohmann::json& value, const std::string& path, std::string& out);
Status readBool(const nlohmann::json& value, const std::string& path, bool& out);
Status readUint(const nlohmann::json& value, const std::string& path, std::uint64_t hi, std::uint64_t& out);
Status readInt(const nlohmann::json& value, const std::string& path, std::int64_t lo, std::int64_t hi,
               std::int64_t& out);
// A finite number (integers accepted).
Status readNumber(const nlohmann::json& value, const std::string& path, double& out);
// n finite numbers.
Status readNumbers(const nlohmann::json& value, const std::string& path, std::size_t n, double* out);

// A 64-digit lower-case hex SHA-256.
bool isSha256(std::string_view text);

// `text` as a JSON document; invalidArgument "<path>: not valid JSON" when it is not one.
StatusOr<nlohmann::json> parseDocument(std::string_view text, const std::string& path);
// True when `text` is a JSON object with a member `name` (which kind of job inputs it is).
bool isObjectWith(std::string_view text, std::string_view name);

// The published version a worker job (a print, an export) reads, the "version" member of its
// inputs at `path`: {"model": m >= 1, "version": v >= 1, "file": "models/<m>/..."}, the file the
// version's own (no empty, "." or ".." segment), never a path elsewhere (the worker opens it
// under DATA). jobVersionJson writes the same object.
Status readJobVersion(const nlohmann::json& value, const std::string& path, std::int64_t& model, int& version,
                      std::string& file);
nlohmann::json jobVersionJson(std::int64_t model, int version, const std::string& file);

}  // namespace patina::protocol::json_fields
