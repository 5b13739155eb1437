// The request bodies of the model routes (openapi.yaml): POST /api/models creates a model,
// POST /api/models/{id}/bake re-bakes it (optionally with a new scene).
//
//   POST /api/models             {"name": "Minerva", "scene"?: {scene.h}, "public"?: true}
//   POST /api/models/{id}/bake   {"scene"?: {scene.h}}
//   PATCH /api/models/{id}       {"name"?: "Minerva", "visibility"?: "public" | "private"}
//
// Both readers are safe for untrusted input and never throw: unknown members are refused
// (`model.owner: unknown field`), the scene is read by sceneFromJson (its messages name
// `scene...`), and the other members name their path (`model.name: must be a string`,
// `model.public: must be a boolean`). The forms are the ones the server has always answered with.
#pragma once

#include <cstddef>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/scene.h"
#include "patina/protocol/status.h"

namespace patina::protocol {

// The most characters (UTF-8 code points) of a model's display name.
inline constexpr std::size_t kModelNameMaxChars = 200;

// A display name: a string of 1 to max_chars characters (code points) without control characters
// (U+0000..U+001F, U+007F). Errors: `<path>: must be a string`, `<path>: must have 1 to 200
// characters`, `<path>: must not contain control characters`.
StatusOr<std::string> displayNameFromJson(const nlohmann::json& value, const std::string& path, std::size_t max_chars);

// POST /api/models.
struct ModelCreateRequest {
  std::string name;
  Scene scene;  // absent: {"version": 1, "kind": "object"} (the object preset)
  bool is_public = true;

  // Checked in this order: unknown members, name, scene, public. `path` names the body ("model").
  static StatusOr<ModelCreateRequest> fromJson(const nlohmann::json& body, const std::string& path = "model");
};

// PATCH /api/models/{id} (DESIGN.md "Staff and admin"): a new name and/or visibility. Checked in
// this order: unknown members (`model.owner: unknown field`), at least one member (`model: needs
// "name" or "visibility"`), name (displayNameFromJson), visibility (`model.visibility: must be
// "public" or "private"`).
struct ModelPatchRequest {
  std::optional<std::string> name;
  std::optional<bool> is_public;

  static StatusOr<ModelPatchRequest> fromJson(const nlohmann::json& body, const std::string& path = "model");
};

// POST /api/models/{id}/bake (an empty body is no request document: bake as stored).
struct BakeRequest {
  std::optional<Scene> scene;  // absent: bake the stored scene

  static StatusOr<BakeRequest> fromJson(const nlohmann::json& body, const std::string& path = "bake");
};

}  // namespace patina::protocol
