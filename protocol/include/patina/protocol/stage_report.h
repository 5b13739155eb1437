// Stage reports: what a bake worker tells the server about each stage of a job. The worker writes
// the list into catalog `jobs.stages_json` (while it runs, from heartbeats, and once more when it
// publishes); the server serves it as `stages` of `GET /api/jobs/{job}` (DESIGN.md) and reads the
// colour quality report (thesis §3.6) out of the `bakeColor` entry's metrics.
//
//   [{"name": "ingest", "fraction": 1.0, "seconds": 0.12, "metrics": {...}, "reused": false}, ...]
//
// `metrics` and `reused` are present once the stage has finished (the final record); progress
// records carry name, fraction and seconds only. A stage's metrics are its own (documented with
// the stage); the colour report is typed here because the server acts on it.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

// The stage whose metrics are the colour report.
inline constexpr const char* kColorStageName = "bakeColor";

struct StageRecord {
  std::string name;
  double fraction = 0;                    // [0, 1]
  double seconds = 0;                     // >= 0
  std::optional<nlohmann::json> metrics;  // an object, once the stage finished
  std::optional<bool> reused;             // loaded from the bake cache instead of run

  nlohmann::json toJson() const;
  static StatusOr<StageRecord> fromJson(const nlohmann::json& document, const std::string& path);
};

// A job's `stages` list.
nlohmann::json stageRecordsToJson(const std::vector<StageRecord>& records);
// "stages[2].fraction: must be a number in [0, 1], got 2"; `path` names the list ("stages").
StatusOr<std::vector<StageRecord>> stageRecordsFromJson(const nlohmann::json& document,
                                                        const std::string& path = "stages");
StatusOr<std::vector<StageRecord>> parseStageRecords(std::string_view text, const std::string& path = "stages");

// The correction bakeColor proposes for one photo (a 4x4 affine matrix in CIE XYZ), or why not.
struct ProposedCorrection {
  std::string status;                            // "proposed", "regularised" or "refused"
  std::optional<std::array<double, 16>> matrix;  // row-major; absent when not given
  std::optional<std::string> reason;
  nlohmann::json details = nlohmann::json::object();  // every other member (space, conditionNumber, ridge)

  bool usable() const { return status != "refused" && matrix.has_value(); }
};

// One photo of the report.
struct ColorReportImage {
  std::string photo;                             // the photo's name: the key of effects.color.images
  std::optional<ProposedCorrection> correction;  // the proposal, when the bake made one
  // The photo's quality figures as bakeColor measured them (image, points, meanWeight,
  // minWeight, maxWeight, weightScale, coherenceDeltaE, harmonisedCoherenceDeltaE, flagged,
  // reasons, gain, outlierFraction, depthReference, betterCamera, seconds, weight, excluded,
  // adjusted, appliedCorrection): shown to staff, not acted on.
  nlohmann::json figures = nlohmann::json::object();
};

// bakeColor's metrics when the colours came from photos (`source` = "photos").
struct ColorReport {
  std::vector<ColorReportImage> images;
  // Every member but `images` (source, photos, excludedPhotos, points, coveredPoints, masks,
  // timings ...), as bakeColor wrote them.
  nlohmann::json summary = nlohmann::json::object();

  const ColorReportImage* image(std::string_view photo) const;
  // The metrics object again (summary members plus "images").
  nlohmann::json toJson() const;
  // The images list alone, each entry as written.
  nlohmann::json imagesJson() const;
  // A bakeColor metrics object. kNotFound "<path>: not a photo colour report (source is "scan")"
  // when the colours did not come from photos; kInvalidArgument with the path otherwise.
  static StatusOr<ColorReport> fromJson(const nlohmann::json& metrics, const std::string& path = "metrics");
  // The report in a job's stage records: the last bakeColor entry with photo metrics. kNotFound
  // when there is none.
  static StatusOr<ColorReport> fromStageRecords(const std::vector<StageRecord>& records);
};

}  // namespace patina::protocol
