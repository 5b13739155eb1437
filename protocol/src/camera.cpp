// Camera registration importers (format and conventions in camera.h and protocol/README.md).
// Every parser here reads untrusted uploads: no asserts on input, every error names the file,
// the line where there is one, and the camera.
#include "patina/protocol/camera.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

namespace patina::protocol {
namespace {

using nlohmann::json;

std::string formatNumber(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

// A short, printable rendering of untrusted text for messages.
std::string printable(std::string_view text) {
  std::string out;
  for (char c : text.substr(0, 80)) {
    auto u = static_cast<unsigned char>(c);
    out += (u >= 0x20 && u < 0x7f) ? c : '?';
  }
  if (text.size() > 80) out += "...";
  return out;
}

std::string cameraLabel(std::size_t index, std::string_view image) {
  std::string label = "camera " + std::to_string(index);
  if (!image.empty()) label += " (" + printable(image) + ")";
  return label;
}

// --- text lines and tokens -------------------------------------------------------------------

struct Line {
  std::size_t number = 0;  // 1-based
  std::string_view text;
};

std::vector<Line> splitLines(std::string_view text) {
  std::vector<Line> lines;
  std::size_t start = 0, number = 1;
  while (start <= text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    lines.push_back({number++, line});
    if (end == text.size()) break;
    start = end + 1;
  }
  return lines;
}

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool isBlankOrComment(std::string_view line) {
  std::string_view t = trim(line);
  return t.empty() || t.front() == '#';
}

std::optional<double> toDouble(std::string_view token) {
  double v = 0;
  const char* first = token.data();
  if (!token.empty() && token.front() == '+') ++first;
  auto [ptr, ec] = std::from_chars(first, token.data() + token.size(), v);
  if (ec != std::errc() || ptr != token.data() + token.size()) return std::nullopt;
  return v;  // may be nan / inf: validateCamera rejects those with the camera named
}

std::optional<long long> toInteger(std::string_view token) {
  long long v = 0;
  auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
  if (ec != std::errc() || ptr != token.data() + token.size()) return std::nullopt;
  return v;
}

std::string where(std::string_view file, std::size_t line) {
  return std::string(file) + ": line " + std::to_string(line);
}

// Parses `count` numbers from tokens[first..]; the error names `what`.
Status readNumbers(const std::vector<std::string_view>& toks, std::size_t first, std::size_t count,
                   const std::string& prefix, const char* what, double* out) {
  if (toks.size() < first + count) {
    return invalidArgument(prefix + ": expected " + std::to_string(count) + " numbers (" + what + "), got " +
                           std::to_string(toks.size() > first ? toks.size() - first : 0));
  }
  for (std::size_t i = 0; i < count; ++i) {
    auto v = toDouble(toks[first + i]);
    if (!v) {
      return invalidArgument(prefix + ": " + what + ": \"" + printable(toks[first + i]) + "\" is not a number");
    }
    out[i] = *v;
  }
  return Status::ok();
}

// `lines[i]`, when given, is the line of `source` camera i comes from: the message names it and
// the line of the first camera with that name.
Status checkDistinctNames(const CameraRig& rig, std::string_view source, const std::vector<std::size_t>& lines = {}) {
  std::map<std::string, std::size_t> first;  // image name -> camera index
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    auto [it, inserted] = first.emplace(rig.cameras[i].image, i);
    if (inserted) continue;
    std::string message(source);
    if (i < lines.size()) message.append(": line ").append(std::to_string(lines[i]));
    message.append(": ").append(cameraLabel(i, rig.cameras[i].image)).append(": image name appears twice");
    if (it->second < lines.size()) message.append(" (also line ").append(std::to_string(lines[it->second])).append(")");
    return invalidArgument(message);
  }
  return Status::ok();
}

// --- Patina JSON -----------------------------------------------------------------------------

Status jsonNumber(const json& object, const char* name, bool required, double& out, const std::string& prefix) {
  auto it = object.find(name);
  if (it == object.end()) {
    if (required) return invalidArgument(prefix + ": " + name + " is required");
    return Status::ok();
  }
  if (!it->is_number()) {
    return invalidArgument(prefix + ": " + name + " must be a number, got " +
                           printable(it->dump(-1, ' ', false, json::error_handler_t::replace)));
  }
  out = it->get<double>();
  return Status::ok();
}

Status jsonSide(const json& object, const char* name, int& out, const std::string& prefix) {
  auto it = object.find(name);
  if (it == object.end()) return invalidArgument(prefix + ": " + name + " is required");
  if (!it->is_number_integer() ||
      (it->is_number_unsigned() ? it->get<std::uint64_t>() > kMaxImageSide
                                : (it->get<std::int64_t>() < 1 || it->get<std::int64_t>() > kMaxImageSide))) {
    return invalidArgument(prefix + ": " + name + " must be an integer in [1, " + std::to_string(kMaxImageSide) +
                           "], got " + printable(it->dump(-1, ' ', false, json::error_handler_t::replace)));
  }
  out = static_cast<int>(it->get<std::int64_t>());
  return Status::ok();
}

}  // namespace

std::array<double, 3> Camera::center() const {
  const auto& r = rotation;
  const auto& t = translation;
  return {-(r[0] * t[0] + r[3] * t[1] + r[6] * t[2]), -(r[1] * t[0] + r[4] * t[1] + r[7] * t[2]),
          -(r[2] * t[0] + r[5] * t[1] + r[8] * t[2])};
}

std::optional<std::array<double, 2>> Camera::project(const std::array<double, 3>& p) const {
  const auto& r = rotation;
  double xc = r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + translation[0];
  double yc = r[3] * p[0] + r[4] * p[1] + r[5] * p[2] + translation[1];
  double zc = r[6] * p[0] + r[7] * p[1] + r[8] * p[2] + translation[2];
  if (!(zc > 0)) return std::nullopt;
  double x = xc / zc, y = yc / zc;
  double r2 = x * x + y * y;
  double d = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  std::array<double, 2> uv{fx * d * x + cx, fy * d * y + cy};
  // Finite but huge poses or intrinsics can overflow (inf - inf = NaN): such a point is in no image.
  if (!std::isfinite(uv[0]) || !std::isfinite(uv[1])) return std::nullopt;
  return uv;
}

Status validateCamera(const Camera& c, const std::string& at) {
  auto finite = [](std::initializer_list<double> values) {
    for (double v : values) {
      if (!std::isfinite(v)) return false;
    }
    return true;
  };
  if (c.width < 1 || c.height < 1 || c.width > kMaxImageSide || c.height > kMaxImageSide) {
    return invalidArgument(at + ": image size " + std::to_string(c.width) + "x" + std::to_string(c.height) +
                           " is outside 1.." + std::to_string(kMaxImageSide));
  }
  if (!finite({c.fx, c.fy, c.cx, c.cy, c.k1, c.k2, c.k3})) {
    return invalidArgument(at + ": intrinsics are not finite (NaN or infinity)");
  }
  if (!finite({c.rotation[0], c.rotation[1], c.rotation[2], c.rotation[3], c.rotation[4], c.rotation[5], c.rotation[6],
               c.rotation[7], c.rotation[8], c.translation[0], c.translation[1], c.translation[2]})) {
    return invalidArgument(at + ": pose is not finite (NaN or infinity)");
  }
  if (!(c.fx > 0) || !(c.fy > 0)) {
    return invalidArgument(at + ": focal length must be > 0, got fx " + formatNumber(c.fx) + ", fy " +
                           formatNumber(c.fy));
  }
  const auto& r = c.rotation;
  double worst = 0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      double dot = r[3 * i] * r[3 * j] + r[3 * i + 1] * r[3 * j + 1] + r[3 * i + 2] * r[3 * j + 2];
      worst = std::max(worst, std::abs(dot - (i == j ? 1.0 : 0.0)));
    }
  }
  if (!(worst <= kRotationTolerance)) {
    return invalidArgument(at + ": rotation is not orthonormal (|R R^T - I| = " + formatNumber(worst) + ")");
  }
  double det =
      r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) + r[2] * (r[3] * r[7] - r[4] * r[6]);
  if (!(std::abs(det - 1) <= kRotationTolerance)) {
    return invalidArgument(at + ": rotation is a reflection (det R = " + formatNumber(det) + ")");
  }
  return Status::ok();
}

StatusOr<CameraRig> cameraRigFromJson(const json& document, std::string_view source_view) {
  const std::string source(source_view);
  if (!document.is_object()) return invalidArgument(source + ": must be a JSON object");
  for (const auto& item : document.items()) {
    if (item.key() != "version" && item.key() != "cameras") {
      return invalidArgument(source + ": unknown field \"" + printable(item.key()) + "\" (expected version, cameras)");
    }
  }
  auto version = document.find("version");
  if (version == document.end() || !version->is_number_integer()) {
    return invalidArgument(source + ": version must be the integer 1");
  }
  if (version->is_number_unsigned() ? version->get<std::uint64_t>() != kCameraRigVersion
                                    : version->get<std::int64_t>() != kCameraRigVersion) {
    return unsupported(source + ": version " + version->dump() + " is not supported (this build reads version 1)");
  }
  auto cameras = document.find("cameras");
  if (cameras == document.end() || !cameras->is_array()) {
    return invalidArgument(source + ": cameras must be an array");
  }
  CameraRig rig;
  static const std::set<std::string> kFields{"image", "width", "height", "fx", "fy", "cx",     "cy",
                                             "k1",    "k2",    "k3",     "R",  "t",  "weight", "correction"};
  for (std::size_t i = 0; i < cameras->size(); ++i) {
    const json& c = (*cameras)[i];
    std::string image;
    if (c.is_object()) {
      auto name = c.find("image");
      if (name != c.end() && name->is_string()) image = name->get<std::string>();
    }
    const std::string prefix = source + ": " + cameraLabel(i, image);
    if (!c.is_object()) return invalidArgument(prefix + ": must be an object");
    for (const auto& item : c.items()) {
      if (!kFields.count(item.key())) {
        return invalidArgument(prefix + ": unknown field \"" + printable(item.key()) + "\"");
      }
    }
    if (image.empty()) return invalidArgument(prefix + ": image must be a non-empty string");
    Camera camera;
    camera.image = image;
    PATINA_RETURN_IF_ERROR(jsonSide(c, "width", camera.width, prefix));
    PATINA_RETURN_IF_ERROR(jsonSide(c, "height", camera.height, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "fx", true, camera.fx, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "fy", true, camera.fy, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "cx", true, camera.cx, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "cy", true, camera.cy, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "k1", false, camera.k1, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "k2", false, camera.k2, prefix));
    PATINA_RETURN_IF_ERROR(jsonNumber(c, "k3", false, camera.k3, prefix));
    auto r = c.find("R");
    bool r_ok = r != c.end() && r->is_array() && r->size() == 3;
    for (std::size_t row = 0; r_ok && row < 3; ++row) {
      const json& rr = (*r)[row];
      r_ok = rr.is_array() && rr.size() == 3;
      for (std::size_t col = 0; r_ok && col < 3; ++col) {
        r_ok = rr[col].is_number();
        if (r_ok) camera.rotation[row * 3 + col] = rr[col].get<double>();
      }
    }
    if (!r_ok) return invalidArgument(prefix + ": R must be a 3x3 array of numbers (rows)");
    auto t = c.find("t");
    bool t_ok = t != c.end() && t->is_array() && t->size() == 3;
    for (std::size_t k = 0; t_ok && k < 3; ++k) {
      t_ok = (*t)[k].is_number();
      if (t_ok) camera.translation[k] = (*t)[k].get<double>();
    }
    if (!t_ok) return invalidArgument(prefix + ": t must be an array of 3 numbers");
    if (auto w = c.find("weight"); w != c.end()) {
      const double v = w->is_number() ? w->get<double>() : -1.0;
      if (!(v >= 0 && v <= 1)) {
        return invalidArgument(prefix + ": weight must be a number in [0, 1], got " +
                               printable(w->dump(-1, ' ', false, json::error_handler_t::replace)));
      }
      camera.weight = v;
    }
    if (auto k = c.find("correction"); k != c.end()) {
      std::array<double, 16> m{};
      bool ok = k->is_array() && k->size() == 4;
      for (std::size_t row = 0; ok && row < 4; ++row) {
        const json& rr = (*k)[row];
        ok = rr.is_array() && rr.size() == 4;
        for (std::size_t col = 0; ok && col < 4; ++col) {
          ok = rr[col].is_number() && std::isfinite(rr[col].get<double>());
          if (ok) m[row * 4 + col] = rr[col].get<double>();
        }
      }
      if (!ok || m[12] != 0 || m[13] != 0 || m[14] != 0 || m[15] != 1) {
        return invalidArgument(prefix + ": correction must be a 4x4 array of numbers (rows) with last row 0 0 0 1");
      }
      camera.correction = m;
    }
    PATINA_RETURN_IF_ERROR(validateCamera(camera, prefix));
    rig.cameras.push_back(std::move(camera));
  }
  PATINA_RETURN_IF_ERROR(checkDistinctNames(rig, source));
  return rig;
}

StatusOr<CameraRig> parsePatinaCameras(std::string_view json_text, std::string_view source) {
  json document;
  try {
    document = json::parse(json_text);
  } catch (const json::parse_error& e) {
    return invalidArgument(std::string(source) + ": not valid JSON (byte " + std::to_string(e.byte) + ")");
  } catch (const json::exception&) {
    return invalidArgument(std::string(source) + ": not valid JSON (a number is out of range)");
  }
  return cameraRigFromJson(document, source);
}

json cameraRigToJson(const CameraRig& rig) {
  json cameras = json::array();
  for (const Camera& c : rig.cameras) {
    const auto& r = c.rotation;
    cameras.push_back({{"image", c.image},
                       {"width", c.width},
                       {"height", c.height},
                       {"fx", c.fx},
                       {"fy", c.fy},
                       {"cx", c.cx},
                       {"cy", c.cy},
                       {"k1", c.k1},
                       {"k2", c.k2},
                       {"k3", c.k3},
                       {"R", {{r[0], r[1], r[2]}, {r[3], r[4], r[5]}, {r[6], r[7], r[8]}}},
                       {"t", {c.translation[0], c.translation[1], c.translation[2]}},
                       {"weight", c.weight}});
    if (c.correction) {
      const auto& m = *c.correction;
      cameras.back()["correction"] = {
          {m[0], m[1], m[2], m[3]}, {m[4], m[5], m[6], m[7]}, {m[8], m[9], m[10], m[11]}, {m[12], m[13], m[14], m[15]}};
    }
  }
  return {{"version", kCameraRigVersion}, {"cameras", cameras}};
}

// --- COLMAP ----------------------------------------------------------------------------------

StatusOr<CameraRig> parseColmapCameras(std::string_view cameras_txt, std::string_view images_txt) {
  struct Intrinsics {
    int width = 0, height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0, k1 = 0, k2 = 0, k3 = 0;
  };
  std::map<long long, Intrinsics> intrinsics;
  for (const Line& line : splitLines(cameras_txt)) {
    if (isBlankOrComment(line.text)) continue;
    const std::string at = where("cameras.txt", line.number);
    auto toks = tokens(line.text);
    if (toks.size() < 4) {
      return invalidArgument(at + ": expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]");
    }
    auto id = toInteger(toks[0]);
    if (!id) return invalidArgument(at + ": camera id \"" + printable(toks[0]) + "\" is not an integer");
    const std::string label = at + ": camera " + std::to_string(*id);
    auto w = toInteger(toks[2]);
    auto h = toInteger(toks[3]);
    if (!w || !h || *w < 1 || *h < 1 || *w > kMaxImageSide || *h > kMaxImageSide) {
      return invalidArgument(label + ": image size \"" + printable(toks[2]) + " " + printable(toks[3]) +
                             "\" is not two integers in 1.." + std::to_string(kMaxImageSide));
    }
    const std::string model(toks[1]);
    // Parameter counts and layout per COLMAP's camera_models.h.
    static const std::map<std::string, std::size_t> kParams{{"SIMPLE_PINHOLE", 3}, {"PINHOLE", 4}, {"SIMPLE_RADIAL", 4},
                                                            {"RADIAL", 5},         {"OPENCV", 8},  {"FULL_OPENCV", 12}};
    auto known = kParams.find(model);
    if (known == kParams.end()) {
      return unsupported(label + ": camera model \"" + printable(model) +
                         "\" is not supported (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, "
                         "OPENCV, FULL_OPENCV)");
    }
    if (toks.size() != 4 + known->second) {
      std::string message = label;
      message.append(": model ").append(model).append(" takes ").append(std::to_string(known->second));
      message.append(" parameters, got ").append(std::to_string(toks.size() - 4));
      return invalidArgument(message);
    }
    double p[12] = {};
    PATINA_RETURN_IF_ERROR(readNumbers(toks, 4, known->second, label, "parameters", p));
    Intrinsics in;
    in.width = static_cast<int>(*w);
    in.height = static_cast<int>(*h);
    if (model == "SIMPLE_PINHOLE" || model == "SIMPLE_RADIAL" || model == "RADIAL") {
      in.fx = in.fy = p[0];
      in.cx = p[1];
      in.cy = p[2];
      if (model != "SIMPLE_PINHOLE") in.k1 = p[3];
      if (model == "RADIAL") in.k2 = p[4];
    } else {
      in.fx = p[0];
      in.fy = p[1];
      in.cx = p[2];
      in.cy = p[3];
      if (model == "OPENCV" || model == "FULL_OPENCV") {
        in.k1 = p[4];
        in.k2 = p[5];
        if (p[6] != 0 || p[7] != 0) {
          return unsupported(label + ": tangential distortion (p1, p2) is not supported");
        }
      }
      if (model == "FULL_OPENCV") {
        in.k3 = p[8];
        if (p[9] != 0 || p[10] != 0 || p[11] != 0) {
          return unsupported(label + ": rational distortion (k4, k5, k6) is not supported");
        }
      }
    }
    if (!intrinsics.emplace(*id, in).second) return invalidArgument(label + ": camera id appears twice");
  }

  CameraRig rig;
  std::vector<std::size_t> image_lines;  // the line of each camera
  bool expect_points = false;            // after an image line comes its POINTS2D line (possibly empty)
  for (const Line& line : splitLines(images_txt)) {
    std::string_view text = trim(line.text);
    if (!text.empty() && text.front() == '#') continue;
    if (expect_points) {
      expect_points = false;
      continue;
    }
    if (text.empty()) continue;
    const std::string at = where("images.txt", line.number);
    auto toks = tokens(text);
    if (toks.size() < 10) {
      return invalidArgument(at + ": expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME");
    }
    // NAME is the rest of the line after nine fields (names may contain spaces).
    std::string_view name = text;
    for (int skip = 0; skip < 9; ++skip) {
      name = trim(name);
      std::size_t end = name.find_first_of(" \t");
      name = name.substr(end == std::string_view::npos ? name.size() : end);
    }
    name = trim(name);
    const std::string label = at + ": image " + printable(toks[0]) + " (" + printable(name) + ")";
    double q[7];
    PATINA_RETURN_IF_ERROR(readNumbers(toks, 1, 7, label, "QW QX QY QZ TX TY TZ", q));
    auto camera_id = toInteger(toks[8]);
    if (!camera_id) {
      return invalidArgument(label + ": camera id \"" + printable(toks[8]) + "\" is not an integer");
    }
    auto in = intrinsics.find(*camera_id);
    if (in == intrinsics.end()) {
      return invalidArgument(label + ": camera " + std::to_string(*camera_id) + " is not in cameras.txt");
    }
    double w = q[0], x = q[1], y = q[2], z = q[3];
    double norm = std::sqrt(w * w + x * x + y * y + z * z);
    if (!std::isfinite(norm)) return invalidArgument(label + ": pose is not finite (NaN or infinity)");
    if (!(std::abs(norm - 1) <= kRotationTolerance)) {
      return invalidArgument(label + ": rotation is not orthonormal (quaternion length " + formatNumber(norm) + ")");
    }
    Camera camera;
    camera.image = std::string(name);
    camera.width = in->second.width;
    camera.height = in->second.height;
    camera.fx = in->second.fx;
    camera.fy = in->second.fy;
    camera.cx = in->second.cx;
    camera.cy = in->second.cy;
    camera.k1 = in->second.k1;
    camera.k2 = in->second.k2;
    camera.k3 = in->second.k3;
    camera.rotation = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                       2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                       2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
    camera.translation = {q[4], q[5], q[6]};
    if (camera.image.empty()) return invalidArgument(label + ": image name is empty");
    PATINA_RETURN_IF_ERROR(validateCamera(camera, label));
    rig.cameras.push_back(std::move(camera));
    image_lines.push_back(line.number);
    expect_points = true;
  }
  PATINA_RETURN_IF_ERROR(checkDistinctNames(rig, "images.txt", image_lines));
  return rig;
}

// --- Bundler ---------------------------------------------------------------------------------

StatusOr<CameraRig> parseBundlerCameras(std::string_view bundle_out, std::string_view image_list,
                                        const ImageSizeLookup& image_size) {
  std::vector<std::string> names;
  std::vector<std::size_t> name_lines;  // the line of list.txt each name is on
  for (const Line& line : splitLines(image_list)) {
    auto toks = tokens(line.text);
    if (toks.empty()) continue;
    names.emplace_back(toks[0]);
    name_lines.push_back(line.number);
  }
  std::vector<Line> lines = splitLines(bundle_out);
  std::size_t next = 0;
  // The next non-empty line's tokens, or nullopt at the end of the file.
  auto nextTokens = [&](Line& at) -> std::optional<std::vector<std::string_view>> {
    while (next < lines.size()) {
      const Line& line = lines[next++];
      if (trim(line.text).empty()) continue;
      at = line;
      return tokens(line.text);
    }
    return std::nullopt;
  };
  if (lines.empty() || trim(lines[0].text) != "# Bundle file v0.3") {
    return unsupported("bundle.out: line 1: expected \"# Bundle file v0.3\"");
  }
  next = 1;
  Line at;
  auto counts = nextTokens(at);
  if (!counts) return invalidArgument("bundle.out: file ends after line 1 (expected \"<num_cameras> <num_points>\")");
  if (counts->size() != 2) {
    return invalidArgument(where("bundle.out", at.number) + ": expected \"<num_cameras> <num_points>\", got " +
                           std::to_string(counts->size()) + " fields");
  }
  auto num_cameras = toInteger((*counts)[0]);
  if (!num_cameras || *num_cameras < 0 || *num_cameras > 1'000'000) {
    return invalidArgument(where("bundle.out", at.number) + ": camera count \"" + printable((*counts)[0]) +
                           "\" is not an integer in [0, 1000000]");
  }
  if (static_cast<std::size_t>(*num_cameras) != names.size()) {
    return invalidArgument(where("bundle.out", at.number) + ": " + std::to_string(*num_cameras) +
                           " cameras, but the image list (list.txt) has " + std::to_string(names.size()) + " images");
  }
  CameraRig rig;
  std::vector<std::size_t> camera_lines;  // list.txt's line of each camera kept
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string label = "bundle.out: " + cameraLabel(i, names[i]);
    double values[15];
    const char* what[5] = {"f k1 k2", "R row 1", "R row 2", "R row 3", "t"};
    std::size_t first_line = 0;
    for (int row = 0; row < 5; ++row) {
      auto toks = nextTokens(at);
      if (!toks) {
        return invalidArgument(label + ": file ends after line " + std::to_string(at.number) +
                               ", inside the camera (expected " + what[row] + ")");
      }
      if (row == 0) first_line = at.number;
      if (toks->size() != 3) {
        return invalidArgument(label + ": line " + std::to_string(at.number) + ": expected 3 numbers (" + what[row] +
                               "), got " + std::to_string(toks->size()) + " fields");
      }
      PATINA_RETURN_IF_ERROR(
          readNumbers(*toks, 0, 3, label + ": line " + std::to_string(at.number), what[row], values + 3 * row));
    }
    if (values[0] == 0) continue;  // Bundler's mark for a camera it did not register
    auto size = image_size ? image_size(names[i]) : std::nullopt;
    if (!size) return notFound(label + ": image size unknown (the photo is missing)");
    Camera camera;
    camera.image = names[i];
    camera.width = (*size)[0];
    camera.height = (*size)[1];
    camera.fx = camera.fy = values[0];
    camera.k1 = values[1];
    camera.k2 = values[2];
    camera.cx = camera.width / 2.0;
    camera.cy = camera.height / 2.0;
    // Bundler looks down -z with y up: flip the camera's y and z axes.
    for (int k = 0; k < 9; ++k) camera.rotation[k] = values[3 + k] * (k < 3 ? 1.0 : -1.0);
    camera.translation = {values[12], -values[13], -values[14]};
    PATINA_RETURN_IF_ERROR(
        validateCamera(camera, label + ": lines " + std::to_string(first_line) + "-" + std::to_string(at.number)));
    rig.cameras.push_back(std::move(camera));
    camera_lines.push_back(name_lines[i]);
  }
  PATINA_RETURN_IF_ERROR(checkDistinctNames(rig, "list.txt", camera_lines));
  return rig;
}

// Which tool's file a registration that is not JSON looks like, or "" (the upload is then one of
// a tool's files sent alone, and the answer says how to send them together).
std::string toolFileLookedLike(std::string_view text) {
  static const std::set<std::string, std::less<>> kColmapModels = {
      "SIMPLE_PINHOLE", "PINHOLE",     "SIMPLE_RADIAL",     "RADIAL",
      "OPENCV",         "FULL_OPENCV", "OPENCV_FISHEYE",    "SIMPLE_RADIAL_FISHEYE",
      "RADIAL_FISHEYE", "FOV",         "THIN_PRISM_FISHEYE"};
  std::size_t looked = 0;
  for (const Line& line : splitLines(text.substr(0, 64 * 1024))) {
    const std::string_view t = trim(line.text);
    if (t.starts_with("# Bundle file")) return "Bundler's bundle.out";
    if (t.starts_with("# Camera list")) return "COLMAP's cameras.txt";
    if (t.starts_with("# Image list")) return "COLMAP's images.txt";
    if (t.starts_with("# 3D point list")) return "COLMAP's points3D.txt";
    if (t.empty() || t.front() == '#') continue;
    const auto toks = tokens(t);
    if (toks.size() >= 4 && toInteger(toks[0]) && kColmapModels.count(toks[1])) return "COLMAP's cameras.txt";
    if (toks.size() >= 10 && toInteger(toks[0]) && toDouble(toks[1]) && toInteger(toks[8])) {
      return "COLMAP's images.txt";
    }
    if (++looked == 3) break;
  }
  return "";
}

StatusOr<CameraUpload> parseCameraUpload(std::string_view text, std::string_view source_view,
                                         const ImageSizeLookup& image_size) {
  const std::string source(source_view);
  json document;
  try {
    document = json::parse(text);
  } catch (const json::parse_error& e) {
    std::string message = source;
    message.append(": not valid JSON (byte ").append(std::to_string(e.byte)).append("): ");
    const std::string tool_file = toolFileLookedLike(text);
    if (!tool_file.empty()) {
      message.append("this looks like ")
          .append(tool_file)
          .append(" sent alone; send the tool's files together, as multipart/form-data parts (curl -F "
                  "f=@cameras.txt -F f=@images.txt, or -F f=@bundle.out -F f=@list.txt) or in a JSON envelope");
      return invalidArgument(message);
    }
    return invalidArgument(message.append(
        "a registration is Patina JSON, or {\"colmap\": {\"cameras.txt\", \"images.txt\"}} or "
        "{\"bundler\": {\"bundle.out\", \"list.txt\"}} with the files' text, or those files as multipart/form-data "
        "parts"));
  } catch (const json::exception&) {
    return invalidArgument(source + ": not valid JSON (a number is out of range)");
  }
  // One text file of an envelope, by its name.
  auto file = [&](const json& files, const std::string& tool, const std::string& name,
                  bool required) -> StatusOr<std::string> {
    auto it = files.find(name);
    if (it == files.end()) {
      if (!required) return std::string();
      return invalidArgument(source + ": " + tool + "." + name + " is missing");
    }
    if (!it->is_string()) return invalidArgument(source + ": " + tool + "." + name + " must be the file's text");
    return it->get<std::string>();
  };
  auto envelope = [&](const std::string& tool, const std::set<std::string>& names) -> Status {
    const json& files = document[tool];
    if (!files.is_object()) return invalidArgument(source + ": " + tool + " must be an object of file texts");
    for (const auto& item : files.items()) {
      if (!names.count(item.key())) {
        std::string message = source;
        message.append(": ")
            .append(tool)
            .append(": unknown file \"")
            .append(printable(item.key()))
            .append("\" (expected ");
        bool first = true;
        for (const std::string& n : names) {
          message.append(first ? "" : ", ").append(n);
          first = false;
        }
        return invalidArgument(message.append(")"));
      }
    }
    return Status::ok();
  };
  if (document.is_object() && document.size() == 1 && document.contains("colmap")) {
    PATINA_RETURN_IF_ERROR(envelope("colmap", {"cameras.txt", "images.txt", "points3D.txt"}));
    PATINA_ASSIGN_OR_RETURN(std::string cameras, file(document["colmap"], "colmap", "cameras.txt", true));
    PATINA_ASSIGN_OR_RETURN(std::string images, file(document["colmap"], "colmap", "images.txt", true));
    PATINA_ASSIGN_OR_RETURN(CameraRig rig, parseColmapCameras(cameras, images));
    return CameraUpload{std::move(rig), "colmap"};
  }
  if (document.is_object() && document.size() == 1 && document.contains("bundler")) {
    PATINA_RETURN_IF_ERROR(envelope("bundler", {"bundle.out", "list.txt"}));
    PATINA_ASSIGN_OR_RETURN(std::string bundle, file(document["bundler"], "bundler", "bundle.out", true));
    PATINA_ASSIGN_OR_RETURN(std::string list, file(document["bundler"], "bundler", "list.txt", true));
    PATINA_ASSIGN_OR_RETURN(CameraRig rig, parseBundlerCameras(bundle, list, image_size));
    return CameraUpload{std::move(rig), "bundler"};
  }
  PATINA_ASSIGN_OR_RETURN(CameraRig rig, cameraRigFromJson(document, source));
  return CameraUpload{std::move(rig), "patina"};
}

StatusOr<std::string> cameraUploadFromFiles(const std::vector<std::pair<std::string, std::string>>& files) {
  static const std::set<std::string> kColmap = {"cameras.txt", "images.txt", "points3D.txt"};
  static const std::set<std::string> kBundler = {"bundle.out", "list.txt"};
  std::set<std::string> names;
  std::string listed;
  for (const auto& [name, text] : files) {
    listed.append(listed.empty() ? "" : ", ").append(printable(name));
    if (!names.insert(name).second) return invalidArgument("file " + printable(name) + " is sent twice");
  }
  // `what`, then what a registration is.
  auto refuse = [](std::string what) {
    what.append(
        " (a registration is cameras.txt + images.txt (+ points3D.txt) of COLMAP, bundle.out + list.txt of Bundler, "
        "or one Patina .json)");
    return invalidArgument(what);
  };
  if (files.empty()) return refuse("no files");
  const bool json_file = files.size() == 1 && files[0].first.size() > 5 && files[0].first.ends_with(".json");
  if (json_file) return files[0].second;
  std::string tool;
  for (const std::string& name : names) {
    const char* of = kColmap.count(name) ? "colmap" : kBundler.count(name) ? "bundler" : nullptr;
    if (!of) return refuse(std::string("unknown file ").append(printable(name)).append(" among ").append(listed));
    if (!tool.empty() && tool != of) return refuse(std::string("COLMAP and Bundler files mixed: ").append(listed));
    tool = of;
  }
  const std::vector<std::string> required = tool == "colmap" ? std::vector<std::string>{"cameras.txt", "images.txt"}
                                                             : std::vector<std::string>{"bundle.out", "list.txt"};
  for (const std::string& name : required) {
    if (!names.count(name)) return refuse(std::string(name).append(" is missing (got ").append(listed).append(")"));
  }
  json envelope = json::object();
  for (const auto& [name, text] : files) {
    if (name != "points3D.txt") envelope[tool][name] = text;
  }
  try {
    return envelope.dump();
  } catch (const json::type_error&) {
    // Which file: the first whose text alone does not dump.
    for (const auto& [name, text] : files) {
      try {
        (void)json(text).dump();
      } catch (const json::type_error&) {
        return invalidArgument(printable(name) + ": not UTF-8 text");
      }
    }
    return invalidArgument("the files are not UTF-8 text");
  }
}

}  // namespace patina::protocol
