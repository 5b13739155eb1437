// PrintRequest (protocol/print_request.h): the body of POST /api/models/{id}/prints. Named and
// explicit views, canonical JSON, and every rejection with its exact message naming the path.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/protocol/print_request.h"

namespace patina::protocol {
namespace {

using nlohmann::json;

std::string rejection(const std::string& text) {
  auto parsed = PrintRequest::parse(text);
  EXPECT_FALSE(parsed.isOk()) << text;
  if (parsed.isOk()) return "";
  EXPECT_EQ(parsed.status().code(), StatusCode::kInvalidArgument);
  return parsed.status().message();
}

TEST(PrintRequest, namedViewsResolveToTheirDirectionAndUp) {
  auto front = PrintRequest::parse(R"({"view":"front","mmPerPixel":0.1,"style":"ao"})");
  ASSERT_TRUE(front.isOk()) << front.status().message();
  EXPECT_EQ(front->direction, (std::array<double, 3>{0, 0, -1}));
  EXPECT_EQ(front->up, (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(front->samples, 1);
  EXPECT_FALSE(front->scale_bar);
  EXPECT_EQ(front->cut_face, CutFace::kTint);
  auto top = PrintRequest::parse(R"({"view":"top","mmPerPixel":0.1,"style":"depth"})");
  ASSERT_TRUE(top.isOk());
  EXPECT_EQ(top->direction, (std::array<double, 3>{0, -1, 0}));
  EXPECT_EQ(top->up, (std::array<double, 3>{0, 0, -1}));
}

TEST(PrintRequest, explicitViewIsNormalisedAndUpMadeOrthogonal) {
  auto parsed = PrintRequest::parse(
      R"({"view":{"direction":[0,0,-2],"up":[0,1,1]},"mmPerPixel":0.5,"style":"color+ao","samples":4,
          "sections":[{"point":[1,2,3],"normal":[3,0,0]}],"center":[1,2,3],"extent":[10,20],"version":2,
          "scaleBar":true,"cutFace":"hatch"})");
  ASSERT_TRUE(parsed.isOk()) << parsed.status().message();
  EXPECT_EQ(parsed->cut_face, CutFace::kHatch);
  EXPECT_EQ(parsed->direction, (std::array<double, 3>{0, 0, -1}));
  EXPECT_NEAR(parsed->up[1], 1.0, 1e-12);
  EXPECT_NEAR(parsed->up[2], 0.0, 1e-12);
  EXPECT_EQ(parsed->sections.at(0).normal, (std::array<double, 3>{1, 0, 0}));
  EXPECT_EQ(parsed->style, PrintStyle::kColorAo);
  EXPECT_EQ(*parsed->version, 2);
  // Canonical and round-trips.
  const json canonical = parsed->toJson();
  EXPECT_EQ(canonical["style"], "color+ao");
  EXPECT_EQ(canonical["samples"], 4);
  auto again = PrintRequest::fromJson(canonical);
  ASSERT_TRUE(again.isOk()) << again.status().message();
  EXPECT_EQ(again->toJson(), canonical);
}

TEST(PrintRequest, rejectsZeroNonFiniteAndParallelVectorsNamingThePath) {
  EXPECT_EQ(rejection(R"({"view":{"direction":[0,0,0],"up":[0,1,0]},"mmPerPixel":1,"style":"ao"})"),
            "print.view.direction: must not be zero");
  EXPECT_EQ(rejection(R"({"view":{"direction":[0,0,-1],"up":[0,"x",0]},"mmPerPixel":1,"style":"ao"})"),
            "print.view.up[1]: must be a finite number, got \"x\"");
  EXPECT_EQ(rejection(R"({"view":{"direction":[0,0,-1],"up":[0,0,3]},"mmPerPixel":1,"style":"ao"})"),
            "print.view.up: must not be parallel to print.view.direction");
  EXPECT_EQ(rejection(R"({"view":{"direction":[1e308,1e308,0],"up":[0,1,0]},"mmPerPixel":1,"style":"ao"})"),
            "print.view.direction: must have a finite length");
  EXPECT_EQ(
      rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","sections":[{"point":[0,0,0],"normal":[0,0,0]}]})"),
      "print.sections[0].normal: must not be zero");
  EXPECT_EQ(
      rejection(R"({"view":"side","mmPerPixel":1,"style":"ao"})"),
      "print.view: must be one of back, bottom, front, left, right, top or {\"direction\", \"up\"}, got \"side\"");
}

TEST(PrintRequest, rejectsUnknownStyleBadExtentSamplesAndFields) {
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"sketch"})"),
            "print.style: must be one of ao, color, color+ao, depth, lambert, normal, got \"sketch\"");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","extent":[10,0]})"),
            "print.extent[1]: must be a number > 0 (model units), got 0");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","extent":[-1,5]})"),
            "print.extent[0]: must be a number > 0 (model units), got -1");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":0,"style":"ao"})"),
            "print.mmPerPixel: must be a number > 0, got 0");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","samples":3})"),
            "print.samples: must be 1, 4 or 16, got 3");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","dpi":300})"),
            "print.dpi: unknown field (expected one of version, view, center, extent, mmPerPixel, style, sections, "
            "samples, scaleBar, cutFace, compression)");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","cutFace":"crosshatch"})"),
            "print.cutFace: must be one of tint, hatch, got \"crosshatch\"");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","compression":"zip:0"})"),
            "print.compression: must be one of zip, zip:1 .. zip:9, none, got \"zip:0\"");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","compression":"lzw"})"),
            "print.compression: must be one of zip, zip:1 .. zip:9, none, got \"lzw\"");
  EXPECT_EQ(rejection(R"({"mmPerPixel":1,"style":"ao"})"), "print.view: missing");
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","version":0})"),
            "print.version: must be an integer in [1, 2147483647], got 0");
  const std::string five = R"({"point":[0,0,0],"normal":[0,0,1]})";
  EXPECT_EQ(rejection(R"({"view":"front","mmPerPixel":1,"style":"ao","sections":[)" + five + "," + five + "," + five +
                      "," + five + "," + five + "]}"),
            "print.sections: at most 4 planes, got 5");
  EXPECT_EQ(rejection("{"), "print: not valid JSON");
}

TEST(PrintRequest, imageSizeIsExtentOverPixelAndRefusesOversizeNamingTheField) {
  auto parsed = PrintRequest::parse(R"({"view":"front","mmPerPixel":0.1,"style":"ao","samples":16})");
  ASSERT_TRUE(parsed.isOk());
  auto size = parsed->imageSize({160, 50}, 1.0);
  ASSERT_TRUE(size.isOk()) << size.status().message();
  EXPECT_EQ(size->width, 1600u);
  EXPECT_EQ(size->height, 500u);
  // A site in metres at 5 mm/px: 0.005 m per pixel.
  auto coarse = PrintRequest::parse(R"({"view":"top","mmPerPixel":5,"style":"ao"})");
  ASSERT_TRUE(coarse.isOk());
  auto site = coarse->imageSize({10, 2}, 1000.0);
  ASSERT_TRUE(site.isOk());
  EXPECT_EQ(site->width, 2000u);
  EXPECT_EQ(site->height, 400u);
  EXPECT_DOUBLE_EQ(site->pixel, 0.005);
  auto wide = parsed->imageSize({4000.1, 1}, 1.0);
  ASSERT_FALSE(wide.isOk());
  EXPECT_EQ(wide.status().message(), "print.extent: 40001 x 10 px at mmPerPixel 0.1 is more than 40000 px a side");
  auto many = parsed->imageSize({3000, 3500}, 1.0);
  ASSERT_FALSE(many.isOk());
  EXPECT_EQ(many.status().message(),
            "print.samples: 30000 x 35000 px x 16 samples = 1.68e+10 samples, more than 1.6e+09");
}

TEST(PrintRequest, millimetresPerUnitKnowsTheSceneUnits) {
  EXPECT_EQ(millimetresPerUnit("mm"), 1.0);
  EXPECT_EQ(millimetresPerUnit("m"), 1000.0);
  EXPECT_EQ(millimetresPerUnit("in"), 25.4);
  EXPECT_FALSE(millimetresPerUnit("furlong"));
}

// The worker writes a print's files with toJson, the server reads them with parse: a round trip,
// an unfinished print's "{}", and keys outside the print's own folder refused naming the path.
TEST(PrintFiles, roundTripsAndRefusesKeysOutsideThePrintsFolder) {
  PrintFiles files;
  files.tiff = PrintFiles::prefix(7) + "print.tif";
  files.preview = "prints/7/preview.png";
  files.sidecar = "prints/7/print.json";
  files.sections = {"prints/7/section-0.svg", "prints/7/section-1.svg"};
  auto back = PrintFiles::parse(files.toJson().dump(), 7);
  ASSERT_TRUE(back.isOk()) << back.status().message();
  EXPECT_EQ(back->keys(), files.keys());
  EXPECT_EQ(back->keys().size(), 5u);
  EXPECT_EQ(back->toJson()["json"], "prints/7/print.json");
  auto empty = PrintFiles::parse("{}", 7);
  ASSERT_TRUE(empty.isOk());
  EXPECT_TRUE(empty->keys().empty());
  for (const auto& [text, message] : std::vector<std::pair<std::string, std::string>>{
           {R"({"tiff":"prints/8/print.tif"})", "files.tiff: must be a file name under prints/7/"},
           {R"({"sections":["prints/7/../../models/1/1"]})", "files.sections[0]: must be a file name under prints/7/"},
           {R"({"preview":"prints/7/"})", "files.preview: must be a file name under prints/7/"},
           {R"({"tiff":"prints/7/print.tif","extra":1})", "files.extra: unknown field"},
           {"[1]", "files: must be an object"},
           {"{", "files: not valid JSON"}}) {
    auto parsed = PrintFiles::parse(text, 7);
    ASSERT_FALSE(parsed.isOk()) << text;
    EXPECT_EQ(parsed.status().message().substr(0, message.size()), message) << parsed.status().message();
  }
}

}  // namespace
}  // namespace patina::protocol
