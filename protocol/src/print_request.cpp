// A technical print request: see print_request.h.
#include "patina/protocol/print_request.h"

#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>

#include "json_fields.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

namespace {

using V3 = std::array<double, 3>;

struct NamedView {
  std::string_view name;
  V3 direction, up;
};
constexpr std::array<NamedView, 6> kNamedViews = {{
    {"back", {0, 0, 1}, {0, 1, 0}},
    {"bottom", {0, 1, 0}, {0, 0, 1}},
    {"front", {0, 0, -1}, {0, 1, 0}},
    {"left", {1, 0, 0}, {0, 1, 0}},
    {"right", {-1, 0, 0}, {0, 1, 0}},
    {"top", {0, -1, 0}, {0, 0, -1}},
}};

struct StyleName {
  PrintStyle style;
  std::string_view name;
};
constexpr std::array<StyleName, 6> kStyles = {{{PrintStyle::kAo, "ao"},
                                               {PrintStyle::kColor, "color"},
                                               {PrintStyle::kColorAo, "color+ao"},
                                               {PrintStyle::kDepth, "depth"},
                                               {PrintStyle::kLambert, "lambert"},
                                               {PrintStyle::kNormal, "normal"}}};

double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double length(const V3& a) { return std::sqrt(dot(a, a)); }

std::string number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

// Three finite numbers, not all zero; returned unit length.
Status readDirection(const json& value, const std::string& path, V3& out) {
  if (!value.is_array() || value.size() != 3) return jf::typeError(path, "an array of 3 finite numbers", value);
  for (std::size_t k = 0; k < 3; ++k) PATINA_RETURN_IF_ERROR(jf::readNumber(value[k], jf::element(path, k), out[k]));
  const double n = length(out);
  if (!std::isfinite(n)) return invalidArgument(path + ": must have a finite length");
  if (!(n > 0)) return invalidArgument(path + ": must not be zero");
  for (double& c : out) c /= n;
  return Status::ok();
}

Status readPoint(const json& value, const std::string& path, V3& out) {
  if (!value.is_array() || value.size() != 3) return jf::typeError(path, "an array of 3 finite numbers", value);
  for (std::size_t k = 0; k < 3; ++k) PATINA_RETURN_IF_ERROR(jf::readNumber(value[k], jf::element(path, k), out[k]));
  return Status::ok();
}

Status readView(const json& value, const std::string& path, PrintRequest& request) {
  if (value.is_string()) {
    const auto name = value.get<std::string>();
    for (const NamedView& view : kNamedViews) {
      if (view.name == name) {
        request.view_name = name;
        request.direction = view.direction;
        request.up = view.up;
        return Status::ok();
      }
    }
  }
  if (!value.is_object()) {
    return jf::typeError(path, "one of back, bottom, front, left, right, top or {\"direction\", \"up\"}", value);
  }
  PATINA_RETURN_IF_ERROR(jf::checkFields(value, path, {"direction", "up"}));
  PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, "direction"));
  PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, "up"));
  const std::string direction_path = jf::member(path, "direction"), up_path = jf::member(path, "up");
  PATINA_RETURN_IF_ERROR(readDirection(value["direction"], direction_path, request.direction));
  V3 up{};
  PATINA_RETURN_IF_ERROR(readDirection(value["up"], up_path, up));
  // Parallel within ~0.06 degrees: the image's vertical would be undefined (or noise).
  const double along = dot(up, request.direction);
  if (std::fabs(along) > 1.0 - 1e-6) return invalidArgument(up_path + ": must not be parallel to " + direction_path);
  for (std::size_t k = 0; k < 3; ++k) up[k] -= along * request.direction[k];
  const double n = length(up);
  for (double& c : up) c /= n;
  request.up = up;
  request.view_name.reset();
  return Status::ok();
}

json vector3(const V3& v) { return json::array({v[0], v[1], v[2]}); }

}  // namespace

std::string_view printStyleName(PrintStyle style) {
  for (const StyleName& s : kStyles) {
    if (s.style == style) return s.name;
  }
  return "ao";
}

std::vector<std::string> printStyleAttributes(PrintStyle style) {
  switch (style) {
    case PrintStyle::kAo: return {"ao"};
    case PrintStyle::kColor: return {"color"};
    case PrintStyle::kColorAo: return {"color", "ao"};
    default: return {};
  }
}

std::optional<double> millimetresPerUnit(std::string_view units) {
  if (units == "mm") return 1.0;
  if (units == "cm") return 10.0;
  if (units == "m") return 1000.0;
  if (units == "km") return 1e6;
  if (units == "in") return 25.4;
  if (units == "ft") return 304.8;
  return std::nullopt;
}

StatusOr<PrintRequest> PrintRequest::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(document, path,
                                         {"version", "view", "center", "extent", "mmPerPixel", "style", "sections",
                                          "samples", "scaleBar", "cutFace", "compression"}));
  PrintRequest request;
  if (auto it = document.find("version"); it != document.end()) {
    std::int64_t version = 0;
    PATINA_RETURN_IF_ERROR(jf::readInt(*it, jf::member(path, "version"), 1, INT32_MAX, version));
    request.version = int(version);
  }
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "view"));
  PATINA_RETURN_IF_ERROR(readView(document["view"], jf::member(path, "view"), request));
  if (auto it = document.find("center"); it != document.end()) {
    V3 center{};
    PATINA_RETURN_IF_ERROR(readPoint(*it, jf::member(path, "center"), center));
    request.center = center;
  }
  if (auto it = document.find("extent"); it != document.end()) {
    const std::string at = jf::member(path, "extent");
    if (!it->is_array() || it->size() != 2) return jf::typeError(at, "an array of 2 numbers > 0", *it);
    std::array<double, 2> extent{};
    for (std::size_t k = 0; k < 2; ++k) {
      PATINA_RETURN_IF_ERROR(jf::readNumber((*it)[k], jf::element(at, k), extent[k]));
      if (!(extent[k] > 0)) return jf::typeError(jf::element(at, k), "a number > 0 (model units)", (*it)[k]);
    }
    request.extent = extent;
  }
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "mmPerPixel"));
  {
    const std::string at = jf::member(path, "mmPerPixel");
    PATINA_RETURN_IF_ERROR(jf::readNumber(document["mmPerPixel"], at, request.mm_per_pixel));
    if (!(request.mm_per_pixel > 0)) return jf::typeError(at, "a number > 0", document["mmPerPixel"]);
  }
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "style"));
  {
    const std::string at = jf::member(path, "style");
    std::string name;
    PATINA_RETURN_IF_ERROR(jf::readString(document["style"], at, name));
    bool found = false;
    for (const StyleName& s : kStyles) {
      if (s.name == name) {
        request.style = s.style;
        found = true;
      }
    }
    if (!found) {
      return jf::typeError(at, "one of ao, color, color+ao, depth, lambert, normal", document["style"]);
    }
  }
  if (auto it = document.find("sections"); it != document.end()) {
    const std::string at = jf::member(path, "sections");
    PATINA_RETURN_IF_ERROR(jf::requireArray(*it, at));
    if (it->size() > kMaxPrintSections) {
      return invalidArgument(at + ": at most " + std::to_string(kMaxPrintSections) + " planes, got " +
                             std::to_string(it->size()));
    }
    for (std::size_t i = 0; i < it->size(); ++i) {
      const std::string plane_path = jf::element(at, i);
      const json& plane = (*it)[i];
      PATINA_RETURN_IF_ERROR(jf::requireObject(plane, plane_path));
      PATINA_RETURN_IF_ERROR(jf::checkFields(plane, plane_path, {"point", "normal"}));
      PATINA_RETURN_IF_ERROR(jf::requireMember(plane, plane_path, "point"));
      PATINA_RETURN_IF_ERROR(jf::requireMember(plane, plane_path, "normal"));
      SectionPlane section;
      PATINA_RETURN_IF_ERROR(readPoint(plane["point"], jf::member(plane_path, "point"), section.point));
      PATINA_RETURN_IF_ERROR(readDirection(plane["normal"], jf::member(plane_path, "normal"), section.normal));
      request.sections.push_back(section);
    }
  }
  if (auto it = document.find("samples"); it != document.end()) {
    const std::string at = jf::member(path, "samples");
    std::int64_t samples = 0;
    PATINA_RETURN_IF_ERROR(jf::readInt(*it, at, 1, 16, samples));
    if (samples != 1 && samples != 4 && samples != 16) return jf::typeError(at, "1, 4 or 16", *it);
    request.samples = int(samples);
  }
  if (auto it = document.find("scaleBar"); it != document.end()) {
    PATINA_RETURN_IF_ERROR(jf::readBool(*it, jf::member(path, "scaleBar"), request.scale_bar));
  }
  if (auto it = document.find("cutFace"); it != document.end()) {
    const std::string at = jf::member(path, "cutFace");
    std::string name;
    PATINA_RETURN_IF_ERROR(jf::readString(*it, at, name));
    if (name == "tint") request.cut_face = CutFace::kTint;
    else if (name == "hatch") request.cut_face = CutFace::kHatch;
    else return jf::typeError(at, "one of tint, hatch", *it);
  }
  if (auto it = document.find("compression"); it != document.end()) {
    const std::string at = jf::member(path, "compression");
    std::string name;
    PATINA_RETURN_IF_ERROR(jf::readString(*it, at, name));
    if (name == "none") request.zip_level = 0;
    else if (name == "zip") request.zip_level = kDefaultPrintZipLevel;
    else if (name.size() == 5 && name.starts_with("zip:") && name[4] >= '1' && name[4] <= '9')
      request.zip_level = name[4] - '0';
    else return jf::typeError(at, "one of zip, zip:1 .. zip:9, none", *it);
  }
  return request;
}

std::string printCompressionName(int zip_level) {
  return zip_level <= 0 ? std::string("none") : "zip:" + std::to_string(zip_level);
}

StatusOr<PrintRequest> PrintRequest::parse(std::string_view text, const std::string& path) {
  PATINA_ASSIGN_OR_RETURN(const json document, jf::parseDocument(text, path));
  return fromJson(document, path);
}

json PrintRequest::toJson() const {
  json out = {{"mmPerPixel", mm_per_pixel},
              {"style", std::string(printStyleName(style))},
              {"samples", samples},
              {"scaleBar", scale_bar},
              {"cutFace", cut_face == CutFace::kHatch ? "hatch" : "tint"},
              {"compression", printCompressionName(zip_level)}};
  if (view_name) out["view"] = *view_name;
  else out["view"] = {{"direction", vector3(direction)}, {"up", vector3(up)}};
  if (version) out["version"] = *version;
  if (center) out["center"] = vector3(*center);
  if (extent) out["extent"] = json::array({(*extent)[0], (*extent)[1]});
  json planes = json::array();
  for (const SectionPlane& s : sections) planes.push_back({{"point", vector3(s.point)}, {"normal", vector3(s.normal)}});
  out["sections"] = planes;
  return out;
}

StatusOr<PrintImageSize> PrintRequest::imageSize(const std::array<double, 2>& window, double mm_per_unit,
                                                 const std::string& path) const {
  PrintImageSize size;
  size.pixel = mm_per_pixel / mm_per_unit;
  std::array<double, 2> pixels{};
  for (std::size_t k = 0; k < 2; ++k) {
    // Whole within a part in 1e9 counts as whole (0.3 / 0.1 is 2.9999999999999996).
    const double exact = window[k] / size.pixel;
    pixels[k] = std::ceil(exact * (1.0 - 1e-9));
    if (!(pixels[k] >= 1)) pixels[k] = 1;
  }
  if (pixels[0] > double(kMaxPrintSide) || pixels[1] > double(kMaxPrintSide)) {
    return invalidArgument(path + ".extent: " + number(pixels[0]) + " x " + number(pixels[1]) + " px at mmPerPixel " +
                           number(mm_per_pixel) + " is more than " + std::to_string(kMaxPrintSide) + " px a side");
  }
  size.width = std::uint64_t(pixels[0]);
  size.height = std::uint64_t(pixels[1]);
  const double samples_total = double(size.width) * double(size.height) * samples;
  if (samples_total > double(kMaxPrintSamples)) {
    return invalidArgument(path + ".samples: " + std::to_string(size.width) + " x " + std::to_string(size.height) +
                           " px x " + std::to_string(samples) + " samples = " + number(samples_total) +
                           " samples, more than " + number(double(kMaxPrintSamples)));
  }
  return size;
}

json PrintJobInputs::toJson() const {
  return {{"print", request.toJson()}, {"version", jf::jobVersionJson(model, version, file)}};
}

StatusOr<PrintJobInputs> PrintJobInputs::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(document, path, {"print", "version"}));
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "print"));
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "version"));
  PrintJobInputs inputs;
  PATINA_ASSIGN_OR_RETURN(inputs.request, PrintRequest::fromJson(document["print"], jf::member(path, "print")));
  PATINA_RETURN_IF_ERROR(
      jf::readJobVersion(document["version"], jf::member(path, "version"), inputs.model, inputs.version, inputs.file));
  return inputs;
}

StatusOr<PrintJobInputs> PrintJobInputs::parse(std::string_view text, const std::string& path) {
  PATINA_ASSIGN_OR_RETURN(const json document, jf::parseDocument(text, path));
  return fromJson(document, path);
}

bool PrintJobInputs::isPrintJob(std::string_view text) { return jf::isObjectWith(text, "print"); }

std::string PrintFiles::prefix(std::int64_t id) { return "prints/" + std::to_string(id) + "/"; }

std::vector<std::string> PrintFiles::keys() const {
  std::vector<std::string> out;
  out.reserve(3 + sections.size());
  for (const std::string* key : {&tiff, &preview, &sidecar})
    if (!key->empty()) out.push_back(*key);
  out.insert(out.end(), sections.begin(), sections.end());
  return out;
}

json PrintFiles::toJson() const {
  json out = json::object();
  if (!tiff.empty()) out["tiff"] = tiff;
  if (!preview.empty()) out["preview"] = preview;
  if (!sidecar.empty()) out["json"] = sidecar;
  if (!sections.empty()) out["sections"] = sections;
  return out;
}

StatusOr<PrintFiles> PrintFiles::fromJson(const nlohmann::json& document, std::int64_t id, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(document, path, {"tiff", "preview", "json", "sections"}));
  const std::string folder = prefix(id);
  auto readKey = [&](const nlohmann::json& value, const std::string& at, std::string& out) -> Status {
    PATINA_RETURN_IF_ERROR(jf::readString(value, at, out));
    const std::string_view name = std::string_view(out).substr(std::min(out.size(), folder.size()));
    if (!out.starts_with(folder) || name.empty() || name == "." || name == ".." ||
        name.find('/') != std::string_view::npos) {
      return jf::typeError(at, "a file name under " + folder, value);
    }
    return Status::ok();
  };
  PrintFiles files;
  if (auto it = document.find("tiff"); it != document.end())
    PATINA_RETURN_IF_ERROR(readKey(*it, jf::member(path, "tiff"), files.tiff));
  if (auto it = document.find("preview"); it != document.end())
    PATINA_RETURN_IF_ERROR(readKey(*it, jf::member(path, "preview"), files.preview));
  if (auto it = document.find("json"); it != document.end())
    PATINA_RETURN_IF_ERROR(readKey(*it, jf::member(path, "json"), files.sidecar));
  if (auto it = document.find("sections"); it != document.end()) {
    const std::string at = jf::member(path, "sections");
    PATINA_RETURN_IF_ERROR(jf::requireArray(*it, at));
    files.sections.resize(it->size());
    for (std::size_t i = 0; i < it->size(); ++i)
      PATINA_RETURN_IF_ERROR(readKey((*it)[i], at + "[" + std::to_string(i) + "]", files.sections[i]));
  }
  return files;
}

StatusOr<PrintFiles> PrintFiles::parse(std::string_view text, std::int64_t id, const std::string& path) {
  PATINA_ASSIGN_OR_RETURN(const json document, jf::parseDocument(text, path));
  return fromJson(document, id, path);
}

}  // namespace patina::protocol
