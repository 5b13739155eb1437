// Job inputs: see job_inputs.h.
#include "patina/protocol/job_inputs.h"

#include <algorithm>

#include <nlohmann/json.hpp>

#include "json_fields.h"
#include "patina/protocol/hotspot.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

namespace {

Status readSha(const json& value, const std::string& path, std::string& out) {
  if (!value.is_string() || !jf::isSha256(value.get<std::string>())) {
    return jf::typeError(path, "a SHA-256 (64 lower-case hex digits)", value);
  }
  out = value.get<std::string>();
  return Status::ok();
}

Status readUpload(const json& value, const std::string& path, bool with_size, UploadRef& out) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  if (with_size) {
    PATINA_RETURN_IF_ERROR(jf::checkFields(value, path, {"sha256", "size", "filename"}));
  } else {
    PATINA_RETURN_IF_ERROR(jf::checkFields(value, path, {"sha256", "filename"}));
  }
  PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, "sha256"));
  PATINA_RETURN_IF_ERROR(readSha(value["sha256"], jf::member(path, "sha256"), out.sha256));
  if (value.contains("size")) {
    std::uint64_t size = 0;
    PATINA_RETURN_IF_ERROR(jf::readUint(value["size"], jf::member(path, "size"), UINT64_MAX, size));
    out.size = size;
  }
  if (value.contains("filename")) {
    std::string filename;
    PATINA_RETURN_IF_ERROR(jf::readString(value["filename"], jf::member(path, "filename"), filename));
    out.filename = std::move(filename);
  }
  return Status::ok();
}

json uploadJson(const UploadRef& upload) {
  json out = {{"sha256", upload.sha256}};
  if (upload.size) out["size"] = *upload.size;
  if (upload.filename) out["filename"] = *upload.filename;
  return out;
}

bool isDigits(std::string_view text, std::size_t max_digits) {
  if (text.empty() || text.size() > max_digits) return false;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

// "models/<model>/<path>": where a version's files live (catalog.h Version::path, relative to
// DATA), with no "." or ".." segment and only file-name characters, so a job cannot name a file
// outside DATA/models/<model>/.
bool isVersionFile(std::string_view file) {
  constexpr std::string_view kPrefix = "models/";
  if (!file.starts_with(kPrefix) || file.size() > 300) return false;
  file.remove_prefix(kPrefix.size());
  const std::size_t slash = file.find('/');
  if (slash == std::string_view::npos || !isDigits(file.substr(0, slash), 19)) return false;
  std::string_view rest = file.substr(slash + 1);
  if (rest.empty()) return false;
  while (!rest.empty()) {
    const std::size_t end = rest.find('/');
    const std::string_view segment = rest.substr(0, end);
    if (segment.empty() || segment == "." || segment == "..") return false;
    for (char c : segment) {
      const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
                      c == '-' || c == '_';
      if (!ok) return false;
    }
    rest = end == std::string_view::npos ? std::string_view() : rest.substr(end + 1);
  }
  return true;
}

Status readReference(const json& value, const std::string& path, ReferenceVersion& out) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(value, path, {"model", "version", "file"}));
  for (const char* name : {"model", "version", "file"}) PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, name));
  std::int64_t model = 0, version = 0;
  PATINA_RETURN_IF_ERROR(jf::readInt(value["model"], jf::member(path, "model"), 1, INT64_MAX, model));
  PATINA_RETURN_IF_ERROR(jf::readInt(value["version"], jf::member(path, "version"), 1, INT32_MAX, version));
  PATINA_RETURN_IF_ERROR(jf::readString(value["file"], jf::member(path, "file"), out.file));
  if (!isVersionFile(out.file)) {
    return jf::typeError(jf::member(path, "file"), "a version file under \"models/<model>/\"", value["file"]);
  }
  out.model = model;
  out.version = static_cast<int>(version);
  return Status::ok();
}

Status readProbes(const json& value, const std::string& path, std::map<std::string, SkyProbeRef>& out) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  std::map<std::string, std::string> by_time;  // time -> name, for duplicates
  for (const auto& [name, probe] : value.items()) {
    const std::string at = jf::member(path, name);
    if (!isSkyProbeName(name)) {
      return invalidArgument(at + ": not a probe file name (letters, digits, '.', '-', '_', ending in .exr or .hdr)");
    }
    PATINA_RETURN_IF_ERROR(jf::requireObject(probe, at));
    PATINA_RETURN_IF_ERROR(jf::checkFields(probe, at, {"sha256", "time"}));
    for (const char* member : {"sha256", "time"}) PATINA_RETURN_IF_ERROR(jf::requireMember(probe, at, member));
    SkyProbeRef ref;
    PATINA_RETURN_IF_ERROR(readSha(probe["sha256"], jf::member(at, "sha256"), ref.sha256));
    const json& time = probe["time"];
    if (!time.is_string() || !parseLocalTimeMinutes(time.get_ref<const std::string&>())) {
      return jf::typeError(jf::member(at, "time"), "a local time \"HH:MM\" in [00:00, 24:00]", time);
    }
    ref.time = time.get<std::string>();
    if (const auto [it, fresh] = by_time.emplace(ref.time, name); !fresh) {
      return invalidArgument(jf::member(at, "time") + ": \"" + ref.time + "\" is also the time of probe " + it->second +
                             " (one probe per time)");
    }
    out[name] = std::move(ref);
  }
  return Status::ok();
}

}  // namespace

bool isSkyProbeName(std::string_view name) {
  if (!isSafeName(name) || name.size() < 5) return false;
  std::string ext(name.substr(name.size() - 4));
  for (char& ch : ext) ch = static_cast<char>(ch >= 'A' && ch <= 'Z' ? ch - 'A' + 'a' : ch);
  return ext == ".exr" || ext == ".hdr";
}

StatusOr<std::string> skyProbeTime(std::string_view name) {
  auto refuse = [&] {
    return invalidArgument(
        "probe name: must be HHMM.exr, HH-MM.exr, HHMM.hdr or HH-MM.hdr (the local time of the capture on "
        "sun.timeZone's clock, 00:00 to 24:00), got " +
        jf::describe(json(std::string(name))));
  };
  if (!isSkyProbeName(name)) return refuse();
  const std::string_view stem = name.substr(0, name.size() - 4);
  std::string hhmm;
  if (stem.size() == 4 && isDigits(stem, 4)) {
    hhmm = std::string(stem.substr(0, 2)) + ":" + std::string(stem.substr(2));
  } else if (stem.size() == 5 && stem[2] == '-' && isDigits(stem.substr(0, 2), 2) && isDigits(stem.substr(3), 2)) {
    hhmm = std::string(stem.substr(0, 2)) + ":" + std::string(stem.substr(3));
  } else {
    return refuse();
  }
  if (!parseLocalTimeMinutes(hhmm)) return refuse();
  return hhmm;
}

json SkyProbeManifest::toJson() const {
  json entries = json::array();
  for (const Entry& e : probes) entries.push_back({{"file", e.file}, {"time", e.time}});
  return {{"probes", std::move(entries)}};
}

StatusOr<SkyProbeManifest> SkyProbeManifest::parse(std::string_view text, const std::string& path) {
  const json doc = json::parse(text, nullptr, false);
  if (doc.is_discarded()) return invalidArgument(path + ": not valid JSON");
  if (!doc.is_object() || !doc.contains("probes") || !doc["probes"].is_array() || doc["probes"].empty()) {
    return invalidArgument(path + R"(: must be {"probes": [{"file", "time"}, ...]} with at least one probe)");
  }
  SkyProbeManifest manifest;
  for (std::size_t i = 0; i < doc["probes"].size(); ++i) {
    const json& entry = doc["probes"][i];
    std::string at = path;
    at.append(": probes[").append(std::to_string(i)).append("]");
    if (!entry.is_object() || !entry.contains("file") || !entry["file"].is_string() ||
        !isSafeName(entry["file"].get<std::string>())) {
      return invalidArgument(at + ".file: must be a file name in the probes folder");
    }
    std::optional<int> minutes;
    if (entry.contains("time") && entry["time"].is_string()) {
      minutes = parseLocalTimeMinutes(entry["time"].get<std::string>());
    }
    if (!minutes) return invalidArgument(at + R"(.time: must be a local time "HH:MM" in [00:00, 24:00])");
    for (const Entry& other : manifest.probes) {
      if (other.minutes == *minutes) {
        std::string message = at;
        message.append(".time: ")
            .append(other.time)
            .append(" is also the time of ")
            .append(other.file)
            .append(" (one probe per time)");
        return invalidArgument(message);
      }
    }
    manifest.probes.push_back({entry["file"].get<std::string>(), entry["time"].get<std::string>(), *minutes});
  }
  std::sort(manifest.probes.begin(), manifest.probes.end(),
            [](const Entry& a, const Entry& b) { return a.minutes < b.minutes; });
  return manifest;
}

json JobInputs::toJson() const {
  json out = json::object();
  if (mesh) out["mesh"] = uploadJson(*mesh);
  if (!photos.empty()) out["photos"] = photos;
  if (!scan_files.empty()) out["scanFiles"] = scan_files;
  if (cameras) out["cameras"] = uploadJson(*cameras);
  if (!probes.empty()) {
    json list = json::object();
    for (const auto& [name, probe] : probes) list[name] = {{"sha256", probe.sha256}, {"time", probe.time}};
    out["probes"] = std::move(list);
  }
  if (scene) out["scene"] = sceneToJson(*scene);
  if (reference)
    out["reference"] = {{"model", reference->model}, {"version", reference->version}, {"file", reference->file}};
  return out;
}

std::string JobInputs::toJsonText() const { return toJson().dump(); }

std::map<std::string, std::string> JobInputs::files() const {
  std::map<std::string, std::string> out;
  if (reference) out["reference"] = reference->file;
  return out;
}

StatusOr<JobInputs> JobInputs::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  PATINA_RETURN_IF_ERROR(
      jf::checkFields(document, path, {"mesh", "photos", "cameras", "probes", "scene", "reference", "scanFiles"}));
  JobInputs inputs;
  if (document.contains("mesh")) {
    UploadRef mesh;
    PATINA_RETURN_IF_ERROR(readUpload(document["mesh"], jf::member(path, "mesh"), true, mesh));
    inputs.mesh = std::move(mesh);
  }
  if (document.contains("photos")) {
    const std::string at = jf::member(path, "photos");
    PATINA_RETURN_IF_ERROR(jf::requireObject(document["photos"], at));
    for (const auto& [name, sha] : document["photos"].items()) {
      if (name.empty()) return invalidArgument(at + "[\"\"]: a photo name must not be empty");
      PATINA_RETURN_IF_ERROR(readSha(sha, jf::member(at, name), inputs.photos[name]));
    }
  }
  if (document.contains("scanFiles")) {
    const std::string at = jf::member(path, "scanFiles");
    PATINA_RETURN_IF_ERROR(jf::requireObject(document["scanFiles"], at));
    for (const auto& [name, sha] : document["scanFiles"].items()) {
      if (name.empty() || name[0] == '.' || name.find('/') != std::string::npos ||
          name.find('\\') != std::string::npos) {
        return invalidArgument(jf::member(at, name) + ": must be a plain file name");
      }
      PATINA_RETURN_IF_ERROR(readSha(sha, jf::member(at, name), inputs.scan_files[name]));
    }
  }
  if (document.contains("cameras")) {
    UploadRef cameras;
    PATINA_RETURN_IF_ERROR(readUpload(document["cameras"], jf::member(path, "cameras"), false, cameras));
    inputs.cameras = std::move(cameras);
  }
  if (document.contains("probes")) {
    PATINA_RETURN_IF_ERROR(readProbes(document["probes"], jf::member(path, "probes"), inputs.probes));
  }
  if (document.contains("scene")) {
    // The scene reader names its own paths ("scene.effects...").
    PATINA_ASSIGN_OR_RETURN(Scene scene, sceneFromJson(document["scene"]));
    inputs.scene = std::move(scene);
  }
  if (document.contains("reference")) {
    ReferenceVersion reference;
    PATINA_RETURN_IF_ERROR(readReference(document["reference"], jf::member(path, "reference"), reference));
    inputs.reference = std::move(reference);
  }
  return inputs;
}

StatusOr<JobInputs> JobInputs::parse(std::string_view text, const std::string& path) {
  json document = json::parse(text, nullptr, false);
  if (document.is_discarded()) return invalidArgument(path + ": not valid JSON");
  return fromJson(document, path);
}

}  // namespace patina::protocol
