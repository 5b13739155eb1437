// Hot spots: an annotation pinned to a point of a model (DESIGN.md "Inspection tools"), the body
// of POST /api/models/{id}/hotspots and PUT …/hotspots/{hid} and the items of GET …/hotspots.
//
//   {"position": [x, y, z], "normal": [x, y, z], "title": "Crack", "body": "plain text",
//    "kind": "text" | "image" | "link" | "model", "target": "https://…" | "42" | null,
//    "ordinal": 3}
//
// plus, as the server writes it, "id", "revision" and "updated" (ms since the epoch); those three
// are accepted on input (a client may send back what it read) and ignored. `position` and `title`
// are required; `normal` is normalised; HTML tags are stripped from `body`; `target` is an http(s)
// URL for link, an http(s) URL or an uploaded image's path (isHotspotImagePath, POST
// /api/models/{id}/images) for image, a model id for model, absent for text. Messages name the JSON path:
// "hotspot.position[1]: must be a finite number".
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

enum class HotspotKind { kText, kImage, kLink, kModel };

// "text", "image", "link", "model".
const char* hotspotKindName(HotspotKind kind);

struct Hotspot {
  std::array<double, 3> position{0, 0, 0};
  std::array<double, 3> normal{0, 0, 1};  // unit length
  std::string title;                      // 1 to 200 characters, no control characters
  std::string body;                       // at most 20000 bytes of plain text
  HotspotKind kind = HotspotKind::kText;
  std::string target;  // URL (image, link), model id (model), "" (text)
  int ordinal = 0;     // display order within the model, [-1000000, 1000000]
  // Assigned by the server; written by toJson, ignored by fromJson.
  std::int64_t id = 0;
  std::int64_t revision = 0;
  std::int64_t updated_ms = 0;

  // The server's form: every member, `target` null when empty, `updated` in ms.
  nlohmann::json toJson() const;
  // `normal` and `ordinal` keep the values of `base` when the document omits them (an edit keeps
  // them, a new hot spot gets (0, 0, 1) and 0); every other member is read from the document.
  static StatusOr<Hotspot> fromJson(const nlohmann::json& document, const Hotspot& base);
  static StatusOr<Hotspot> fromJson(const nlohmann::json& document);
};

// Removes HTML tags ("<b>", "</p>", "<!-- -->") from `text`, leaving the text between them.
std::string stripHtmlTags(const std::string& text);
// An absolute http:// or https:// URL of at most 2048 bytes without spaces, quotes or angle brackets.
bool isHttpUrl(std::string_view url);
// A positive decimal id of at most 18 digits ("42"; not "42x", "0", "-1").
bool isDecimalId(std::string_view text);
// The name of an uploaded hot-spot image: its SHA-256 (64 lower-case hex digits), '.', and the
// extension of its type by content ("png", "jpg", "webp").
bool isHotspotImageName(std::string_view name);
// Where the server serves an uploaded hot-spot image: "/api/models/<id>/images/<image name>".
bool isHotspotImagePath(std::string_view path);
// 1 to 100 of letters, digits, '.', '-', '_', not starting with '.'.
bool isSafeName(std::string_view name);

}  // namespace patina::protocol
