// Stage reports and the colour report: see stage_report.h.
#include "patina/protocol/stage_report.h"

#include "json_fields.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

json StageRecord::toJson() const {
  json out = {{"name", name}, {"fraction", fraction}, {"seconds", seconds}};
  if (metrics) out["metrics"] = *metrics;
  if (reused) out["reused"] = *reused;
  return out;
}

StatusOr<StageRecord> StageRecord::fromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(document, path));
  PATINA_RETURN_IF_ERROR(jf::checkFields(document, path, {"name", "fraction", "seconds", "metrics", "reused"}));
  StageRecord record;
  PATINA_RETURN_IF_ERROR(jf::requireMember(document, path, "name"));
  PATINA_RETURN_IF_ERROR(jf::readString(document["name"], jf::member(path, "name"), record.name));
  if (record.name.empty()) return invalidArgument(jf::member(path, "name") + ": must not be empty");
  if (document.contains("fraction")) {
    const std::string at = jf::member(path, "fraction");
    PATINA_RETURN_IF_ERROR(jf::readNumber(document["fraction"], at, record.fraction));
    if (record.fraction < 0 || record.fraction > 1)
      return jf::typeError(at, "a number in [0, 1]", document["fraction"]);
  }
  if (document.contains("seconds")) {
    const std::string at = jf::member(path, "seconds");
    PATINA_RETURN_IF_ERROR(jf::readNumber(document["seconds"], at, record.seconds));
    if (record.seconds < 0) return jf::typeError(at, "a number >= 0", document["seconds"]);
  }
  if (document.contains("metrics")) {
    PATINA_RETURN_IF_ERROR(jf::requireObject(document["metrics"], jf::member(path, "metrics")));
    record.metrics = document["metrics"];
  }
  if (document.contains("reused")) {
    bool reused = false;
    PATINA_RETURN_IF_ERROR(jf::readBool(document["reused"], jf::member(path, "reused"), reused));
    record.reused = reused;
  }
  return record;
}

json stageRecordsToJson(const std::vector<StageRecord>& records) {
  json out = json::array();
  for (const StageRecord& r : records) out.push_back(r.toJson());
  return out;
}

StatusOr<std::vector<StageRecord>> stageRecordsFromJson(const json& document, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireArray(document, path));
  std::vector<StageRecord> records;
  for (std::size_t i = 0; i < document.size(); ++i) {
    PATINA_ASSIGN_OR_RETURN(StageRecord r, StageRecord::fromJson(document[i], jf::element(path, i)));
    records.push_back(std::move(r));
  }
  return records;
}

StatusOr<std::vector<StageRecord>> parseStageRecords(std::string_view text, const std::string& path) {
  json document = json::parse(text, nullptr, false);
  if (document.is_discarded()) return invalidArgument(path + ": not valid JSON");
  return stageRecordsFromJson(document, path);
}

namespace {

StatusOr<ProposedCorrection> correctionFromJson(const json& value, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(value, path));
  ProposedCorrection c;
  PATINA_RETURN_IF_ERROR(jf::requireMember(value, path, "status"));
  const std::string status_at = jf::member(path, "status");
  PATINA_RETURN_IF_ERROR(jf::readString(value["status"], status_at, c.status));
  if (c.status != "proposed" && c.status != "regularised" && c.status != "refused") {
    return jf::typeError(status_at, "one of \"proposed\", \"regularised\", \"refused\"", value["status"]);
  }
  for (const auto& [key, member] : value.items()) {
    const std::string at = jf::member(path, key);
    if (key == "status") continue;
    if (key == "matrix") {
      PATINA_RETURN_IF_ERROR(jf::requireArray(member, at));
      if (member.size() != 4) return jf::typeError(at, "4 rows of 4 numbers", member);
      std::array<double, 16> m{};
      for (std::size_t r = 0; r < 4; ++r) {
        PATINA_RETURN_IF_ERROR(jf::readNumbers(member[r], jf::element(at, r), 4, m.data() + r * 4));
      }
      c.matrix = m;
    } else if (key == "reason") {
      std::string reason;
      PATINA_RETURN_IF_ERROR(jf::readString(member, at, reason));
      c.reason = std::move(reason);
    } else {
      c.details[key] = member;
    }
  }
  return c;
}

json correctionToJson(const ProposedCorrection& c) {
  json out = c.details.is_object() ? c.details : json::object();
  out["status"] = c.status;
  if (c.matrix) {
    json m = json::array();
    for (int r = 0; r < 4; ++r)
      m.push_back({(*c.matrix)[r * 4], (*c.matrix)[r * 4 + 1], (*c.matrix)[r * 4 + 2], (*c.matrix)[r * 4 + 3]});
    out["matrix"] = m;
  }
  if (c.reason) out["reason"] = *c.reason;
  return out;
}

json imageToJson(const ColorReportImage& image) {
  json out = image.figures.is_object() ? image.figures : json::object();
  out["photo"] = image.photo;
  if (image.correction) out["correction"] = correctionToJson(*image.correction);
  return out;
}

}  // namespace

const ColorReportImage* ColorReport::image(std::string_view photo) const {
  const ColorReportImage* found = nullptr;
  for (const ColorReportImage& i : images) {
    if (i.photo == photo) found = &i;
  }
  return found;
}

json ColorReport::imagesJson() const {
  json out = json::array();
  for (const ColorReportImage& i : images) out.push_back(imageToJson(i));
  return out;
}

json ColorReport::toJson() const {
  json out = summary.is_object() ? summary : json::object();
  out["images"] = imagesJson();
  return out;
}

StatusOr<ColorReport> ColorReport::fromJson(const json& metrics, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(metrics, path));
  const json source = metrics.contains("source") ? metrics["source"] : json();
  if (source != "photos")
    return notFound(path + ": not a photo colour report (source is " + jf::describe(source) + ")");
  PATINA_RETURN_IF_ERROR(jf::requireMember(metrics, path, "images"));
  const std::string images_at = jf::member(path, "images");
  PATINA_RETURN_IF_ERROR(jf::requireArray(metrics["images"], images_at));
  ColorReport report;
  for (const auto& [key, member] : metrics.items()) {
    if (key != "images") report.summary[key] = member;
  }
  for (std::size_t i = 0; i < metrics["images"].size(); ++i) {
    const json& entry = metrics["images"][i];
    const std::string at = jf::element(images_at, i);
    PATINA_RETURN_IF_ERROR(jf::requireObject(entry, at));
    ColorReportImage image;
    PATINA_RETURN_IF_ERROR(jf::requireMember(entry, at, "photo"));
    PATINA_RETURN_IF_ERROR(jf::readString(entry["photo"], jf::member(at, "photo"), image.photo));
    for (const auto& [key, member] : entry.items()) {
      if (key == "photo") continue;
      if (key == "correction") {
        PATINA_ASSIGN_OR_RETURN(ProposedCorrection c, correctionFromJson(member, jf::member(at, "correction")));
        image.correction = std::move(c);
      } else {
        image.figures[key] = member;
      }
    }
    report.images.push_back(std::move(image));
  }
  return report;
}

StatusOr<ColorReport> ColorReport::fromStageRecords(const std::vector<StageRecord>& records) {
  std::optional<ColorReport> found;
  for (std::size_t i = 0; i < records.size(); ++i) {
    const StageRecord& r = records[i];
    if (r.name != kColorStageName || !r.metrics) continue;
    auto report = fromJson(*r.metrics, "stages[" + std::to_string(i) + "].metrics");
    if (report.isOk()) {
      found = std::move(report).value();
    } else if (report.status().code() != StatusCode::kNotFound) {
      return report.status();
    }
  }
  if (!found) return notFound("stages: no bakeColor report from photos");
  return std::move(*found);
}

}  // namespace patina::protocol
