// Hot spots: see hotspot.h. The messages are the ones the server has always answered with
// (tests/unit/server/server_http_test.cpp asserts them).
#include "patina/protocol/hotspot.h"

#include <cctype>
#include <cmath>

#include <nlohmann/json.hpp>

#include "patina/protocol/scene.h"

namespace patina::protocol {

using nlohmann::json;

namespace {

Status readVec3(const json& doc, const char* field, std::array<double, 3>& out) {
  const json& v = doc[field];
  if (!v.is_array() || v.size() != 3) {
    return invalidArgument(std::string("hotspot.") + field + ": must be an array of 3 numbers");
  }
  for (std::size_t i = 0; i < 3; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
      return invalidArgument(std::string("hotspot.") + field + "[" + std::to_string(i) + "]: must be a finite number");
    }
    out[i] = v[i].get<double>();
  }
  return Status::ok();
}

Status readTitle(const json& doc, std::string& out) {
  static const std::string kPath = "hotspot.title";
  constexpr std::size_t kMaxTitleChars = 200;
  auto it = doc.find("title");
  if (it == doc.end() || !it->is_string()) return invalidArgument(kPath + ": must be a string");
  std::string title = it->get<std::string>();
  std::size_t chars = 0;
  for (unsigned char c : title) chars += (c & 0xc0) != 0x80;
  if (chars == 0 || chars > kMaxTitleChars) {
    return invalidArgument(kPath + ": must have 1 to " + std::to_string(kMaxTitleChars) + " characters");
  }
  for (unsigned char c : title) {
    if (c < 0x20 || c == 0x7f) return invalidArgument(kPath + ": must not contain control characters");
  }
  out = std::move(title);
  return Status::ok();
}

Status readBody(const json& doc, std::string& out) {
  constexpr std::size_t kMaxBodyBytes = 20000;
  out.clear();
  auto it = doc.find("body");
  if (it == doc.end()) return Status::ok();
  if (!it->is_string()) return invalidArgument("hotspot.body: must be a string");
  const std::string body = it->get<std::string>();
  if (body.size() > kMaxBodyBytes) {
    return invalidArgument("hotspot.body: must have at most " + std::to_string(kMaxBodyBytes) + " bytes");
  }
  for (unsigned char c : body) {
    if ((c < 0x20 && c != '\n' && c != '\t' && c != '\r') || c == 0x7f) {
      return invalidArgument("hotspot.body: must not contain control characters");
    }
  }
  out = stripHtmlTags(body);
  return Status::ok();
}

Status readKind(const json& doc, HotspotKind& out) {
  out = HotspotKind::kText;
  auto it = doc.find("kind");
  if (it == doc.end()) return Status::ok();
  if (!it->is_string()) return invalidArgument("hotspot.kind: must be a string");
  const std::string& name = it->get_ref<const std::string&>();
  for (HotspotKind kind : {HotspotKind::kText, HotspotKind::kImage, HotspotKind::kLink, HotspotKind::kModel}) {
    if (name == hotspotKindName(kind)) {
      out = kind;
      return Status::ok();
    }
  }
  return invalidArgument("hotspot.kind: must be one of text, image, link, model");
}

Status readTarget(const json& doc, HotspotKind kind, std::string& out) {
  out.clear();
  auto it = doc.find("target");
  if (it != doc.end() && !it->is_null()) {
    if (!it->is_string()) return invalidArgument("hotspot.target: must be a string");
    out = it->get<std::string>();
  }
  switch (kind) {
    case HotspotKind::kImage:
      if (!isHttpUrl(out) && !isHotspotImagePath(out)) {
        return invalidArgument("hotspot.target: must be an http or https URL or an uploaded image "
                               "(/api/models/{id}/images/{sha256}.png|jpg|webp)");
      }
      break;
    case HotspotKind::kLink:
      if (!isHttpUrl(out)) return invalidArgument("hotspot.target: must be an http or https URL");
      break;
    case HotspotKind::kModel:
      if (!isDecimalId(out)) return invalidArgument("hotspot.target: must be a model id");
      break;
    case HotspotKind::kText:
      if (!out.empty()) return invalidArgument("hotspot.target: must be empty for kind text");
      break;
  }
  return Status::ok();
}

}  // namespace

const char* hotspotKindName(HotspotKind kind) {
  static constexpr std::array<const char*, 4> kNames = {"text", "image", "link", "model"};
  return kNames.at(static_cast<std::size_t>(kind));
}

json Hotspot::toJson() const {
  return {{"id", id},
          {"position", position},
          {"normal", normal},
          {"title", title},
          {"body", body},
          {"kind", hotspotKindName(kind)},
          {"target", target.empty() ? json(nullptr) : json(target)},
          {"ordinal", ordinal},
          {"revision", revision},
          {"updated", updated_ms}};
}

StatusOr<Hotspot> Hotspot::fromJson(const json& document, const Hotspot& base) {
  if (!document.is_object()) return invalidArgument("hotspot: must be an object");
  static constexpr std::array<std::string_view, 10> kKeys = {"position", "normal",  "title", "body",    "kind",
                                                             "target",   "ordinal", "id",    "updated", "revision"};
  for (const auto& [key, value] : document.items()) {
    bool known = false;
    for (std::string_view k : kKeys) known = known || k == key;
    if (!known) return invalidArgument(std::string("hotspot.").append(key).append(": unknown field"));
  }
  Hotspot h = base;
  if (!document.contains("position")) return invalidArgument("hotspot.position: is required");
  PATINA_RETURN_IF_ERROR(readVec3(document, "position", h.position));
  if (document.contains("normal")) {
    PATINA_RETURN_IF_ERROR(readVec3(document, "normal", h.normal));
    const double len = std::sqrt(h.normal[0] * h.normal[0] + h.normal[1] * h.normal[1] + h.normal[2] * h.normal[2]);
    if (!(len > 1e-12)) return invalidArgument("hotspot.normal: must not be zero");
    for (double& c : h.normal) c /= len;
  }
  PATINA_RETURN_IF_ERROR(readTitle(document, h.title));
  PATINA_RETURN_IF_ERROR(readBody(document, h.body));
  PATINA_RETURN_IF_ERROR(readKind(document, h.kind));
  PATINA_RETURN_IF_ERROR(readTarget(document, h.kind, h.target));
  if (document.contains("ordinal")) {
    constexpr std::int64_t kMaxOrdinal = 1000000;
    const json& o = document["ordinal"];
    if (!o.is_number_integer()) return invalidArgument("hotspot.ordinal: must be an integer");
    const bool in_range = o.is_number_unsigned()
                              ? o.get<std::uint64_t>() <= static_cast<std::uint64_t>(kMaxOrdinal)
                              : o.get<std::int64_t>() >= -kMaxOrdinal && o.get<std::int64_t>() <= kMaxOrdinal;
    if (!in_range) return invalidArgument("hotspot.ordinal: out of range");
    h.ordinal = static_cast<int>(o.get<std::int64_t>());
  }
  return h;
}

StatusOr<Hotspot> Hotspot::fromJson(const json& document) { return fromJson(document, Hotspot{}); }

std::string stripHtmlTags(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '<' && i + 1 < text.size() &&
        (std::isalpha(static_cast<unsigned char>(text[i + 1])) || text[i + 1] == '/' || text[i + 1] == '!')) {
      const std::size_t close = text.find('>', i);
      if (close != std::string::npos) {
        i = close;
        continue;
      }
    }
    out += c;
  }
  return out;
}

bool isHttpUrl(std::string_view url) {
  if (url.size() > 2048) return false;
  if (!url.starts_with("http://") && !url.starts_with("https://")) return false;
  for (unsigned char c : url) {
    if (c <= 0x20 || c == 0x7f || c == '"' || c == '<' || c == '>' || c == '\\') return false;
  }
  return url.find("://") + 3 < url.size();
}

bool isHotspotImageName(std::string_view name) {
  std::size_t dot = name.find('.');
  if (dot != 64) return false;
  for (char c : name.substr(0, 64)) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  std::string_view ext = name.substr(65);
  return ext == "png" || ext == "jpg" || ext == "webp";
}

bool isHotspotImagePath(std::string_view path) {
  constexpr std::string_view kPrefix = "/api/models/";
  if (!path.starts_with(kPrefix)) return false;
  path.remove_prefix(kPrefix.size());
  std::size_t slash = path.find('/');
  if (slash == std::string_view::npos || !isDecimalId(path.substr(0, slash))) return false;
  path.remove_prefix(slash);
  constexpr std::string_view kImages = "/images/";
  return path.starts_with(kImages) && isHotspotImageName(path.substr(kImages.size()));
}

bool isDecimalId(std::string_view text) {
  if (text.empty() || text.size() > 18) return false;
  bool nonzero = false;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
    nonzero = nonzero || c != '0';
  }
  return nonzero;
}

bool isSafeName(std::string_view name) { return isPhotoName(name); }

}  // namespace patina::protocol
