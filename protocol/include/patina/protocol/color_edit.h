// A staff edit of one photo's colour adjustment: the body of PUT
// /api/models/{id}/color/images/{name} (issue 6 item 4; thesis §3.6).
//
//   {"weight": 1 | 0.5 | 0.25, "excluded": true, "correction": "proposed" | null | [16 numbers]}
//
// At least one member. "proposed" takes the matrix the colour report proposed for the photo
// (the server resolves it, stage_report.h); null removes a correction. The values follow
// `effects.color.images` of the scene (scene.h ColorImageAdjustment) and their messages name
// that path (`scene.effects.color.images["shot_3.png"].weight: must be one of 1, 0.5, 0.25,
// got 0.3`); the form of the body is named `color.images.<photo>` (`color.images.shot_3.png:
// give weight, excluded or correction`).
#pragma once

#include <array>
#include <optional>
#include <string>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/scene.h"
#include "patina/protocol/status.h"

namespace patina::protocol {

struct ColorImageEdit {
  enum class Correction { kKeep, kClear, kSet, kProposed };

  std::optional<double> weight;
  std::optional<bool> excluded;
  Correction correction = Correction::kKeep;
  std::array<double, 16> matrix{};  // kSet: row-major, affine

  static StatusOr<ColorImageEdit> fromJson(const nlohmann::json& body, const std::string& photo);
  // `current` with the edit applied; `proposed` is the report's matrix, used for kProposed.
  ColorImageAdjustment applyTo(ColorImageAdjustment current, const std::array<double, 16>& proposed) const;
};

}  // namespace patina::protocol
