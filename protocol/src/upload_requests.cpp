// The documents of the upload routes: see upload_requests.h.
#include "patina/protocol/upload_requests.h"

#include <filesystem>

#include <nlohmann/json.hpp>

#include "json_fields.h"
#include "patina/protocol/hotspot.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

namespace {

// An optional string member: absent gives nullopt; any other type (null included) is refused.
Status optionalString(const json& body, const std::string& path, const char* key, std::optional<std::string>& out) {
  if (!body.contains(key)) return Status::ok();
  if (!body[key].is_string()) return invalidArgument(jf::member(path, key) + ": must be a string");
  out = body[key].get<std::string>();
  return Status::ok();
}

}  // namespace

StatusOr<AttachRequest> AttachRequest::fromJson(const json& body, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(body, path));
  AttachRequest request;
  if (!body.contains("upload") || !body["upload"].is_string()) {
    return invalidArgument(jf::member(path, "upload") + ": must be an upload id");
  }
  request.upload = body["upload"].get<std::string>();
  std::optional<std::string> as;
  PATINA_RETURN_IF_ERROR(optionalString(body, path, "as", as));
  if (!as || *as == "mesh") {
    request.as = As::kMesh;
    PATINA_RETURN_IF_ERROR(optionalString(body, path, "filename", request.filename));
  } else if (*as == "photo") {
    request.as = As::kPhoto;
    PATINA_RETURN_IF_ERROR(optionalString(body, path, "name", request.name));
  } else if (*as == "cameras") {
    request.as = As::kCameras;
  } else {
    return invalidArgument(jf::member(path, "as") + ": must be one of mesh, photo, cameras");
  }
  return request;
}

std::string AttachRequest::meshFileName(const std::string& upload_filename) const {
  if (filename) return *filename;
  return upload_filename.empty() ? std::string("mesh") : upload_filename;
}

StatusOr<std::string> AttachRequest::photoName(const std::string& upload_filename) const {
  std::string photo = name.value_or(upload_filename);
  if (!isSafeName(photo)) {
    return invalidArgument("attach.name: must be a file name of letters, digits, '.', '-', '_'");
  }
  return photo;
}

std::string UploadMetadata::fileName() const {
  const auto it = values.find("filename");
  if (it == values.end()) return "upload";
  std::string file = std::filesystem::path(it->second).filename().string();
  return isSafeName(file) ? file : std::string("upload");
}

json UploadMetadata::toJson() const {
  json out = json::object();
  for (const auto& [key, value] : values) out[key] = value;
  return out;
}

std::string UploadMetadata::toJsonText() const { return toJson().dump(); }

StatusOr<UploadMetadata> UploadMetadata::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  UploadMetadata metadata;
  for (const auto& [key, value] : document.items()) {
    if (key.empty()) return invalidArgument(path + "[\"\"]: a key must not be empty");
    std::string text;
    PATINA_RETURN_IF_ERROR(jf::readString(value, jf::member(path, key), text));
    metadata.values[key] = std::move(text);
  }
  return metadata;
}

}  // namespace patina::protocol
