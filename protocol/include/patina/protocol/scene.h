// The scene document (DESIGN.md "Scene", a contract): what an object is and which effects it
// needs. "Simulate only the effects a scene calls for": an effect that is absent here is not
// baked, not stored, not sent and not shaded. parseScene() is safe for untrusted input.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

enum class SceneKind { kObject, kSite, kPrint };

enum class ColorMask { kAngle, kDepth, kBorder, kStencil, kFocus };

struct ColorEffect {
  std::vector<ColorMask> masks{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder};
};

struct AmbientOcclusionEffect {
  int rays = 128;                            // rays per vertex, 1..4096
  std::optional<double> max_distance;        // model units, > 0; absent = unbounded
  bool obscurance = false;                   // distance-weighted obscurance instead of AO
  int bounces = 0;                           // diffuse interreflection bounces, 0..3
};

struct ShOcclusionEffect {
  int order = 1;                             // 1 (4 coefficients) or 2 (9)
  int rays = 256;                            // 1..4096
  int bounces = 0;                           // 0..3
};

struct SunEffect {
  double latitude = 0;                       // degrees, [-90, 90]
  double longitude = 0;                      // degrees, [-180, 180]
  std::string date;                          // "YYYY-MM-DD"
  std::string time_zone = "+00:00";          // "+HH:MM" / "-HH:MM"
  int steps = 92;                            // time steps over the day, 1..1024
  double north_azimuth_deg = 0;              // [0, 360)
};

struct SkyEffect {
  std::string probes;                        // "upload" or "" (none)
  std::string model = "analytic";            // fallback model
  double turbidity = 3;                      // [1, 10]
};

struct Scene {
  int version = 1;
  SceneKind kind = SceneKind::kObject;
  std::string units = "mm";
  std::optional<ColorEffect> color;
  std::optional<AmbientOcclusionEffect> ambient_occlusion;
  std::optional<ShOcclusionEffect> sh_occlusion;
  std::optional<SunEffect> sun;
  std::optional<SkyEffect> sky;
};

// Parses and validates a scene document. A field the document omits takes the kind preset
// (object: color + ambientOcclusion; site: sun + sky + shOcclusion; print: ambientOcclusion only)
// when `effects` itself is absent; an `effects` object that is present is taken as the complete
// list. Errors name the field by JSON path, e.g.
//   "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got 0".
StatusOr<Scene> parseScene(std::string_view json_text);
StatusOr<Scene> sceneFromJson(const nlohmann::json& document);

// The canonical JSON form (every default written out), stable for hashing and diffing.
nlohmann::json sceneToJson(const Scene& scene);

// The preset for a kind, as used when a document has no `effects`.
Scene scenePreset(SceneKind kind);

const char* sceneKindName(SceneKind kind);
const char* colorMaskName(ColorMask mask);

}  // namespace patina::protocol
