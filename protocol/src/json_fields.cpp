// See json_fields.h.
#include "json_fields.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace patina::protocol::json_fields {

using nlohmann::json;

std::string describe(const json& value) {
  std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  constexpr std::size_t kMax = 60;
  if (text.size() > kMax) {
    std::size_t cut = kMax;
    while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
    text = text.substr(0, cut) + "...";
  }
  return text;
}

std::string member(const std::string& path, std::string_view key) {
  bool plain = !key.empty() && key.size() <= 40;
  for (char c : key) {
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')) {
      plain = false;
      break;
    }
  }
  if (plain) return path + "." + std::string(key);
  return path + "[" + describe(json(std::string(key))) + "]";
}

std::string element(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

Status typeError(const std::string& path, const std::string& expectation, const json& got) {
  return invalidArgument(path + ": must be " + expectation + ", got " + describe(got));
}

Status requireObject(const json& value, const std::string& path) {
  if (!value.is_object()) return typeError(path, "an object", value);
  return Status::ok();
}

Status requireArray(const json& value, const std::string& path) {
  if (!value.is_array()) return typeError(path, "an array", value);
  return Status::ok();
}

Status checkFields(const json& object, const std::string& path, std::initializer_list<std::string_view> known) {
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (std::string_view k : known) found = found || k == key;
    if (found) continue;
    std::string list;
    for (std::string_view k : known) {
      if (!list.empty()) list += ", ";
      list += k;
    }
    return invalidArgument(member(path, key) + ": unknown field (expected one of " + list + ")");
  }
  return Status::ok();
}

Status requireMember(const json& object, const std::string& path, std::string_view name) {
  if (!object.contains(name)) return invalidArgument(member(path, name) + ": missing");
  return Status::ok();
}

Status readString(const json& value, const std::string& path, std::string& out) {
  if (!value.is_string()) return typeError(path, "a string", value);
  out = value.get<std::string>();
  return Status::ok();
}

Status readBool(const json& value, const std::string& path, bool& out) {
  if (!value.is_boolean()) return typeError(path, "a boolean", value);
  out = value.get<bool>();
  return Status::ok();
}

Status readUint(const json& value, const std::string& path, std::uint64_t hi, std::uint64_t& out) {
  const std::string expectation = "an integer in [0, " + std::to_string(hi) + "]";
  if (value.is_number_unsigned()) {
    out = value.get<std::uint64_t>();
  } else if (value.is_number_integer()) {
    const auto v = value.get<std::int64_t>();
    if (v < 0) return typeError(path, expectation, value);
    out = static_cast<std::uint64_t>(v);
  } else {
    return typeError(path, expectation, value);
  }
  if (out > hi) return typeError(path, expectation, value);
  return Status::ok();
}

Status readInt(const json& value, const std::string& path, std::int64_t lo, std::int64_t hi, std::int64_t& out) {
  const std::string expectation = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (value.is_number_unsigned()) {
    const auto v = value.get<std::uint64_t>();
    if (v > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
      return typeError(path, expectation, value);
    out = static_cast<std::int64_t>(v);
  } else if (value.is_number_integer()) {
    out = value.get<std::int64_t>();
  } else {
    return typeError(path, expectation, value);
  }
  if (out < lo || out > hi) return typeError(path, expectation, value);
  return Status::ok();
}

Status readNumber(const json& value, const std::string& path, double& out) {
  if (!value.is_number()) return typeError(path, "a finite number", value);
  out = value.get<double>();
  if (!std::isfinite(out)) return typeError(path, "a finite number", value);
  return Status::ok();
}

Status readNumbers(const json& value, const std::string& path, std::size_t n, double* out) {
  if (!value.is_array() || value.size() != n) return typeError(path, std::to_string(n) + " finite numbers", value);
  for (std::size_t i = 0; i < n; ++i) PATINA_RETURN_IF_ERROR(readNumber(value[i], element(path, i), out[i]));
  return Status::ok();
}

bool isSha256(std::string_view text) {
  return text.size() == 64 && text.find_first_not_of("0123456789abcdef") == std::string_view::npos;
}

StatusOr<json> parseDocument(std::string_view text, const std::string& path) {
  json document = json::parse(text, nullptr, false);
  if (document.is_discarded()) return invalidArgument(path + ": not valid JSON");
  return document;
}

bool isObjectWith(std::string_view text, std::string_view name) {
  const json document = json::parse(text, nullptr, false);
  return document.is_object() && document.contains(name);
}

Status readJobVersion(const json& value, const std::string& path, std::int64_t& model, int& version,
                      std::string& file) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"model", "version", "file"}));
  for (const char* name : {"model", "version", "file"}) PATINA_RETURN_IF_ERROR(requireMember(value, path, name));
  PATINA_RETURN_IF_ERROR(readInt(value["model"], member(path, "model"), 1, INT64_MAX, model));
  std::int64_t number = 0;
  PATINA_RETURN_IF_ERROR(readInt(value["version"], member(path, "version"), 1, INT32_MAX, number));
  version = int(number);
  const std::string file_path = member(path, "file");
  PATINA_RETURN_IF_ERROR(readString(value["file"], file_path, file));
  const std::string prefix = "models/" + std::to_string(model) + "/";
  bool clean = file.starts_with(prefix) && file.size() > prefix.size();
  std::size_t start = 0;
  while (clean && start <= file.size()) {
    const std::size_t end = std::min(file.find('/', start), file.size());
    const std::string_view segment = std::string_view(file).substr(start, end - start);
    clean = !segment.empty() && segment != "." && segment != "..";
    start = end + 1;
  }
  if (!clean) return typeError(file_path, "a path under " + prefix + " without . or .. segments", value["file"]);
  return Status::ok();
}

json jobVersionJson(std::int64_t model, int version, const std::string& file) {
  return {{"model", model}, {"version", version}, {"file", file}};
}

}  // namespace patina::protocol::json_fields
