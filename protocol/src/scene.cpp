// Scene document parsing and validation (DESIGN.md "Scene"; format in protocol/README.md).
// Every check names the offending field by its JSON path so an upload page can point at it.
#include "patina/protocol/scene.h"

#include "json_fields.h"

#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <utility>

namespace patina::protocol {
namespace {

using json_fields::describe;
using nlohmann::json;

constexpr std::array<ColorMask, 5> kAllMasks{ColorMask::kAngle, ColorMask::kDepth, ColorMask::kBorder,
                                             ColorMask::kStencil, ColorMask::kFocus};
constexpr std::array<SceneKind, 3> kAllKinds{SceneKind::kObject, SceneKind::kSite, SceneKind::kPrint};

// "scene.effects" + "rays" -> "scene.effects.rays"; odd keys are quoted: scene["a b"].
std::string child(const std::string& path, const std::string& key) {
  bool plain = !key.empty() && key.size() <= 40;
  for (char c : key) {
    if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_')) {
      plain = false;
      break;
    }
  }
  if (plain) return path + "." + key;
  return path + "[" + describe(json(key)) + "]";
}

std::string formatNumber(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.10g", v);
  return buffer;
}

std::string quotedList(std::initializer_list<std::string_view> names) {
  std::string out;
  for (std::string_view n : names) {
    if (!out.empty()) out += ", ";
    out += "\"";
    out += n;
    out += "\"";
  }
  return out;
}

Status fieldError(const std::string& path, const std::string& expectation, const json& got) {
  return invalidArgument(path + ": must be " + expectation + ", got " + describe(got));
}

// Rejects any key of `object` that is not in `known` (reported in key order, so deterministic).
Status checkFields(const json& object, const std::string& path, std::initializer_list<std::string_view> known,
                   const char* what) {
  for (const auto& item : object.items()) {
    bool found = false;
    for (std::string_view k : known) found = found || item.key() == k;
    if (!found) {
      std::string list;
      for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      return invalidArgument(child(path, item.key()) + ": unknown " + what + " (expected one of " + list + ")");
    }
  }
  return Status::ok();
}

Status requireObject(const json& value, const std::string& path) {
  if (!value.is_object()) return fieldError(path, "an object", value);
  return Status::ok();
}

// Reads `object[name]` into `out` when present; leaves the default otherwise.
Status readInt(const json& object, const std::string& path, const char* name, int lo, int hi, int& out) {
  auto it = object.find(name);
  if (it == object.end()) return Status::ok();
  const std::string field = child(path, name);
  const std::string expectation = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (it->is_number_unsigned()) {
    auto v = it->get<std::uint64_t>();
    if (v > static_cast<std::uint64_t>(hi) || static_cast<std::int64_t>(v) < lo) {
      return fieldError(field, expectation, *it);
    }
    out = static_cast<int>(v);
    return Status::ok();
  }
  if (it->is_number_integer()) {
    auto v = it->get<std::int64_t>();
    if (v < lo || v > hi) return fieldError(field, expectation, *it);
    out = static_cast<int>(v);
    return Status::ok();
  }
  return fieldError(field, expectation, *it);
}

enum class Upper { kInclusive, kExclusive };

Status readNumber(const json& object, const std::string& path, const char* name, double lo, double hi, Upper upper,
                  double& out) {
  auto it = object.find(name);
  if (it == object.end()) return Status::ok();
  const std::string expectation =
      "a number in [" + formatNumber(lo) + ", " + formatNumber(hi) + (upper == Upper::kInclusive ? "]" : ")");
  if (!it->is_number()) return fieldError(child(path, name), expectation, *it);
  double v = it->get<double>();
  bool in_range = std::isfinite(v) && v >= lo && (upper == Upper::kInclusive ? v <= hi : v < hi);
  if (!in_range) return fieldError(child(path, name), expectation, *it);
  out = v;
  return Status::ok();
}

Status readBool(const json& object, const std::string& path, const char* name, bool& out) {
  auto it = object.find(name);
  if (it == object.end()) return Status::ok();
  if (!it->is_boolean()) return fieldError(child(path, name), "a boolean", *it);
  out = it->get<bool>();
  return Status::ok();
}

Status readChoice(const json& object, const std::string& path, const char* name,
                  std::initializer_list<std::string_view> choices, std::string& out) {
  auto it = object.find(name);
  if (it == object.end()) return Status::ok();
  const std::string expectation = "one of " + quotedList(choices);
  if (!it->is_string()) return fieldError(child(path, name), expectation, *it);
  const auto& s = it->get_ref<const std::string&>();
  for (std::string_view c : choices) {
    if (s == c) {
      out = s;
      return Status::ok();
    }
  }
  return fieldError(child(path, name), expectation, *it);
}

// --- one function per effect ---------------------------------------------------------------

// One entry of effects.color.images (scene.h ColorImageAdjustment).
Status readColorImage(const json& value, const std::string& path, ColorImageAdjustment& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"weight", "excluded", "correction"}, "field"));
  if (auto it = value.find("weight"); it != value.end()) {
    const double w = it->is_number() ? it->get<double>() : 0.0;
    if (!it->is_number() || (w != 1.0 && w != 0.5 && w != 0.25)) {
      return fieldError(child(path, "weight"), "one of 1, 0.5, 0.25", *it);
    }
    out.weight = w;
  }
  PATINA_RETURN_IF_ERROR(readBool(value, path, "excluded", out.excluded));
  auto it = value.find("correction");
  if (it == value.end() || it->is_null()) return Status::ok();
  const std::string field = child(path, "correction");
  if (!it->is_array() || it->size() != 16) {
    return fieldError(field, "null or an array of 16 numbers (a row-major 4x4 affine matrix in XYZ)", *it);
  }
  std::array<double, 16> matrix{};
  const std::string bound = formatNumber(kMaxCorrectionMagnitude);
  for (std::size_t i = 0; i < 16; ++i) {
    const json& element = (*it)[i];
    const double v = element.is_number() ? element.get<double>() : 0.0;
    if (!element.is_number() || !std::isfinite(v) || std::abs(v) > kMaxCorrectionMagnitude) {
      std::string expected = "a number in [-";
      expected.append(bound).append(", ").append(bound).append("]");
      return fieldError(field + "[" + std::to_string(i) + "]", expected, element);
    }
    matrix[i] = v;
  }
  if (matrix[12] != 0 || matrix[13] != 0 || matrix[14] != 0 || matrix[15] != 1) {
    return invalidArgument(field + ": the last row must be 0, 0, 0, 1 (an affine matrix), got " +
                           describe(json::array({matrix[12], matrix[13], matrix[14], matrix[15]})));
  }
  out.correction = matrix;
  return Status::ok();
}

Status readColorImages(const json& value, const std::string& path, std::map<std::string, ColorImageAdjustment>& out) {
  if (!value.is_object()) return fieldError(path, "an object of photo adjustments by photo name", value);
  if (value.size() > kMaxColorImages) {
    return invalidArgument(path + ": at most " + std::to_string(kMaxColorImages) + " photos, got " +
                           std::to_string(value.size()));
  }
  for (const auto& item : value.items()) {
    const std::string entry_path = child(path, item.key());
    if (!isPhotoName(item.key())) {
      return invalidArgument(entry_path +
                             ": not a photo name (1 to 100 letters, digits, '.', '-', '_', not starting with '.')");
    }
    ColorImageAdjustment adjustment;
    PATINA_RETURN_IF_ERROR(readColorImage(item.value(), entry_path, adjustment));
    if (!adjustment.isDefault()) out[item.key()] = adjustment;  // the canonical form has no no-ops
  }
  return Status::ok();
}

Status readColor(const json& value, const std::string& path, ColorEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(
      value, path,
      {"masks", "images", "source", "blend", "outlierDeltaE", "harmonize", "depthNormalization", "flagDeltaE"},
      "field"));
  PATINA_RETURN_IF_ERROR(readChoice(value, path, "blend", {"robust", "mean"}, out.blend));
  PATINA_RETURN_IF_ERROR(readNumber(value, path, "outlierDeltaE", 1, 100, Upper::kInclusive, out.outlier_delta_e));
  PATINA_RETURN_IF_ERROR(readBool(value, path, "harmonize", out.harmonize));
  PATINA_RETURN_IF_ERROR(
      readChoice(value, path, "depthNormalization", {"capped", "photo", "set"}, out.depth_normalization));
  PATINA_RETURN_IF_ERROR(readNumber(value, path, "flagDeltaE", 1, 100, Upper::kInclusive, out.flag_delta_e));
  if (auto source = value.find("source"); source != value.end() && !source->is_null()) {
    const std::string field = child(path, "source");
    if (!source->is_string()) return fieldError(field, "\"photos\" or \"scan\"", *source);
    const auto& name = source->get_ref<const std::string&>();
    if (name == "photos") {
      out.source = ColorSource::kPhotos;
    } else if (name == "scan") {
      out.source = ColorSource::kScan;
    } else {
      return fieldError(field, "\"photos\" or \"scan\"", *source);
    }
  }
  if (auto images = value.find("images"); images != value.end()) {
    PATINA_RETURN_IF_ERROR(readColorImages(*images, child(path, "images"), out.images));
  }
  auto it = value.find("masks");
  if (it == value.end()) return Status::ok();
  const std::string field = child(path, "masks");
  if (!it->is_array()) return fieldError(field, "an array of mask names", *it);
  std::array<bool, kAllMasks.size()> seen{};
  for (std::size_t i = 0; i < it->size(); ++i) {
    const json& element = (*it)[i];
    const std::string element_path = field + "[" + std::to_string(i) + "]";
    const std::string expectation = "one of \"angle\", \"depth\", \"border\", \"stencil\", \"focus\"";
    if (!element.is_string()) return fieldError(element_path, expectation, element);
    const auto& name = element.get_ref<const std::string&>();
    bool known = false;
    for (std::size_t m = 0; m < kAllMasks.size(); ++m) {
      if (name != colorMaskName(kAllMasks[m])) continue;
      known = true;
      if (seen[m]) return invalidArgument(element_path + ": duplicate mask " + describe(element));
      seen[m] = true;
    }
    if (!known) return fieldError(element_path, expectation, element);
  }
  out.masks.clear();
  for (std::size_t m = 0; m < kAllMasks.size(); ++m) {
    if (seen[m]) out.masks.push_back(kAllMasks[m]);
  }
  return Status::ok();
}

Status readAmbientOcclusion(const json& value, const std::string& path, AmbientOcclusionEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"rays", "maxDistance", "obscurance", "bounces"}, "field"));
  PATINA_RETURN_IF_ERROR(readInt(value, path, "rays", 1, 4096, out.rays));
  auto it = value.find("maxDistance");
  if (it != value.end() && !it->is_null()) {
    const double d = it->is_number() ? it->get<double>() : 0.0;
    if (!std::isfinite(d) || d <= 0) {
      return fieldError(child(path, "maxDistance"), "null or a number > 0", *it);
    }
    out.max_distance = d;
  }
  PATINA_RETURN_IF_ERROR(readBool(value, path, "obscurance", out.obscurance));
  PATINA_RETURN_IF_ERROR(readInt(value, path, "bounces", 0, 3, out.bounces));
  return Status::ok();
}

Status readShOcclusion(const json& value, const std::string& path, ShOcclusionEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"order", "rays", "bounces"}, "field"));
  PATINA_RETURN_IF_ERROR(readInt(value, path, "order", 1, 2, out.order));
  out.rays = defaultShRays(out.order);  // the order's default unless "rays" says otherwise
  PATINA_RETURN_IF_ERROR(readInt(value, path, "rays", 1, 4096, out.rays));
  PATINA_RETURN_IF_ERROR(readInt(value, path, "bounces", 0, 3, out.bounces));
  return Status::ok();
}

Status readSun(const json& value, const std::string& path, SunEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(
      value, path, {"latitude", "longitude", "date", "timeZone", "steps", "northAzimuthDeg", "startTime", "endTime"},
      "field"));
  PATINA_RETURN_IF_ERROR(readNumber(value, path, "latitude", -90, 90, Upper::kInclusive, out.latitude));
  PATINA_RETURN_IF_ERROR(readNumber(value, path, "longitude", -180, 180, Upper::kInclusive, out.longitude));
  if (auto it = value.find("date"); it != value.end()) {
    if (!it->is_string() || !parseCalendarDate(it->get_ref<const std::string&>())) {
      return fieldError(child(path, "date"), "a calendar date \"YYYY-MM-DD\"", *it);
    }
    out.date = it->get<std::string>();
  }
  if (auto it = value.find("timeZone"); it != value.end()) {
    if (!it->is_string() || !parseUtcOffsetMinutes(it->get_ref<const std::string&>())) {
      return fieldError(child(path, "timeZone"), "a UTC offset \"+HH:MM\" in [-12:00, +14:00]", *it);
    }
    out.time_zone = it->get<std::string>();
  }
  PATINA_RETURN_IF_ERROR(readInt(value, path, "steps", 1, 1024, out.steps));
  PATINA_RETURN_IF_ERROR(readNumber(value, path, "northAzimuthDeg", 0, 360, Upper::kExclusive, out.north_azimuth_deg));
  for (auto [name, member] : {std::pair{"startTime", &out.start_time}, std::pair{"endTime", &out.end_time}}) {
    auto it = value.find(name);
    if (it == value.end() || it->is_null()) continue;
    if (!it->is_string() || !parseLocalTimeMinutes(it->get_ref<const std::string&>())) {
      return fieldError(child(path, name), "a local time \"HH:MM\" in [00:00, 24:00] or null", *it);
    }
    *member = it->get<std::string>();
  }
  if (out.start_time.has_value() != out.end_time.has_value()) {
    const char* missing = out.start_time ? "endTime" : "startTime";
    return invalidArgument(child(path, missing) +
                           ": missing (startTime and endTime go together; neither = sunrise to sunset)");
  }
  if (out.start_time && *parseLocalTimeMinutes(*out.start_time) >= *parseLocalTimeMinutes(*out.end_time)) {
    return fieldError(child(path, "endTime"), "after startTime \"" + *out.start_time + "\"", json(*out.end_time));
  }
  return Status::ok();
}

Status readSky(const json& value, const std::string& path, SkyEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"probes", "probeScale", "or"}, "field"));
  if (auto it = value.find("probes"); it != value.end() && !it->is_null()) {
    PATINA_RETURN_IF_ERROR(readChoice(value, path, "probes", {"upload"}, out.probes));
  }
  if (auto it = value.find("probeScale"); it != value.end()) {
    constexpr double kMaxProbeScale = 1e6;
    if (!it->is_number() || !(it->get<double>() > 0.0) || !(it->get<double>() <= kMaxProbeScale)) {
      return fieldError(child(path, "probeScale"), "a number in (0, 1000000] (kcd/m^2 per probe unit)", *it);
    }
    out.probe_scale = it->get<double>();
  }
  if (auto it = value.find("or"); it != value.end()) {
    const std::string fallback = child(path, "or");
    PATINA_RETURN_IF_ERROR(requireObject(*it, fallback));
    PATINA_RETURN_IF_ERROR(checkFields(*it, fallback, {"model", "turbidity"}, "field"));
    PATINA_RETURN_IF_ERROR(readChoice(*it, fallback, "model", {"analytic"}, out.model));
    PATINA_RETURN_IF_ERROR(readNumber(*it, fallback, "turbidity", 1, 10, Upper::kInclusive, out.turbidity));
  }
  return Status::ok();
}

// {"model": id, "version"?: v}: the reference of a deviation map.
Status readDeviationReference(const json& value, const std::string& path, DeviationEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"model", "version"}, "field"));
  auto model = value.find("model");
  if (model == value.end()) return invalidArgument(child(path, "model") + ": missing (a model id)");
  const std::string model_path = child(path, "model");
  const std::string expectation = "a model id (an integer in [1, " + std::to_string(kMaxDeviationModelId) + "])";
  // JSON integers only (a parsed document holds unsigned ones, a built one signed ones).
  if (!model->is_number_integer()) return fieldError(model_path, expectation, *model);
  const bool in_range = model->is_number_unsigned()
                            ? model->get<std::uint64_t>() <= static_cast<std::uint64_t>(kMaxDeviationModelId)
                            : model->get<std::int64_t>() <= kMaxDeviationModelId;
  if (!in_range || model->get<std::int64_t>() < 1) return fieldError(model_path, expectation, *model);
  out.reference_model = model->get<std::int64_t>();
  if (auto it = value.find("version"); it != value.end() && !it->is_null()) {
    int version = 0;
    PATINA_RETURN_IF_ERROR(readInt(value, path, "version", 1, 1 << 30, version));
    out.reference_version = version;
  }
  return Status::ok();
}

Status readDeviation(const json& value, const std::string& path, DeviationEffect& out) {
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(checkFields(value, path, {"reference", "maxDistance", "align"}, "field"));
  auto reference = value.find("reference");
  if (reference == value.end()) {
    return invalidArgument(child(path, "reference") + ": missing (an object {\"model\": id, \"version\"?: v})");
  }
  PATINA_RETURN_IF_ERROR(readDeviationReference(*reference, child(path, "reference"), out));
  auto max_distance = value.find("maxDistance");
  if (max_distance == value.end()) {
    return invalidArgument(child(path, "maxDistance") + ": missing (a number > 0, in model units)");
  }
  const double d = max_distance->is_number() ? max_distance->get<double>() : 0.0;
  if (!max_distance->is_number() || !std::isfinite(d) || d <= 0 || d > 1e12) {
    return fieldError(child(path, "maxDistance"), "a number in (0, 1e12] (model units)", *max_distance);
  }
  out.max_distance = d;
  std::string align = deviationAlignName(out.align);
  PATINA_RETURN_IF_ERROR(readChoice(value, path, "align", {"none", "icp"}, align));
  out.align = align == "icp" ? DeviationAlign::kIcp : DeviationAlign::kNone;
  return Status::ok();
}

Status readEffects(const json& value, Scene& scene) {
  const std::string path = "scene.effects";
  PATINA_RETURN_IF_ERROR(requireObject(value, path));
  PATINA_RETURN_IF_ERROR(
      checkFields(value, path, {"color", "ambientOcclusion", "shOcclusion", "sun", "sky", "deviation"}, "effect"));
  if (auto it = value.find("color"); it != value.end()) {
    PATINA_RETURN_IF_ERROR(readColor(*it, child(path, "color"), scene.color.emplace()));
  }
  if (auto it = value.find("ambientOcclusion"); it != value.end()) {
    PATINA_RETURN_IF_ERROR(
        readAmbientOcclusion(*it, child(path, "ambientOcclusion"), scene.ambient_occlusion.emplace()));
  }
  if (auto it = value.find("shOcclusion"); it != value.end()) {
    PATINA_RETURN_IF_ERROR(readShOcclusion(*it, child(path, "shOcclusion"), scene.sh_occlusion.emplace()));
  }
  if (auto it = value.find("sun"); it != value.end()) {
    PATINA_RETURN_IF_ERROR(readSun(*it, child(path, "sun"), scene.sun.emplace()));
  }
  if (auto it = value.find("sky"); it != value.end()) {
    PATINA_RETURN_IF_ERROR(readSky(*it, child(path, "sky"), scene.sky.emplace()));
  }
  if (auto it = value.find("deviation"); it != value.end()) {
    PATINA_RETURN_IF_ERROR(readDeviation(*it, child(path, "deviation"), scene.deviation.emplace()));
  }
  return Status::ok();
}

bool isDigit(char c) { return c >= '0' && c <= '9'; }
int twoDigits(std::string_view s, std::size_t at) { return (s[at] - '0') * 10 + (s[at + 1] - '0'); }

}  // namespace

bool isPhotoName(std::string_view name) {
  if (name.empty() || name.size() > 100 || name[0] == '.') return false;
  for (char c : name) {
    const bool ok =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' || c == '-' || c == '_';
    if (!ok) return false;
  }
  return true;
}

const char* sceneKindName(SceneKind kind) {
  switch (kind) {
    case SceneKind::kObject: return "object";
    case SceneKind::kSite: return "site";
    case SceneKind::kPrint: return "print";
  }
  return "object";
}

const char* colorMaskName(ColorMask mask) {
  switch (mask) {
    case ColorMask::kAngle: return "angle";
    case ColorMask::kDepth: return "depth";
    case ColorMask::kBorder: return "border";
    case ColorMask::kStencil: return "stencil";
    case ColorMask::kFocus: return "focus";
  }
  return "angle";
}

const char* deviationAlignName(DeviationAlign align) { return align == DeviationAlign::kIcp ? "icp" : "none"; }

Scene scenePreset(SceneKind kind) {
  Scene scene;
  scene.kind = kind;
  switch (kind) {
    case SceneKind::kObject:
      scene.color.emplace();
      scene.ambient_occlusion.emplace();
      break;
    case SceneKind::kSite:
      scene.sun.emplace();
      scene.sky.emplace();
      // A site is relit by the sun (a raking directional light): order 2 (docs/benchmarks.md).
      scene.sh_occlusion.emplace(ShOcclusionEffect{.order = 2, .rays = defaultShRays(2)});
      break;
    case SceneKind::kPrint: scene.ambient_occlusion.emplace(); break;
  }
  return scene;
}

std::optional<CalendarDate> parseCalendarDate(std::string_view text) {
  if (text.size() != 10 || text[4] != '-' || text[7] != '-') return std::nullopt;
  for (std::size_t i : {0, 1, 2, 3, 5, 6, 8, 9}) {
    if (!isDigit(text[i])) return std::nullopt;
  }
  CalendarDate date{twoDigits(text, 0) * 100 + twoDigits(text, 2), twoDigits(text, 5), twoDigits(text, 8)};
  if (date.year < 1 || date.month < 1 || date.month > 12 || date.day < 1) return std::nullopt;
  static constexpr std::array<int, 12> kDays{31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  bool leap = (date.year % 4 == 0 && date.year % 100 != 0) || date.year % 400 == 0;
  int days = kDays[static_cast<std::size_t>(date.month - 1)] + (date.month == 2 && leap ? 1 : 0);
  if (date.day > days) return std::nullopt;
  return date;
}

std::optional<int> parseUtcOffsetMinutes(std::string_view text) {
  if (text.size() != 6 || (text[0] != '+' && text[0] != '-') || text[3] != ':') return std::nullopt;
  if (!isDigit(text[1]) || !isDigit(text[2]) || !isDigit(text[4]) || !isDigit(text[5])) {
    return std::nullopt;
  }
  int hours = twoDigits(text, 1);
  int minutes = twoDigits(text, 4);
  if (minutes >= 60) return std::nullopt;
  int total = (hours * 60 + minutes) * (text[0] == '-' ? -1 : 1);
  if (total < -12 * 60 || total > 14 * 60) return std::nullopt;
  return total;
}

std::optional<int> parseLocalTimeMinutes(std::string_view text) {
  if (text.size() != 5 || text[2] != ':') return std::nullopt;
  if (!isDigit(text[0]) || !isDigit(text[1]) || !isDigit(text[3]) || !isDigit(text[4])) return std::nullopt;
  int hours = twoDigits(text, 0);
  int minutes = twoDigits(text, 3);
  if (minutes >= 60) return std::nullopt;
  int total = hours * 60 + minutes;
  if (total > 24 * 60) return std::nullopt;
  return total;
}

json colorImageAdjustmentToJson(const ColorImageAdjustment& adjustment) {
  json entry = json::object();
  if (adjustment.weight != 1.0) entry["weight"] = adjustment.weight;
  if (adjustment.excluded) entry["excluded"] = true;
  if (adjustment.correction) entry["correction"] = *adjustment.correction;
  return entry;
}

const char* colorSourceName(ColorSource source) {
  switch (source) {
    case ColorSource::kPhotos: return "photos";
    case ColorSource::kScan: return "scan";
    case ColorSource::kAuto: break;
  }
  return "auto";
}

json colorImagesToJson(const std::map<std::string, ColorImageAdjustment>& images) {
  json out = json::object();
  for (const auto& [name, adjustment] : images) out[name] = colorImageAdjustmentToJson(adjustment);
  return out;
}

StatusOr<ColorImageAdjustment> colorImageAdjustmentFromJson(const json& entry, const std::string& photo) {
  ColorImageAdjustment adjustment;
  PATINA_RETURN_IF_ERROR(readColorImage(entry, child("scene.effects.color.images", photo), adjustment));
  return adjustment;
}

namespace {

// scene.up: an axis name or a non-zero vector of three finite numbers, kept as given.
Status readUp(const json& value, std::optional<std::array<double, 3>>& out) {
  static constexpr const char* kExpectation =
      R"(one of "+x", "-x", "+y", "-y", "+z", "-z" or a non-zero vector [x, y, z])";
  if (value.is_string()) {
    const auto& name = value.get_ref<const std::string&>();
    if (name.size() == 2 && (name[0] == '+' || name[0] == '-') && name[1] >= 'x' && name[1] <= 'z') {
      std::array<double, 3> axis{0, 0, 0};
      axis[static_cast<std::size_t>(name[1] - 'x')] = name[0] == '+' ? 1 : -1;
      out = axis;
      return Status::ok();
    }
    return fieldError("scene.up", kExpectation, value);
  }
  if (!value.is_array() || value.size() != 3) return fieldError("scene.up", kExpectation, value);
  std::array<double, 3> v{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!value[i].is_number() || !std::isfinite(value[i].get<double>()))
      return fieldError("scene.up", kExpectation, value);
    v[i] = value[i].get<double>();
  }
  if (v[0] == 0 && v[1] == 0 && v[2] == 0) return fieldError("scene.up", kExpectation, value);
  out = v;
  return Status::ok();
}

}  // namespace

StatusOr<Scene> sceneFromJson(const json& document) {
  const std::string path = "scene";
  PATINA_RETURN_IF_ERROR(requireObject(document, path));
  PATINA_RETURN_IF_ERROR(checkFields(document, path, {"version", "kind", "units", "effects", "up"}, "field"));

  int version = kSceneVersion;
  if (auto it = document.find("version"); it != document.end()) {
    if (!it->is_number_integer()) return fieldError("scene.version", "an integer", *it);
    if (it->is_number_unsigned() ? it->get<std::uint64_t>() != kSceneVersion
                                 : it->get<std::int64_t>() != kSceneVersion) {
      return unsupported("scene.version: version " + describe(*it) + " is not supported (this build reads version 1)");
    }
  }

  std::string kind_name = "object";
  PATINA_RETURN_IF_ERROR(readChoice(document, path, "kind", {"object", "site", "print"}, kind_name));
  SceneKind kind = SceneKind::kObject;
  for (SceneKind k : kAllKinds) {
    if (kind_name == sceneKindName(k)) kind = k;
  }

  Scene scene;
  if (auto it = document.find("effects"); it != document.end()) {
    scene.kind = kind;
    PATINA_RETURN_IF_ERROR(readEffects(*it, scene));
  } else {
    scene = scenePreset(kind);
  }
  scene.version = version;
  PATINA_RETURN_IF_ERROR(readChoice(document, path, "units", {"mm", "cm", "m", "km", "in", "ft"}, scene.units));
  if (auto it = document.find("up"); it != document.end()) PATINA_RETURN_IF_ERROR(readUp(*it, scene.up));
  return scene;
}

std::array<double, 3> defaultUpForFormat(std::string_view format) {
  if (format.starts_with("stl")) return {0, 0, 1};
  return {0, 1, 0};
}

StatusOr<Scene> parseScene(std::string_view json_text) {
  if (json_text.size() > kMaxSceneBytes) {
    return resourceExhausted("scene: document is " + std::to_string(json_text.size()) + " bytes, the limit is " +
                             std::to_string(kMaxSceneBytes));
  }
  json document;
  try {
    document = json::parse(json_text);
  } catch (const json::parse_error& e) {
    return invalidArgument("scene: not valid JSON (byte " + std::to_string(e.byte) + ")");
  } catch (const json::exception&) {
    // out_of_range.406: a number literal beyond double range (found by scene_fuzzer).
    return invalidArgument("scene: not valid JSON (a number is out of range)");
  }
  return sceneFromJson(document);
}

json sceneToJson(const Scene& scene) {
  json effects = json::object();
  if (scene.color) {
    json masks = json::array();
    for (ColorMask m : scene.color->masks) masks.push_back(colorMaskName(m));
    effects["color"] = {{"masks", masks}};
    if (scene.color->source != ColorSource::kAuto) effects["color"]["source"] = colorSourceName(scene.color->source);
    // Only what staff changed: an absent member is its default (scene.h ColorImageAdjustment).
    if (!scene.color->images.empty()) {
      effects["color"]["images"] = colorImagesToJson(scene.color->images);
    }
    // The accuracy knobs only when not at their defaults, so that existing scenes keep their bytes.
    const ColorEffect defaults;
    json& color = effects["color"];
    if (scene.color->blend != defaults.blend) color["blend"] = scene.color->blend;
    if (scene.color->outlier_delta_e != defaults.outlier_delta_e) color["outlierDeltaE"] = scene.color->outlier_delta_e;
    if (scene.color->harmonize != defaults.harmonize) color["harmonize"] = scene.color->harmonize;
    if (scene.color->depth_normalization != defaults.depth_normalization) {
      color["depthNormalization"] = scene.color->depth_normalization;
    }
    if (scene.color->flag_delta_e != defaults.flag_delta_e) color["flagDeltaE"] = scene.color->flag_delta_e;
  }
  if (const auto& ao = scene.ambient_occlusion) {
    effects["ambientOcclusion"] = {{"rays", ao->rays},
                                   {"maxDistance", ao->max_distance ? json(*ao->max_distance) : json(nullptr)},
                                   {"obscurance", ao->obscurance},
                                   {"bounces", ao->bounces}};
  }
  if (const auto& sh = scene.sh_occlusion) {
    effects["shOcclusion"] = {{"order", sh->order}, {"rays", sh->rays}, {"bounces", sh->bounces}};
  }
  if (const auto& sun = scene.sun) {
    effects["sun"] = {{"latitude", sun->latitude}, {"longitude", sun->longitude},
                      {"date", sun->date},         {"timeZone", sun->time_zone},
                      {"steps", sun->steps},       {"northAzimuthDeg", sun->north_azimuth_deg}};
    if (sun->start_time) effects["sun"]["startTime"] = *sun->start_time;
    if (sun->end_time) effects["sun"]["endTime"] = *sun->end_time;
  }
  if (const auto& sky = scene.sky) {
    effects["sky"] = {{"probes", sky->probes.empty() ? json(nullptr) : json(sky->probes)},
                      {"or", {{"model", sky->model}, {"turbidity", sky->turbidity}}}};
    if (sky->probe_scale) effects["sky"]["probeScale"] = *sky->probe_scale;
  }
  if (const auto& deviation = scene.deviation) {
    json reference = {{"model", deviation->reference_model}};
    if (deviation->reference_version) reference["version"] = *deviation->reference_version;
    effects["deviation"] = {{"reference", reference},
                            {"maxDistance", deviation->max_distance},
                            {"align", deviationAlignName(deviation->align)}};
  }
  json out = {
      {"version", scene.version}, {"kind", sceneKindName(scene.kind)}, {"units", scene.units}, {"effects", effects}};
  // absent stays absent: it means "the input format's convention", which only the bake knows
  if (scene.up) out["up"] = *scene.up;
  return out;
}

}  // namespace patina::protocol
