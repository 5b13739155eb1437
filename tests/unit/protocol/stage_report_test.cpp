// Stage records and the colour report (protocol/stage_report.h).
#include "patina/protocol/stage_report.h"

#include <gtest/gtest.h>

namespace patina::protocol {
namespace {

using nlohmann::json;

json colorMetrics() {
  return {{"source", "photos"},
          {"photos", 2},
          {"coveredPoints", 10},
          {"images",
           {{{"photo", "a.jpg"},
             {"flagged", false},
             {"correction",
              {{"status", "proposed"},
               {"space", "XYZ"},
               {"matrix", {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}},
               {"conditionNumber", nullptr}}}},
            {{"photo", "b.jpg"}, {"correction", {{"status", "refused"}, {"reason", "too few points"}}}}}}};
}

TEST(StageRecord, progressAndFinalRecordsRoundTrip) {
  const json doc = json::array(
      {{{"name", "ingest"}, {"fraction", 1.0}, {"seconds", 0.5}, {"metrics", {{"triangles", 12}}}, {"reused", true}},
       {{"name", "buildHierarchy"}, {"fraction", 0.25}, {"seconds", 1.5}}});
  auto records = stageRecordsFromJson(doc);
  ASSERT_TRUE(records.isOk()) << records.status().toString();
  ASSERT_EQ(records->size(), 2u);
  EXPECT_EQ((*records)[0].metrics->at("triangles"), 12);
  EXPECT_TRUE(*(*records)[0].reused);
  EXPECT_FALSE((*records)[1].metrics.has_value());
  EXPECT_EQ(stageRecordsToJson(*records), doc);
}

TEST(StageRecord, rejectsMalformedRecordsNamingThePath) {
  auto message = [](const std::string& text) { return parseStageRecords(text).status().message(); };
  EXPECT_EQ(message("{}"), "stages: must be an array, got {}");
  EXPECT_EQ(message("[{\"fraction\":1}]"), "stages[0].name: missing");
  EXPECT_EQ(message("[{\"name\":\"a\",\"fraction\":2}]"), "stages[0].fraction: must be a number in [0, 1], got 2");
  EXPECT_EQ(message("[{\"name\":\"a\",\"seconds\":-1}]"), "stages[0].seconds: must be a number >= 0, got -1");
  EXPECT_EQ(message("[{\"name\":\"a\"},{\"name\":\"b\",\"metrics\":[]}]"),
            "stages[1].metrics: must be an object, got []");
  EXPECT_EQ(message("[{\"name\":\"a\",\"stage\":1}]"),
            "stages[0].stage: unknown field (expected one of name, fraction, seconds, metrics, reused)");
}

TEST(ColorReport, readsTheProposalsAndKeepsEveryFigure) {
  auto report = ColorReport::fromJson(colorMetrics());
  ASSERT_TRUE(report.isOk()) << report.status().toString();
  ASSERT_EQ(report->images.size(), 2u);
  const ColorReportImage* a = report->image("a.jpg");
  ASSERT_NE(a, nullptr);
  ASSERT_TRUE(a->correction.has_value());
  EXPECT_TRUE(a->correction->usable());
  EXPECT_EQ((*a->correction->matrix)[5], 1.0);
  const ColorReportImage* b = report->image("b.jpg");
  EXPECT_FALSE(b->correction->usable());
  EXPECT_EQ(*b->correction->reason, "too few points");
  EXPECT_EQ(report->image("c.jpg"), nullptr);
  EXPECT_EQ(report->summary.count("images"), 0u);
  EXPECT_EQ(report->summary["coveredPoints"], 10);
  EXPECT_EQ(report->toJson(), colorMetrics());
  EXPECT_EQ(report->imagesJson(), colorMetrics()["images"]);
}

TEST(ColorReport, scanColoursAreNotAReport) {
  auto report = ColorReport::fromJson({{"source", "scan"}, {"photos", 0}});
  EXPECT_EQ(report.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(report.status().message(), "metrics: not a photo colour report (source is \"scan\")");
}

TEST(ColorReport, rejectsMalformedImagesNamingThePath) {
  json m = colorMetrics();
  m["images"][1]["correction"]["matrix"] = {{1, 0}};
  EXPECT_EQ(ColorReport::fromJson(m).status().message(),
            "metrics.images[1].correction.matrix: must be 4 rows of 4 numbers, got [[1,0]]");
  m = colorMetrics();
  m["images"][0]["correction"]["status"] = "maybe";
  EXPECT_EQ(
      ColorReport::fromJson(m).status().message(),
      "metrics.images[0].correction.status: must be one of \"proposed\", \"regularised\", \"refused\", got \"maybe\"");
  m = colorMetrics();
  m["images"][0].erase("photo");
  EXPECT_EQ(ColorReport::fromJson(m).status().message(), "metrics.images[0].photo: missing");
}

TEST(ColorReport, isFoundInTheBakeColorStageRecord) {
  std::vector<StageRecord> records = {{"ingest", 1, 0.1, json::object(), false},
                                      {kColorStageName, 1, 2.0, colorMetrics(), false}};
  auto report = ColorReport::fromStageRecords(records);
  ASSERT_TRUE(report.isOk()) << report.status().toString();
  EXPECT_EQ(report->images.size(), 2u);
  records[1].metrics = json{{"source", "none"}};
  EXPECT_EQ(ColorReport::fromStageRecords(records).status().message(), "stages: no bakeColor report from photos");
  records[1].metrics = json{{"source", "photos"}, {"images", 3}};
  EXPECT_EQ(ColorReport::fromStageRecords(records).status().message(),
            "stages[1].metrics.images: must be an array, got 3");
}

}  // namespace
}  // namespace patina::protocol
