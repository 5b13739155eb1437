// The request bodies of the model routes: see model_requests.h.
#include "patina/protocol/model_requests.h"

#include <nlohmann/json.hpp>

#include "json_fields.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

namespace {

// `<path>.<key>: unknown field` for the first member of `body` not in `known`.
Status refuseUnknown(const json& body, const std::string& path, std::initializer_list<std::string_view> known) {
  for (const auto& [key, value] : body.items()) {
    bool found = false;
    for (std::string_view k : known) found = found || k == key;
    if (!found) return invalidArgument(jf::member(path, key) + ": unknown field");
  }
  return Status::ok();
}

}  // namespace

StatusOr<std::string> displayNameFromJson(const json& value, const std::string& path, std::size_t max_chars) {
  if (!value.is_string()) return invalidArgument(path + ": must be a string");
  std::string name = value.get<std::string>();
  std::size_t chars = 0;
  for (unsigned char c : name) chars += (c & 0xc0) != 0x80;
  if (chars == 0 || chars > max_chars) {
    return invalidArgument(path + ": must have 1 to " + std::to_string(max_chars) + " characters");
  }
  for (unsigned char c : name) {
    if (c < 0x20 || c == 0x7f) return invalidArgument(path + ": must not contain control characters");
  }
  return name;
}

StatusOr<ModelCreateRequest> ModelCreateRequest::fromJson(const json& body, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(body, path));
  PATINA_RETURN_IF_ERROR(refuseUnknown(body, path, {"name", "scene", "public"}));
  ModelCreateRequest request;
  PATINA_ASSIGN_OR_RETURN(request.name, displayNameFromJson(body.contains("name") ? body["name"] : json(),
                                                            jf::member(path, "name"), kModelNameMaxChars));
  const json scene = body.contains("scene") ? body["scene"] : json{{"version", 1}, {"kind", "object"}};
  PATINA_ASSIGN_OR_RETURN(request.scene, sceneFromJson(scene));
  if (body.contains("public")) {
    if (!body["public"].is_boolean()) return invalidArgument(jf::member(path, "public") + ": must be a boolean");
    request.is_public = body["public"].get<bool>();
  }
  return request;
}

StatusOr<ModelPatchRequest> ModelPatchRequest::fromJson(const json& body, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(body, path));
  PATINA_RETURN_IF_ERROR(refuseUnknown(body, path, {"name", "visibility"}));
  if (!body.contains("name") && !body.contains("visibility")) {
    return invalidArgument(path + ": needs \"name\" or \"visibility\"");
  }
  ModelPatchRequest request;
  if (body.contains("name")) {
    PATINA_ASSIGN_OR_RETURN(std::string name,
                            displayNameFromJson(body["name"], jf::member(path, "name"), kModelNameMaxChars));
    request.name = std::move(name);
  }
  if (body.contains("visibility")) {
    const json& v = body["visibility"];
    if (!v.is_string() || (v != "public" && v != "private")) {
      return invalidArgument(jf::member(path, "visibility") + ": must be \"public\" or \"private\"");
    }
    request.is_public = v == "public";
  }
  return request;
}

StatusOr<BakeRequest> BakeRequest::fromJson(const json& body, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(body, path));
  PATINA_RETURN_IF_ERROR(refuseUnknown(body, path, {"scene"}));
  BakeRequest request;
  if (body.contains("scene")) {
    PATINA_ASSIGN_OR_RETURN(Scene scene, sceneFromJson(body["scene"]));
    request.scene = std::move(scene);
  }
  return request;
}

}  // namespace patina::protocol
