// A staff edit of one photo's colour adjustment: see color_edit.h.
#include "patina/protocol/color_edit.h"

#include <nlohmann/json.hpp>

namespace patina::protocol {

using nlohmann::json;

StatusOr<ColorImageEdit> ColorImageEdit::fromJson(const json& body, const std::string& photo) {
  const std::string at = "color.images." + photo;
  if (!body.is_object()) return invalidArgument(at + ": must be an object");
  if (body.empty()) return invalidArgument(at + ": give weight, excluded or correction");
  for (const auto& [key, value] : body.items()) {
    if (key != "weight" && key != "excluded" && key != "correction") {
      return invalidArgument(std::string(at).append(".").append(key).append(
          ": unknown field (expected one of weight, excluded, correction)"));
    }
  }
  ColorImageEdit edit;
  json entry = body;
  if (auto it = body.find("correction"); it != body.end()) {
    if (it->is_string() && it->get<std::string>() == "proposed") {
      edit.correction = Correction::kProposed;
      entry.erase("correction");
    } else if (it->is_null()) {
      edit.correction = Correction::kClear;
    } else if (it->is_array()) {
      edit.correction = Correction::kSet;
    } else {
      return invalidArgument(at + ".correction: must be \"proposed\", null or an array of 16 numbers");
    }
  }
  // The values as the scene reads them (one entry of effects.color.images).
  PATINA_ASSIGN_OR_RETURN(ColorImageAdjustment read, colorImageAdjustmentFromJson(entry, photo));
  if (body.contains("weight")) edit.weight = read.weight;
  if (body.contains("excluded")) edit.excluded = read.excluded;
  if (edit.correction == Correction::kSet) edit.matrix = *read.correction;
  return edit;
}

ColorImageAdjustment ColorImageEdit::applyTo(ColorImageAdjustment current,
                                             const std::array<double, 16>& proposed) const {
  if (weight) current.weight = *weight;
  if (excluded) current.excluded = *excluded;
  switch (correction) {
    case Correction::kKeep: break;
    case Correction::kClear: current.correction.reset(); break;
    case Correction::kSet: current.correction = matrix; break;
    case Correction::kProposed: current.correction = proposed; break;
  }
  return current;
}

}  // namespace patina::protocol
