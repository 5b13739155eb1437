// Technical prints (issue 14 "Done when"), on versions baked by the real pipeline:
//  - the calibration solid printed front at 0.1 mm/px: the image is extent / 0.1 pixels exactly,
//    its step edges and hole centres lie within 0.5 px of where the dimensions put them, and
//    Debian's `tiffinfo` and OpenImageIO's `iinfo` read it back as tiled with 100 px/cm;
//  - a section of the calibration sphere (R = 20) at h = 8 from its centre: the SVG profile is
//    one closed loop of radius sqrt(R^2 - h^2) within the tessellation and quantization error,
//    and the filled disc in the TIFF has that circle's area within 1 %;
//  - a section through the bunny's open base gives open polylines, through closed igea loops;
//  - styles a version lacks the attribute for are refused naming it; a cancelled print leaves
//    no files; a depth print states its range.
#include <gtest/gtest.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <regex>
#include <sstream>

#include <nlohmann/json.hpp>

#include "generate/calibration.h"
#include "generate/generate.h"
#include "ingest/ingest.h"
#include "patina/protocol/print_request.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"
#include "print/print_renderer.h"
#include "print/print_surface.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Image {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint16_t> pixels;  // 8-bit values widened
  std::uint16_t at(int col, int row, int ch = 0) const {
    return pixels[(std::size_t(row) * std::size_t(width) + std::size_t(col)) * std::size_t(channels) + std::size_t(ch)];
  }
};

Image readImage(const fs::path& file) {
  Image image;
  auto in = OIIO::ImageInput::open(file.string());
  EXPECT_TRUE(in) << file << ": " << OIIO::geterror();
  if (!in) return image;
  const OIIO::ImageSpec& spec = in->spec();
  image.width = spec.width;
  image.height = spec.height;
  image.channels = spec.nchannels;
  image.pixels.resize(std::size_t(spec.width) * std::size_t(spec.height) * std::size_t(spec.nchannels));
  EXPECT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::UINT16, image.pixels.data()));
  if (spec.format == OIIO::TypeDesc::UINT8) {
    for (auto& v : image.pixels) v = std::uint16_t(std::lround(v / 257.0));
  }
  return image;
}

std::string run(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  if (pipe == nullptr) return out;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  ::pclose(pipe);
  return out;
}

std::string readText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class PrintTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() / ("patina-print-test-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    GenerateOptions options;
    options.kind = "calibration";
    auto mesh = generateMesh(options);
    ASSERT_TRUE(mesh.isOk());
    ASSERT_TRUE(writePly(*mesh, *dir_ / "calibration.ply").isOk());
    // The print preset: AO only.
    ASSERT_TRUE(bake(*dir_ / "calibration.ply", R"({"kind":"print","effects":{"ambientOcclusion":{"rays":32}}})",
                     *dir_ / "calibration")
                    .isOk());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }

  static protocol::Status bake(const fs::path& mesh, const std::string& scene, const fs::path& out) {
    BakeInputs in;
    in.mesh = mesh;
    in.out = out;
    auto parsed = protocol::parseScene(scene);
    if (!parsed.isOk()) return parsed.status();
    in.scene = *parsed;
    auto reports = runBake(in, {});
    return reports.isOk() ? protocol::Status::ok() : reports.status();
  }

  static protocol::StatusOr<PrintResult> print(const fs::path& model, const std::string& request_json,
                                               const fs::path& out, const PrintOptions& options = {}) {
    auto request = protocol::PrintRequest::parse(request_json);
    if (!request.isOk()) return request.status();
    auto surface = loadPrintSurface(model);
    if (!surface.isOk()) return surface.status();
    return renderPrint(*surface, *request, out, options);
  }

  static fs::path* dir_;
};
fs::path* PrintTest::dir_ = nullptr;

// Front view, centre (75, 20, 10), window 160 x 50 mm at 0.1 mm/px: column = (x + 5) * 10,
// row = (45 - y) * 10 (pixel boundaries).
constexpr const char* kFrontRequest =
    R"({"view":"front","center":[75,20,10],"extent":[160,50],"mmPerPixel":0.1,"style":"depth"})";
double columnOf(double x) { return (x + 5.0) * 10.0; }
double rowOf(double y) { return (45.0 - y) * 10.0; }

TEST_F(PrintTest, calibrationFrontPrintHasItsDimensionsWithinHalfAPixel) {
  auto printed = print(*dir_ / "calibration", kFrontRequest, *dir_ / "front");
  ASSERT_TRUE(printed.isOk()) << printed.status().message();
  const Image image = readImage(*dir_ / "front" / kPrintTiff);
  ASSERT_EQ(image.width, 1600);  // 160 / 0.1 exactly
  ASSERT_EQ(image.height, 500);
  auto surface = [&](int col, int row) { return image.at(col, row) != 0; };
  // Step tops: the first surface row down a column through each step.
  for (std::size_t step = 0; step < 3; ++step) {
    const int col = int(columnOf(kCalibrationStepWidth * (double(step) + 0.2)));
    int first = 0;
    while (first < image.height && !surface(col, first)) ++first;
    EXPECT_NEAR(first, rowOf(kCalibrationStepHeights[step]), 0.5) << "step " << step;
    int last = image.height - 1;
    while (last > 0 && !surface(col, last)) --last;
    EXPECT_NEAR(last + 1, rowOf(0.0), 0.5) << "step " << step << " bottom";
  }
  // Vertical edges: the block's left side and the steps' right sides, along rows below each top.
  {
    const int row = int(rowOf(5.0));
    int first = 0;
    while (!surface(first, row)) ++first;
    EXPECT_NEAR(first, columnOf(0.0), 0.5);
    int end = first;
    while (surface(end, row)) ++end;
    EXPECT_NEAR(end, columnOf(90.0), 0.5);
  }
  for (std::size_t step = 0; step < 2; ++step) {
    const double y = 0.5 * (kCalibrationStepHeights[step] + kCalibrationStepHeights[step + 1]);
    const int row = int(rowOf(y));
    int col = int(columnOf(kCalibrationStepWidth * double(step) + 2.0));
    while (surface(col, row)) ++col;
    EXPECT_NEAR(col, columnOf(kCalibrationStepWidth * double(step + 1)), 0.5) << "step " << step << " right";
  }
  // Hole centres: the centroid of the background pixels around each.
  for (const CalibrationHole& hole : kCalibrationHoles) {
    double sum_c = 0, sum_r = 0, count = 0;
    const int c0 = int(columnOf(hole.x - 5.0)), c1 = int(columnOf(hole.x + 5.0));
    const int r0 = int(rowOf(hole.y + 5.0)), r1 = int(rowOf(hole.y - 5.0));
    for (int row = r0; row < r1; ++row) {
      for (int col = c0; col < c1; ++col) {
        if (surface(col, row)) continue;
        sum_c += col + 0.5;
        sum_r += row + 0.5;
        ++count;
      }
    }
    ASSERT_GT(count, 0);
    EXPECT_NEAR(sum_c / count, columnOf(hole.x), 0.5) << hole.x << "," << hole.y;
    EXPECT_NEAR(sum_r / count, rowOf(hole.y), 0.5) << hole.x << "," << hole.y;
    // The hole's area: pi r^2 within 2 %.
    const double radius_px = kCalibrationHoleRadius * 10.0;
    EXPECT_NEAR(count, std::numbers::pi * radius_px * radius_px, 0.02 * std::numbers::pi * radius_px * radius_px);
  }
  // The sidecar's view matrix puts a hole centre where the image has it.
  const json sidecar = json::parse(readText(*dir_ / "front" / kPrintSidecar));
  const json& m = sidecar["view"]["matrix"];
  const std::array<double, 4> p = {15.0, 25.0, 20.0, 1.0};
  double x = 0, y = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    x += m[0][k].get<double>() * p[k];
    y += m[1][k].get<double>() * p[k];
  }
  EXPECT_NEAR(x, columnOf(15.0), 1e-6);
  EXPECT_NEAR(y, rowOf(25.0), 1e-6);
  EXPECT_EQ(sidecar["scale"]["pixelsPerCentimetre"], 100.0);
  EXPECT_EQ(sidecar["units"], "mm");
  EXPECT_EQ(sidecar["image"]["width"], 1600);
  // depth: the block's front face (z = 20) is 10 mm toward the viewer from the centre plane.
  const double lo = sidecar["depth"]["min"], hi = sidecar["depth"]["max"];
  const double front = lo + (image.at(int(columnOf(5.0)), int(rowOf(5.0))) - 1) / 65534.0 * (hi - lo);
  EXPECT_NEAR(front, 10.0, (hi - lo) / 65534.0 + 1e-3);
}

// Debian's tiffinfo and OpenImageIO's iinfo read the 160 x 50 mm front at 0.1 mm/px (grey) as
// 1600 x 500, tiled 256 x 256, at 100 pixels per centimetre.
void expectOutsideToolsReadTheFront(const fs::path& tiff) {
  const std::string tiffinfo = run("tiffinfo " + tiff.string());
  EXPECT_NE(tiffinfo.find("Image Width: 1600 Image Length: 500"), std::string::npos) << tiffinfo;
  EXPECT_NE(tiffinfo.find("Tile Width: 256 Tile Length: 256"), std::string::npos) << tiffinfo;
  EXPECT_NE(tiffinfo.find("Resolution: 100, 100 pixels/cm"), std::string::npos) << tiffinfo;
  const std::string iinfo = run("iinfo -v " + tiff.string());
  EXPECT_NE(iinfo.find("1600 x  500, 1 channel, uint8 tiff"), std::string::npos) << iinfo;
}

TEST_F(PrintTest, outsideToolsReadThePrintAsTiledWithItsResolution) {
  auto printed = print(*dir_ / "calibration",
                       R"({"view":"front","center":[75,20,10],"extent":[160,50],"mmPerPixel":0.1,"style":"ao",
                           "scaleBar":true})",
                       *dir_ / "front-ao");
  ASSERT_TRUE(printed.isOk()) << printed.status().message();
  const fs::path tiff = *dir_ / "front-ao" / kPrintTiff;
  expectOutsideToolsReadTheFront(tiff);
  const std::string iinfo = run("iinfo -v " + tiff.string());
  EXPECT_NE(iinfo.find("tile size: 256 x 256"), std::string::npos) << iinfo;
  EXPECT_NE(iinfo.find("XResolution: 100"), std::string::npos) << iinfo;
  EXPECT_NE(iinfo.find("YResolution: 100"), std::string::npos) << iinfo;
  EXPECT_NE(iinfo.find("ResolutionUnit: \"cm\""), std::string::npos) << iinfo;
  const Image preview = readImage(*dir_ / "front-ao" / kPrintPreview);
  EXPECT_EQ(preview.width, 1600);
  EXPECT_EQ(preview.height, 500);
  const json sidecar = json::parse(readText(*dir_ / "front-ao" / kPrintSidecar));
  // The scale bar: 20 mm (a fifth of 160 is 32; the nice length below it), 200 px long.
  EXPECT_EQ(sidecar["scaleBar"]["length"], 20.0);
  const json& bar = sidecar["scaleBar"]["pixels"];
  EXPECT_EQ(bar[2].get<int>() - bar[0].get<int>(), 200);
}

// The TIFF's compression is a knob of size against time only: zip at levels 1 and 9 and none
// give the same pixels; none is the largest file, level 9 the smallest; `tiffinfo` (an outside
// tool) names the scheme; the sidecar states it; the default is zip:3.
TEST_F(PrintTest, compressionChangesTheFileNotThePixels) {
  const std::string base =
      R"({"view":"front","center":[75,20,10],"extent":[160,50],"mmPerPixel":0.1,"style":"lambert")";
  std::map<std::string, std::uintmax_t> bytes;
  std::map<std::string, Image> images;
  for (const std::string level : {"zip:1", "zip:9", "none", "default"}) {
    std::string request = base;
    if (level != "default") request.append(R"(,"compression":")").append(level).append("\"");
    request += "}";
    const fs::path out = *dir_ / ("compression-" + level.substr(0, 3) + level.substr(level.size() - 1));
    auto printed = print(*dir_ / "calibration", request, out);
    ASSERT_TRUE(printed.isOk()) << level << ": " << printed.status().message();
    EXPECT_EQ(printed->sidecar["image"]["compression"], level == "default" ? "zip:3" : level);
    bytes[level] = fs::file_size(out / kPrintTiff);
    images[level] = readImage(out / kPrintTiff);
    const std::string info = run("tiffinfo " + (out / kPrintTiff).string());
    EXPECT_NE(info.find(level == "none" ? "Compression Scheme: None" : "Compression Scheme: AdobeDeflate"),
              std::string::npos)
        << level << ": " << info;
  }
  EXPECT_EQ(images["zip:1"].pixels, images["none"].pixels);
  EXPECT_EQ(images["zip:9"].pixels, images["none"].pixels);
  EXPECT_EQ(images["default"].pixels, images["none"].pixels);
  EXPECT_GT(bytes["none"], bytes["zip:1"]);
  EXPECT_GT(bytes["zip:1"], bytes["zip:9"]);
}

// Past PrintOptions::bigtiff_bytes (3.5 GB by default) the TIFF is a BigTIFF: forced here on a
// small print, the file carries BigTIFF's header (version 43, 8-byte offsets) and both outside
// tools still read it as tiled with its resolution.
TEST_F(PrintTest, pastItsThresholdThePrintIsABigTiffOutsideToolsRead) {
  PrintOptions options;
  options.bigtiff_bytes = 1000;  // a 1600 x 500 grey print is 800,000 bytes
  auto printed = print(*dir_ / "calibration",
                       R"({"view":"front","center":[75,20,10],"extent":[160,50],"mmPerPixel":0.1,"style":"ao"})",
                       *dir_ / "bigtiff", options);
  ASSERT_TRUE(printed.isOk()) << printed.status().message();
  EXPECT_EQ(printed->sidecar["image"]["bigtiff"], true) << printed->sidecar.dump();
  const fs::path tiff = *dir_ / "bigtiff" / kPrintTiff;
  std::ifstream in(tiff, std::ios::binary);
  std::array<unsigned char, 8> header{};
  in.read(reinterpret_cast<char*>(header.data()), header.size());
  EXPECT_EQ(header[0], 'I');
  EXPECT_EQ(header[2] | (header[3] << 8), 43) << "BigTIFF's version number";
  EXPECT_EQ(header[4] | (header[5] << 8), 8) << "BigTIFF's offset size";
  expectOutsideToolsReadTheFront(tiff);
  // Below the threshold (the other prints of this suite): classic TIFF, version 42.
  auto small = print(*dir_ / "calibration", R"({"view":"front","mmPerPixel":0.5,"style":"ao"})", *dir_ / "classic");
  ASSERT_TRUE(small.isOk()) << small.status().message();
  std::ifstream in2(*dir_ / "classic" / kPrintTiff, std::ios::binary);
  in2.read(reinterpret_cast<char*>(header.data()), header.size());
  EXPECT_EQ(header[2] | (header[3] << 8), 42);
  EXPECT_EQ(small->sidecar["image"]["bigtiff"], false);
}

TEST_F(PrintTest, sphereSectionIsAClosedCircleAndItsDiscHasThatArea) {
  constexpr double kH = 8.0;
  const auto& c = kCalibrationSphereCentre;
  const double x = c[0] + kH;
  const std::string request = R"({"view":"right","center":[)" + std::to_string(x) + "," + std::to_string(c[1]) + "," +
                              std::to_string(c[2]) + R"(],"extent":[44,44],"mmPerPixel":0.05,"style":"lambert",
      "sections":[{"point":[)" +
                              std::to_string(x) + R"(,0,0],"normal":[1,0,0]}]})";
  auto printed = print(*dir_ / "calibration", request, *dir_ / "sphere");
  ASSERT_TRUE(printed.isOk()) << printed.status().message();
  const double r = std::sqrt(kCalibrationSphereRadius * kCalibrationSphereRadius - kH * kH);
  // The SVG: one closed polygon; every point at radius r within the tessellation error plus the
  // 16-bit grid's quantization (its step is range / 65535, range ~ 160 mm: < 0.003 mm).
  const std::string svg = readText(*dir_ / "sphere" / sectionSvgName(0));
  const std::size_t polygon = svg.find("<polygon points=\"");
  ASSERT_NE(polygon, std::string::npos);
  EXPECT_EQ(svg.find("<polygon", polygon + 1), std::string::npos) << "one loop";
  EXPECT_EQ(svg.find("<polyline"), std::string::npos);
  std::istringstream points(svg.substr(polygon + 17, svg.find('"', polygon + 17) - polygon - 17));
  std::string pair;
  double worst = 0;
  std::size_t count = 0;
  // Plane coordinates: x along (0,0,-1), y along (0,1,0) from the plane point (x, 0, 0); the
  // circle's centre is at (-c.z, c.y) there (SVG writes -y).
  while (points >> pair) {
    const std::size_t comma = pair.find(',');
    const double u = std::stod(pair.substr(0, comma)), v = -std::stod(pair.substr(comma + 1));
    worst = std::max(worst, std::fabs(std::hypot(u + c[2], v - c[1]) - r));
    ++count;
  }
  EXPECT_GT(count, 200u);
  EXPECT_LT(worst, kSphereTessellationError + 0.004) << "radius " << r;
  // The TIFF: cut pixels are the tint and the outline; everything else is the sphere's shaded
  // surface, the block behind it, or paper. Count the pixels that are neither surface nor paper.
  const Image image = readImage(*dir_ / "sphere" / kPrintTiff);
  ASSERT_EQ(image.width, 880);
  const json sidecar = json::parse(readText(*dir_ / "sphere" / kPrintSidecar));
  EXPECT_EQ(sidecar["sections"][0]["closed"], 1);
  EXPECT_EQ(sidecar["sections"][0]["open"], 0);
  // The disc: the tint at the centre and the outline (the darkest value, below any lambert
  // shade), as one connected region grown from the centre.
  const std::uint16_t tint = image.at(440, 440);
  std::uint16_t outline_value = 255;
  for (int col = 0; col < image.width; ++col) outline_value = std::min(outline_value, image.at(col, 440));
  EXPECT_LT(outline_value, 40);
  std::vector<std::uint8_t> seen(std::size_t(image.width) * std::size_t(image.height), 0);
  std::vector<std::pair<int, int>> stack = {{440, 440}};
  std::size_t disc = 0;
  while (!stack.empty()) {
    const auto [col, row] = stack.back();
    stack.pop_back();
    if (col < 0 || row < 0 || col >= image.width || row >= image.height) continue;
    std::uint8_t& s = seen[std::size_t(row) * std::size_t(image.width) + std::size_t(col)];
    const std::uint16_t v = image.at(col, row);
    if (s != 0 || (v != tint && v != outline_value)) continue;
    s = 1;
    ++disc;
    stack.insert(stack.end(), {{col + 1, row}, {col - 1, row}, {col, row + 1}, {col, row - 1}});
  }
  const double area = double(disc) * 0.05 * 0.05;
  EXPECT_NEAR(area, std::numbers::pi * r * r, 0.01 * std::numbers::pi * r * r) << disc << " pixels";
}

// cutFace "hatch": inside the cut disc, the pixels on the 45-degree lines (col + row) mod 12 < 2
// are the outline's dark value and every other one the tint; outside the disc nothing changes.
TEST_F(PrintTest, aHatchedCutFaceHasDarkDiagonalLinesOverItsTint) {
  constexpr double kH = 8.0;
  const auto& c = kCalibrationSphereCentre;
  const double x = c[0] + kH;
  auto request = [&](const char* cut_face) {
    return R"({"view":"right","center":[)" + std::to_string(x) + "," + std::to_string(c[1]) + "," +
           std::to_string(c[2]) + R"(],"extent":[44,44],"mmPerPixel":0.05,"style":"lambert","cutFace":")" + cut_face +
           R"(","sections":[{"point":[)" + std::to_string(x) + R"(,0,0],"normal":[1,0,0]}]})";
  };
  ASSERT_TRUE(print(*dir_ / "calibration", request("hatch"), *dir_ / "hatch").isOk());
  ASSERT_TRUE(print(*dir_ / "calibration", request("tint"), *dir_ / "tint").isOk());
  const Image hatched = readImage(*dir_ / "hatch" / kPrintTiff);
  const Image tinted = readImage(*dir_ / "tint" / kPrintTiff);
  const std::uint16_t tint = tinted.at(440, 440);
  std::uint16_t dark = 255;
  for (int col = 0; col < tinted.width; ++col) dark = std::min(dark, tinted.at(col, 440));
  const double r = std::sqrt(kCalibrationSphereRadius * kCalibrationSphereRadius - kH * kH);
  const double inner = (r - 1.0) / 0.05;  // pixels: clear of the outline
  std::size_t lines = 0, tints = 0, outside_differ = 0;
  for (int row = 0; row < hatched.height; ++row) {
    for (int col = 0; col < hatched.width; ++col) {
      const double d = std::hypot(col + 0.5 - 440.0, row + 0.5 - 440.0);
      if (d < inner) {
        const bool on_line = (col + row) % 12 < 2;
        ASSERT_EQ(hatched.at(col, row), on_line ? dark : tint) << col << "," << row;
        (on_line ? lines : tints) += 1;
      } else if (d > inner + 60.0) {  // beyond the disc and its outline
        outside_differ += hatched.at(col, row) != tinted.at(col, row);
      }
    }
  }
  EXPECT_GT(lines, 1000u);
  EXPECT_NEAR(double(lines) / double(lines + tints), 2.0 / 12.0, 0.01);
  EXPECT_EQ(outside_differ, 0u);
}

// igea in ../shared/data is closed (ingest counts 0 boundary edges: the neck's cut is capped), so
// its base section is closed loops only — none invented open; the Stanford bunny is the open scan
// (223 boundary edges, the holes in its base, all below 6 % of its height): a plane through the
// base crosses the holes' rims and gives open polylines that end where the scan ends.
TEST_F(PrintTest, sectionsOfAClosedScanAreLoopsAndOfAnOpenScanOpenPolylines) {
  struct Case {
    const char* file;
    double fraction;  // of the height above the lowest vertex
    bool open;
  };
  for (const Case& c : {Case{"igea.ply", 0.02, false}, Case{"stanford-bunny.obj", 0.016, true}}) {
    const fs::path mesh = fs::path(PATINA_SOURCE_DIR) / "../shared/data" / c.file;
    ASSERT_TRUE(fs::exists(mesh)) << mesh << " is missing (../shared/data, see its README)";
    const fs::path model = *dir_ / (std::string(c.file) + ".model");
    ASSERT_TRUE(bake(mesh, R"({"units":"m","effects":{}})", model).isOk());
    auto surface = loadPrintSurface(model);
    ASSERT_TRUE(surface.isOk()) << surface.status().message();
    const double y = surface->lo[1] + c.fraction * (surface->hi[1] - surface->lo[1]);
    const std::string request = R"({"view":"bottom","mmPerPixel":1,"style":"normal","sections":[{"point":[0,)" +
                                std::to_string(y) + R"(,0],"normal":[0,-1,0]}]})";
    const fs::path out = *dir_ / (std::string(c.file) + ".print");
    auto printed = print(model, request, out);
    ASSERT_TRUE(printed.isOk()) << printed.status().message();
    const json sidecar = json::parse(readText(out / kPrintSidecar));
    const std::string svg = readText(out / sectionSvgName(0));
    if (c.open) {
      EXPECT_GE(sidecar["sections"][0]["open"].get<int>(), 1) << sidecar["sections"].dump();
      EXPECT_NE(svg.find("<polyline points=\""), std::string::npos);
    } else {
      EXPECT_EQ(sidecar["sections"][0]["open"], 0) << sidecar["sections"].dump();
      EXPECT_GE(sidecar["sections"][0]["closed"].get<int>(), 1);
      EXPECT_EQ(svg.find("<polyline"), std::string::npos);
    }
  }
}

TEST_F(PrintTest, aStyleWhoseAttributeTheVersionLacksIsRefusedNamingIt) {
  auto printed = print(*dir_ / "calibration", R"({"view":"front","mmPerPixel":1,"style":"color"})", *dir_ / "color");
  ASSERT_FALSE(printed.isOk());
  EXPECT_EQ(printed.status().code(), protocol::StatusCode::kFailedPrecondition);
  EXPECT_EQ(printed.status().message(),
            "print.style: color needs the model's color attribute, which this version does not have");
  EXPECT_FALSE(fs::exists(*dir_ / "color"));
}

TEST_F(PrintTest, aCancelledPrintLeavesNoFiles) {
  PrintOptions options;
  int polls = 0;
  options.cancelled = [&] { return ++polls > 3; };
  auto printed =
      print(*dir_ / "calibration", R"({"view":"front","mmPerPixel":0.05,"style":"ao"})", *dir_ / "cancelled", options);
  ASSERT_FALSE(printed.isOk());
  EXPECT_EQ(printed.status().message(), "print cancelled");
  for (const auto& entry : fs::directory_iterator(*dir_)) {
    EXPECT_EQ(entry.path().filename().string().find("cancelled"), std::string::npos) << entry.path();
  }
}

TEST_F(PrintTest, anOversizePrintIsRefusedNamingTheField) {
  auto printed = print(*dir_ / "calibration", R"({"view":"front","extent":[5000,10],"mmPerPixel":0.1,"style":"ao"})",
                       *dir_ / "huge");
  ASSERT_FALSE(printed.isOk());
  EXPECT_EQ(printed.status().message(), "print.extent: 50000 x 100 px at mmPerPixel 0.1 is more than 40000 px a side");
}

}  // namespace
}  // namespace patina::bake
