// Layouts: see layout.h. The messages of the members the server has always accepted are the
// ones it has always answered with (tests/unit/server/server_http_test.cpp asserts them).
#include "patina/protocol/layout.h"

#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "patina/protocol/hotspot.h"

namespace patina::protocol {

using nlohmann::json;

namespace {

constexpr std::size_t kMaxItems = 64;
constexpr std::size_t kMaxTitleBytes = 200;
constexpr std::size_t kMaxTextBytes = 20000;
constexpr std::size_t kMaxCreditBytes = 2000;

// `object` is an object whose keys are all in `known`: "<path>.<key>: unknown field".
template <std::size_t N>
Status checkObject(const json& object, const std::string& path, const std::array<std::string_view, N>& known) {
  if (!object.is_object()) return invalidArgument(path + ": must be an object");
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (std::string_view k : known) found = found || k == key;
    if (!found) return invalidArgument(std::string(path).append(".").append(key).append(": unknown field"));
  }
  return Status::ok();
}

Status readText(const json& object, const char* key, const std::string& path, std::size_t max_bytes,
                std::optional<std::string>& out) {
  auto it = object.find(key);
  if (it == object.end()) return Status::ok();
  if (!it->is_string() || it->get_ref<const std::string&>().size() > max_bytes) {
    return invalidArgument(path + "." + key + ": must be a string of at most " + std::to_string(max_bytes) + " bytes");
  }
  out = it->get<std::string>();
  return Status::ok();
}

Status readFlags(const json& object, const std::string& path,
                 std::initializer_list<std::pair<const char*, std::optional<bool>*>> flags) {
  if (!object.is_object()) return invalidArgument(path + ": must be an object");
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (const auto& [name, out] : flags) {
      if (key != name) continue;
      found = true;
      if (!value.is_boolean())
        return invalidArgument(std::string(path).append(".").append(key).append(": must be a boolean"));
      *out = value.get<bool>();
    }
    if (!found) return invalidArgument(std::string(path).append(".").append(key).append(": unknown field"));
  }
  return Status::ok();
}

void writeFlags(json& out, std::initializer_list<std::pair<const char*, const std::optional<bool>*>> flags) {
  for (const auto& [name, value] : flags) {
    if (value->has_value()) out[name] = **value;
  }
}

template <std::size_t N>
Status readFinite(const json& object, const char* key, const std::string& path, std::array<double, N>& out) {
  const std::string at = path + "." + key;
  auto it = object.find(key);
  if (it == object.end()) return invalidArgument(at + ": is required");
  if (!it->is_array() || it->size() != N) {
    return invalidArgument(at + ": must be an array of " + std::to_string(N) + " numbers");
  }
  for (std::size_t i = 0; i < N; ++i) {
    const json& v = (*it)[i];
    if (!v.is_number() || !std::isfinite(v.get<double>())) {
      return invalidArgument(at + "[" + std::to_string(i) + "]: must be a finite number");
    }
    out[i] = v.get<double>();
  }
  return Status::ok();
}

// 0 -> "0", 0.05 -> "0.05".
std::string bound(double v) {
  if (v == std::floor(v)) return std::to_string(static_cast<std::int64_t>(v));
  return json(v).dump();
}

Status readRange(const json& value, const std::string& path, double lo, double hi, double& out) {
  if (!value.is_number() || !(value.get<double>() >= lo && value.get<double>() <= hi)) {
    return invalidArgument(path + ": must be a number in [" + bound(lo) + ", " + bound(hi) + "]");
  }
  out = value.get<double>();
  return Status::ok();
}

// An optional member `key` of `object`, a number in [lo, hi].
Status readOptionalRange(const json& object, const char* key, const std::string& path, double lo, double hi,
                         std::optional<double>& out) {
  auto it = object.find(key);
  if (it == object.end()) return Status::ok();
  double v = 0;
  PATINA_RETURN_IF_ERROR(readRange(*it, path + "." + key, lo, hi, v));
  out = v;
  return Status::ok();
}

template <std::size_t N>
double norm(const std::array<double, N>& v) {
  double sum = 0;
  for (double c : v) sum += c * c;
  return std::sqrt(sum);
}

std::optional<std::int64_t> readModelId(const json& value) {
  if (!value.is_number_integer()) return std::nullopt;
  if (value.is_number_unsigned()) {
    if (value.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)) return std::nullopt;
    return static_cast<std::int64_t>(value.get<std::uint64_t>());
  }
  if (value.get<std::int64_t>() <= 0) return std::nullopt;
  return value.get<std::int64_t>();
}

StatusOr<LayoutCamera> readCamera(const json& value) {
  const std::string path = "layout.camera";
  PATINA_RETURN_IF_ERROR(checkObject<4>(value, path, {"target", "distance", "orientation", "fov"}));
  LayoutCamera camera;
  PATINA_RETURN_IF_ERROR(readFinite(value, "target", path, camera.target));
  if (!value.contains("distance")) return invalidArgument(path + ".distance: is required");
  const json& distance = value["distance"];
  if (!distance.is_number() || !std::isfinite(distance.get<double>()) || !(distance.get<double>() > 0)) {
    return invalidArgument(path + ".distance: must be a positive number");
  }
  camera.distance = distance.get<double>();
  PATINA_RETURN_IF_ERROR(readFinite(value, "orientation", path, camera.orientation));
  const double length = norm(camera.orientation);
  if (std::abs(length - 1) > 1e-6) return invalidArgument(path + ".orientation: must be a unit quaternion");
  for (double& c : camera.orientation) c /= length;
  PATINA_RETURN_IF_ERROR(readOptionalRange(value, "fov", path, 1, 179, camera.fov_degrees));
  return camera;
}

StatusOr<LayoutLight> readLight(const json& value) {
  const std::string path = "layout.light";
  PATINA_RETURN_IF_ERROR(checkObject<2>(value, path, {"direction", "exposure"}));
  LayoutLight light;
  PATINA_RETURN_IF_ERROR(readFinite(value, "direction", path, light.direction));
  const double length = norm(light.direction);
  if (!(length > 1e-12)) return invalidArgument(path + ".direction: must not be zero");
  for (double& c : light.direction) c /= length;
  PATINA_RETURN_IF_ERROR(readOptionalRange(value, "exposure", path, 0.05, 20, light.exposure));
  return light;
}

StatusOr<CompareSide> readSide(const json& value, const std::string& path) {
  PATINA_RETURN_IF_ERROR(checkObject<2>(value, path, {"model", "version"}));
  CompareSide side;
  auto model = value.contains("model") ? readModelId(value["model"]) : std::nullopt;
  if (!model) return invalidArgument(path + ".model: must be a model id");
  side.model = *model;
  if (value.contains("version")) {
    auto version = readModelId(value["version"]);
    if (!version || *version > INT32_MAX) return invalidArgument(path + ".version: must be a version number");
    side.version = *version;
  }
  return side;
}

StatusOr<LayoutCompare> readCompare(const json& value) {
  const std::string path = "layout.compare";
  PATINA_RETURN_IF_ERROR(checkObject<4>(value, path, {"left", "right", "mode", "link"}));
  LayoutCompare compare;
  if (!value.contains("left")) return invalidArgument(path + ".left: is required");
  if (!value.contains("right")) return invalidArgument(path + ".right: is required");
  PATINA_ASSIGN_OR_RETURN(compare.left, readSide(value["left"], path + ".left"));
  PATINA_ASSIGN_OR_RETURN(compare.right, readSide(value["right"], path + ".right"));
  if (value.contains("mode")) {
    const json& mode = value["mode"];
    if (mode == compareModeName(CompareMode::kSideBySide)) {
      compare.mode = CompareMode::kSideBySide;
    } else if (mode == compareModeName(CompareMode::kSwipe)) {
      compare.mode = CompareMode::kSwipe;
    } else {
      return invalidArgument(path + ".mode: must be one of sideBySide, swipe");
    }
  }
  if (value.contains("link")) {
    CompareLinks link;
    PATINA_RETURN_IF_ERROR(readFlags(value["link"], path + ".link",
                                     {{"camera", &link.camera},
                                      {"light", &link.light},
                                      {"section", &link.section},
                                      {"time", &link.time},
                                      {"display", &link.display}}));
    compare.link = link;
  }
  return compare;
}

StatusOr<LayoutKiosk> readKiosk(const json& value) {
  const std::string path = "layout.kiosk";
  PATINA_RETURN_IF_ERROR(checkObject<2>(value, path, {"enabled", "idleResetSeconds"}));
  LayoutKiosk kiosk;
  if (!value.contains("enabled") || !value["enabled"].is_boolean()) {
    return invalidArgument(path + ".enabled: must be a boolean");
  }
  kiosk.enabled = value["enabled"].get<bool>();
  if (value.contains("idleResetSeconds")) {
    const json& s = value["idleResetSeconds"];
    if (!s.is_number_integer() || s.get<std::int64_t>() < 5 || s.get<std::int64_t>() > 86400 ||
        (s.is_number_unsigned() && s.get<std::uint64_t>() > 86400)) {
      return invalidArgument(path + ".idleResetSeconds: must be an integer in [5, 86400]");
    }
    kiosk.idle_reset_seconds = static_cast<int>(s.get<std::int64_t>());
  }
  return kiosk;
}

bool isHexColour(const std::string& text) {
  if (text.size() != 7 || text[0] != '#') return false;
  return text.find_first_not_of("0123456789abcdefABCDEF", 1) == std::string::npos;
}

StatusOr<LayoutPanel> readPanel(const json& p, const std::string& at, std::set<std::string>& ids) {
  PATINA_RETURN_IF_ERROR(checkObject<10>(p, at, {"id", "kind", "title", "model", "x", "y", "w", "h", "text", "src"}));
  LayoutPanel panel;
  if (!p.contains("id") || !p["id"].is_string() || !isSafeName(p["id"].get<std::string>())) {
    return invalidArgument(at + ".id: must be a name of letters, digits, '.', '-', '_'");
  }
  panel.id = p["id"].get<std::string>();
  if (!ids.insert(panel.id).second) return invalidArgument(at + ".id: is not unique");
  bool kind_ok = false;
  if (p.contains("kind") && p["kind"].is_string()) {
    for (PanelKind kind :
         {PanelKind::kViewer, PanelKind::kText, PanelKind::kImage, PanelKind::kHotspots, PanelKind::kModels}) {
      if (p["kind"] == panelKindName(kind)) {
        panel.kind = kind;
        kind_ok = true;
      }
    }
  }
  if (!kind_ok) return invalidArgument(at + ".kind: must be one of hotspots, image, models, text, viewer");
  for (auto [key, out] : {std::pair{"x", &panel.x}, {"y", &panel.y}, {"w", &panel.w}, {"h", &panel.h}}) {
    PATINA_RETURN_IF_ERROR(readOptionalRange(p, key, at, 0, 1, *out));
  }
  if (p.contains("model")) {
    auto model = readModelId(p["model"]);
    if (!model) return invalidArgument(at + ".model: must be a model id");
    panel.model = *model;
  }
  PATINA_RETURN_IF_ERROR(readText(p, "title", at, kMaxTextBytes, panel.title));
  PATINA_RETURN_IF_ERROR(readText(p, "text", at, kMaxTextBytes, panel.text));
  if (p.contains("src")) {
    if (!p["src"].is_string() || !isHttpUrl(p["src"].get<std::string>())) {
      return invalidArgument(at + ".src: must be an http or https URL");
    }
    panel.src = p["src"].get<std::string>();
  }
  return panel;
}

StatusOr<LayoutButton> readButton(const json& b, const std::string& at, const std::set<std::string>& ids) {
  PATINA_RETURN_IF_ERROR(checkObject<4>(b, at, {"label", "action", "target", "panel"}));
  LayoutButton button;
  if (!b.contains("label") || !b["label"].is_string() || b["label"].get<std::string>().empty() ||
      b["label"].get<std::string>().size() > kMaxTitleBytes) {
    return invalidArgument(at + ".label: must be a string of 1 to 200 bytes");
  }
  button.label = b["label"].get<std::string>();
  bool action_ok = false;
  if (b.contains("action") && b["action"].is_string()) {
    for (ButtonAction action : {ButtonAction::kResetView, ButtonAction::kToggleHotspots, ButtonAction::kToggleLight,
                                ButtonAction::kToggleAttribute, ButtonAction::kLink}) {
      if (b["action"] == buttonActionName(action)) {
        button.action = action;
        action_ok = true;
      }
    }
  }
  if (!action_ok) {
    return invalidArgument(at +
                           ".action: must be one of link, resetView, toggleAttribute, toggleHotspots, toggleLight");
  }
  if (button.action == ButtonAction::kLink &&
      (!b.contains("target") || !b["target"].is_string() || !isHttpUrl(b["target"].get<std::string>()))) {
    return invalidArgument(at + ".target: must be an http or https URL");
  }
  if (b.contains("target")) {
    if (!b["target"].is_string()) return invalidArgument(at + ".target: must be a string");
    button.target = b["target"].get<std::string>();
  }
  if (b.contains("panel")) {
    if (!b["panel"].is_string() || !ids.count(b["panel"].get<std::string>())) {
      return invalidArgument(at + ".panel: names a panel that does not exist");
    }
    button.panel = b["panel"].get<std::string>();
  }
  return button;
}

// layout.<key>: an optional array of at most kMaxItems items, each read by `read(item, path)`.
template <typename T, typename Read>
Status readList(const json& doc, const char* key, const char* noun, std::optional<std::vector<T>>& out, Read read) {
  auto it = doc.find(key);
  if (it == doc.end()) return Status::ok();
  const std::string path = std::string("layout.") + key;
  if (!it->is_array() || it->size() > kMaxItems) {
    return invalidArgument(path + ": must be an array of at most " + std::to_string(kMaxItems) + " " + noun);
  }
  out.emplace();
  for (std::size_t i = 0; i < it->size(); ++i) {
    PATINA_ASSIGN_OR_RETURN(T item, read((*it)[i], path + "[" + std::to_string(i) + "]"));
    out->push_back(std::move(item));
  }
  return Status::ok();
}

json panelJson(const LayoutPanel& p) {
  json j = {{"id", p.id}, {"kind", panelKindName(p.kind)}};
  if (p.title) j["title"] = *p.title;
  if (p.model) j["model"] = *p.model;
  for (auto [key, value] : {std::pair{"x", &p.x}, {"y", &p.y}, {"w", &p.w}, {"h", &p.h}}) {
    if (*value) j[key] = **value;
  }
  if (p.text) j["text"] = *p.text;
  if (p.src) j["src"] = *p.src;
  return j;
}

json buttonJson(const LayoutButton& b) {
  json j = {{"label", b.label}, {"action", buttonActionName(b.action)}};
  if (b.target) j["target"] = *b.target;
  if (b.panel) j["panel"] = *b.panel;
  return j;
}

template <typename T>
json listJson(const std::vector<T>& items, json (*write)(const T&)) {
  json list = json::array();
  for (const T& item : items) list.push_back(write(item));
  return list;
}

}  // namespace

const char* compareModeName(CompareMode mode) { return mode == CompareMode::kSwipe ? "swipe" : "sideBySide"; }

const char* panelKindName(PanelKind kind) {
  static constexpr std::array<const char*, 5> kNames = {"viewer", "text", "image", "hotspots", "models"};
  return kNames.at(static_cast<std::size_t>(kind));
}

const char* buttonActionName(ButtonAction action) {
  static constexpr std::array<const char*, 5> kNames = {"resetView", "toggleHotspots", "toggleLight", "toggleAttribute",
                                                        "link"};
  return kNames.at(static_cast<std::size_t>(action));
}

StatusOr<Layout> Layout::fromJson(const json& doc) {
  PATINA_RETURN_IF_ERROR(checkObject<12>(doc, "layout",
                                         {"version", "title", "credit", "background", "controls", "camera", "light",
                                          "compare", "kiosk", "panels", "sync", "buttons"}));
  Layout layout;
  if (doc.contains("version") && (!doc["version"].is_number_integer() || doc["version"] != kLayoutVersion)) {
    return invalidArgument("layout.version: must be 1");
  }
  PATINA_RETURN_IF_ERROR(readText(doc, "title", "layout", kMaxTitleBytes, layout.title));
  std::set<std::string> ids;
  PATINA_RETURN_IF_ERROR(readList(doc, "panels", "panels", layout.panels,
                                  [&](const json& p, const std::string& at) { return readPanel(p, at, ids); }));
  if (doc.contains("sync")) {
    const json& sync = doc["sync"];
    if (!sync.is_array()) return invalidArgument("layout.sync: must be an array of panel id groups");
    layout.sync.emplace();
    for (std::size_t i = 0; i < sync.size(); ++i) {
      const std::string at = "layout.sync[" + std::to_string(i) + "]";
      if (!sync[i].is_array()) return invalidArgument(at + ": must be an array of panel ids");
      std::vector<std::string>& group = layout.sync->emplace_back();
      for (const json& id : sync[i]) {
        if (!id.is_string() || !ids.count(id.get<std::string>())) {
          return invalidArgument(at + ": names a panel that does not exist");
        }
        group.push_back(id.get<std::string>());
      }
    }
  }
  PATINA_RETURN_IF_ERROR(readList(doc, "buttons", "buttons", layout.buttons,
                                  [&](const json& b, const std::string& at) { return readButton(b, at, ids); }));
  PATINA_RETURN_IF_ERROR(readText(doc, "credit", "layout", kMaxCreditBytes, layout.credit));
  if (doc.contains("background")) {
    if (!doc["background"].is_string() || !isHexColour(doc["background"].get<std::string>())) {
      return invalidArgument("layout.background: must be a colour \"#rrggbb\"");
    }
    layout.background = doc["background"].get<std::string>();
  }
  if (doc.contains("controls")) {
    LayoutControls c;
    PATINA_RETURN_IF_ERROR(readFlags(doc["controls"], "layout.controls",
                                     {{"miniView", &c.mini_view},
                                      {"light", &c.light},
                                      {"stats", &c.stats},
                                      {"displayMenu", &c.display_menu},
                                      {"timeSlider", &c.time_slider},
                                      {"tools", &c.tools},
                                      {"hotspotList", &c.hotspot_list}}));
    layout.controls = c;
  }
  if (doc.contains("camera")) {
    PATINA_ASSIGN_OR_RETURN(layout.camera, readCamera(doc["camera"]));
  }
  if (doc.contains("light")) {
    PATINA_ASSIGN_OR_RETURN(layout.light, readLight(doc["light"]));
  }
  if (doc.contains("compare")) {
    PATINA_ASSIGN_OR_RETURN(layout.compare, readCompare(doc["compare"]));
  }
  if (doc.contains("kiosk")) {
    PATINA_ASSIGN_OR_RETURN(layout.kiosk, readKiosk(doc["kiosk"]));
  }
  return layout;
}

json Layout::toJson() const {
  json out = {{"version", version}};
  if (title) out["title"] = *title;
  if (credit) out["credit"] = *credit;
  if (background) out["background"] = *background;
  if (controls) {
    json c = json::object();
    writeFlags(c, {{"miniView", &controls->mini_view},
                   {"light", &controls->light},
                   {"stats", &controls->stats},
                   {"displayMenu", &controls->display_menu},
                   {"timeSlider", &controls->time_slider},
                   {"tools", &controls->tools},
                   {"hotspotList", &controls->hotspot_list}});
    out["controls"] = c;
  }
  if (camera) {
    out["camera"] = {{"target", camera->target}, {"distance", camera->distance}, {"orientation", camera->orientation}};
    if (camera->fov_degrees) out["camera"]["fov"] = *camera->fov_degrees;
  }
  if (light) {
    out["light"] = {{"direction", light->direction}};
    if (light->exposure) out["light"]["exposure"] = *light->exposure;
  }
  if (compare) {
    auto side = [](const CompareSide& s) {
      json j = {{"model", s.model}};
      if (s.version) j["version"] = *s.version;
      return j;
    };
    json c = {{"left", side(compare->left)}, {"right", side(compare->right)}};
    if (compare->mode) c["mode"] = compareModeName(*compare->mode);
    if (compare->link) {
      json link = json::object();
      writeFlags(link, {{"camera", &compare->link->camera},
                        {"light", &compare->link->light},
                        {"section", &compare->link->section},
                        {"time", &compare->link->time},
                        {"display", &compare->link->display}});
      c["link"] = link;
    }
    out["compare"] = c;
  }
  if (kiosk) {
    out["kiosk"] = {{"enabled", kiosk->enabled}};
    if (kiosk->idle_reset_seconds) out["kiosk"]["idleResetSeconds"] = *kiosk->idle_reset_seconds;
  }
  if (panels) out["panels"] = listJson(*panels, panelJson);
  if (sync) out["sync"] = *sync;
  if (buttons) out["buttons"] = listJson(*buttons, buttonJson);
  return out;
}

std::string Layout::toJsonText() const { return toJson().dump(); }

}  // namespace patina::protocol
