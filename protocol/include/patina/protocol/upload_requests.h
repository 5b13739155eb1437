// The documents of the upload routes that cross into the catalog (openapi.yaml):
//
//   POST /api/models/{id}/attach   {"upload": "<tus upload id>", "as"?: "mesh" | "photo" | "cameras",
//                                   "filename"?: "igea.ply" (as mesh), "name"?: "IMG_1.jpg" (as photo)}
//   tus Upload-Metadata            "filename aWdlYS5wbHk=,kind bWVzaA==" -> catalog uploads.metadata
//                                   {"filename": "igea.ply", "kind": "mesh"} (every value a string)
//
// The server decodes the header's base64 pairs (that is HTTP framing); what it stores is an
// UploadMetadata. Both readers are safe for untrusted input and name the JSON path in their
// messages (`attach.as: must be a string`, `attach.upload: must be an upload id`). The attach
// body is open: members other than these four are ignored, as they always were.
#pragma once

#include <map>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

// POST /api/models/{id}/attach.
struct AttachRequest {
  enum class As { kMesh, kPhoto, kCameras };

  std::string upload;  // the tus upload id (the catalog checks that it exists)
  As as = As::kMesh;
  std::optional<std::string> filename;  // read only as mesh
  std::optional<std::string> name;      // read only as photo

  // Errors, in this order: `<path>.upload: must be an upload id`, `<path>.as: must be a string`,
  // `<path>.as: must be one of mesh, photo, cameras`, `<path>.filename: must be a string` (as
  // mesh), `<path>.name: must be a string` (as photo). `path` names the body ("attach").
  static StatusOr<AttachRequest> fromJson(const nlohmann::json& body, const std::string& path = "attach");

  // The mesh's file name: `filename`, else the upload's own, else "mesh".
  std::string meshFileName(const std::string& upload_filename) const;
  // The photo's name: `name`, else the upload's file name; `attach.name: must be a file name of
  // letters, digits, '.', '-', '_'` unless it is a safe name (hotspot.h isSafeName).
  StatusOr<std::string> photoName(const std::string& upload_filename) const;
};

// The tus Upload-Metadata of an upload, decoded: key -> value (UTF-8 strings).
struct UploadMetadata {
  std::map<std::string, std::string> values;

  // The upload's file name: the last path segment of `filename` when it is a safe name
  // (isSafeName), else "upload".
  std::string fileName() const;

  // {"key": "value", ...}, keys sorted.
  nlohmann::json toJson() const;
  std::string toJsonText() const;
  // An object of strings with non-empty keys: `<path>.<key>: must be a string`, `<path>: must
  // be an object, got ...`, `<path>[""]: a key must not be empty`.
  static StatusOr<UploadMetadata> fromJson(const nlohmann::json& document, const std::string& path = "metadata");
};

}  // namespace patina::protocol
