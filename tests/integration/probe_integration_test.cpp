// Issue 18 item 6 ("captured probes"): a real patina-server with a real patina-bake worker.
// Staff upload synthetic HDR sky probes (OpenEXR, written here with OpenImageIO) through
// PUT /api/models/{id}/probes/{name}; a bad one (a NaN pixel) is answered 400 naming the file and
// nothing is stored; the probes are listed and removed; a generated relief baked as a site with
// sky.probes "upload" publishes an index whose sky.probe steps carry the sun direction of the
// probe they use, recovered from its disc within 0.5 degrees.
#include <gtest/gtest.h>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <functional>
#include <numbers>

#include "generate/generate.h"
#include "server_harness.h"
#include "sun/sky_probe.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

using Dir = std::array<double, 3>;
constexpr double kPi = std::numbers::pi;

double dot(const Dir& a, const Dir& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

Dir fromElevationAzimuth(double elevation_deg, double azimuth_deg) {
  const double e = elevation_deg * kPi / 180, a = azimuth_deg * kPi / 180;
  return {std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e)};
}

// A 1024 x 512 probe (protocol/README.md "Sky probe files", north azimuth 0): a sky brighter
// towards the zenith, plus, when `sun` is given, a 0.6-degree-radius disc 2e4 times brighter
// (antialiased near it with 4 x 4 samples); `poison` puts a NaN in pixel (5, 3).
void writeProbe(const fs::path& file, const std::optional<Dir>& sun, bool poison = false) {
  const int width = 1024, height = 512;
  const double cos_disc = std::cos(0.6 * kPi / 180), cos_near = std::cos(3.0 * kPi / 180);
  std::vector<float> pixels(std::size_t(width) * height * 3);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      const Dir w = patina::bake::sun::probeDirection((c + 0.5) / width, (r + 0.5) / height, 0);
      double disc = 0;
      if (sun && dot(w, *sun) > cos_near) {
        int inside = 0;
        for (int i = 0; i < 4; ++i)
          for (int j = 0; j < 4; ++j)
            inside +=
                dot(patina::bake::sun::probeDirection((c + (i + 0.5) / 4) / width, (r + (j + 0.5) / 4) / height, 0),
                    *sun) > cos_disc;
        disc = 2.0e4 * inside / 16.0;
      }
      const double sky[3] = {0.6 + 0.3 * w[2], 0.7 + 0.3 * w[2], 1.0 + 0.4 * w[2]};
      for (int k = 0; k < 3; ++k) pixels[(std::size_t(r) * width + c) * 3 + k] = float(std::max(0.1, sky[k]) + disc);
    }
  if (poison) pixels[(std::size_t(3) * width + 5) * 3 + 1] = std::nanf("");
  auto out = OIIO::ImageOutput::create(file.string());
  ASSERT_TRUE(out) << OIIO::geterror();
  ASSERT_TRUE(out->open(file.string(), OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::HALF))) << out->geterror();
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data())) << out->geterror();
  ASSERT_TRUE(out->close());
}

// Regular files under `dir`, recursively (what the blob store holds of uploads).
std::size_t filesUnder(const fs::path& dir) {
  std::size_t n = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); ++it)
    n += it->is_regular_file();
  return n;
}

class ProbeIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto relief = patina::bake::generateMesh({"relief", 4000, 7});
    ASSERT_TRUE(relief.isOk()) << relief.status().toString();
    ASSERT_TRUE(patina::bake::writePly(*relief, files_.path() / "relief.ply").isOk());
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
    viewer_ = catalog.value()->createToken(patina::catalog::Role::kViewer, "test")->first;
    server_.start(dir_.path(), {"--workers", "1", "--worker-arg", "--poll-ms", "--worker-arg", "100"});
  }

  std::map<std::string, std::string> auth(const std::string& content_type = "",
                                          const std::string* token = nullptr) const {
    std::map<std::string, std::string> h = {{"Authorization", "Bearer " + (token ? *token : staff_)}};
    if (!content_type.empty()) h["Content-Type"] = content_type;
    return h;
  }
  HttpResult request(http::verb method, const std::string& target, const std::string& body = "",
                     const std::map<std::string, std::string>& headers = {}) {
    return httpRequest(server_.port(), method, target, body, headers);
  }
  std::string modelUrl(std::int64_t model) const { return "/api/models/" + std::to_string(model); }
  HttpResult putProbe(std::int64_t model, const std::string& name, const fs::path& file) {
    return request(http::verb::put, modelUrl(model) + "/probes/" + name, readFile(file), auth("image/x-exr"));
  }
  json probeList(std::int64_t model) {
    auto r = request(http::verb::get, modelUrl(model) + "/probes", "", auth());
    EXPECT_EQ(r.status, 200) << r.body;
    return r.json();
  }

  TempDir dir_{"probe-integration"};
  TempDir files_{"probe-files"};
  ServerProcess server_;
  std::string staff_, viewer_;
};

TEST_F(ProbeIntegrationTest, uploadedProbesAreCheckedListedAndLightTheSiteBake) {
  // Sunrise in Athens on 2004-08-01 is ~06:20, sunset ~20:20 (+03:00): 08:00 and 16:00 are day.
  const json scene = {{"version", 1},
                      {"kind", "site"},
                      {"units", "m"},
                      {"effects",
                       {{"sun",
                         {{"latitude", 37.9715},
                          {"longitude", 23.7267},
                          {"date", "2004-08-01"},
                          {"timeZone", "+03:00"},
                          {"steps", 6},
                          {"startTime", "06:00"},
                          {"endTime", "18:00"}}},
                        {"sky", {{"probes", "upload"}}}}}};
  auto created = request(http::verb::post, "/api/models", json{{"name", "site with probes"}, {"scene", scene}}.dump(),
                         auth("application/json"));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int64_t model = created.json()["id"];

  const Dir morning_sun = fromElevationAzimuth(35, 100);
  writeProbe(files_.path() / "morning.exr", morning_sun);
  writeProbe(files_.path() / "afternoon.exr", std::nullopt);
  writeProbe(files_.path() / "bad.exr", morning_sun, /*poison=*/true);

  auto morning = putProbe(model, "0800.exr", files_.path() / "morning.exr");
  ASSERT_EQ(morning.status, 201) << morning.body;
  EXPECT_EQ(morning.json()["probe"], (json{{"name", "0800.exr"}, {"time", "08:00"}, {"width", 1024}, {"height", 512}}));
  auto afternoon = putProbe(model, "16-00.exr", files_.path() / "afternoon.exr");
  ASSERT_EQ(afternoon.status, 201) << afternoon.body;

  // A NaN pixel: 400 naming the file and the pixel; nothing stored, nothing listed.
  const std::size_t stored = filesUnder(dir_.path() / "uploads");
  auto bad = putProbe(model, "1200.exr", files_.path() / "bad.exr");
  EXPECT_EQ(bad.status, 400) << bad.body;
  EXPECT_EQ(bad.json()["error"]["message"],
            "1200.exr: sky probe pixel (5, 3) channel 1 is NaN; radiance must be finite and >= 0")
      << bad.body;
  EXPECT_EQ(filesUnder(dir_.path() / "uploads"), stored);
  // Not an image at all, and a name that says no time: 400 too.
  auto garbage = request(http::verb::put, modelUrl(model) + "/probes/1300.exr", "not an image", auth("image/x-exr"));
  EXPECT_EQ(garbage.status, 400) << garbage.body;
  EXPECT_EQ(garbage.json()["error"]["message"].get<std::string>().rfind("1300.exr: not a readable image", 0), 0u)
      << garbage.body;
  auto unnamed = putProbe(model, "sky.exr", files_.path() / "afternoon.exr");
  EXPECT_EQ(unnamed.status, 400) << unnamed.body;
  EXPECT_EQ(filesUnder(dir_.path() / "uploads"), stored);
  // A second name for 08:00 is a conflict; viewers may not upload or list.
  EXPECT_EQ(putProbe(model, "08-00.exr", files_.path() / "afternoon.exr").status, 409);
  EXPECT_EQ(request(http::verb::put, modelUrl(model) + "/probes/1000.exr", readFile(files_.path() / "afternoon.exr"),
                    auth("image/x-exr", &viewer_))
                .status,
            403);
  EXPECT_EQ(request(http::verb::get, modelUrl(model) + "/probes", "", auth("", &viewer_)).status, 403);

  // Listed by time; one more uploaded and deleted again.
  ASSERT_EQ(putProbe(model, "1000.exr", files_.path() / "afternoon.exr").status, 201);
  json list = probeList(model);
  ASSERT_EQ(list["probes"].size(), 3u) << list.dump();
  EXPECT_EQ(list["probes"][0]["name"], "0800.exr");
  EXPECT_EQ(list["probes"][1]["name"], "1000.exr");
  EXPECT_EQ(list["probes"][2],
            (json{{"name", "16-00.exr"}, {"time", "16:00"}, {"sha256", afternoon.json()["upload"]["sha256"]}}));
  EXPECT_EQ(request(http::verb::delete_, modelUrl(model) + "/probes/1000.exr", "", auth()).status, 204);
  EXPECT_EQ(request(http::verb::delete_, modelUrl(model) + "/probes/1000.exr", "", auth()).status, 404);
  list = probeList(model);
  ASSERT_EQ(list["probes"].size(), 2u) << list.dump();

  // The mesh queues the bake; the job carries the probes with their times.
  auto mesh = request(http::verb::put, modelUrl(model) + "/mesh?filename=relief.ply",
                      readFile(files_.path() / "relief.ply"), auth("application/octet-stream"));
  ASSERT_EQ(mesh.status, 202) << mesh.body;
  json done = waitForJob(server_.port(), staff_, mesh.json()["job"], std::chrono::seconds(90));
  ASSERT_EQ(done["state"], "done") << done.dump();
  json sky_metrics;
  for (const json& s : done["stages"])
    if (s["name"] == "encodeSky") sky_metrics = s["metrics"];
  EXPECT_EQ(sky_metrics["probes"], 2) << done.dump();
  EXPECT_EQ(sky_metrics["probesWithSun"], 1) << done.dump();

  auto m = request(http::verb::get, modelUrl(model));
  ASSERT_EQ(m.status, 200) << m.body;
  auto index_res = request(http::verb::get, m.json()["index"].get<std::string>());
  ASSERT_EQ(index_res.status, 200);
  const json sky = index_res.json()["sky"];
  ASSERT_TRUE(sky.contains("clear")) << "the analytic sky stays for clients that do not read probes";
  const json& probe = sky["probe"];
  EXPECT_EQ(probe["source"], "upload");
  EXPECT_EQ(probe["files"], (json{"0800.exr", "16-00.exr"}));
  ASSERT_EQ(probe["steps"].size(), 6u) << probe.dump();
  // Steps at 07:00 09:00 11:00 use 08:00; 13:00 15:00 17:00 use 16:00.
  int with_sun = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    const json& step = probe["steps"][i];
    EXPECT_EQ(step["sh"].size(), 9u);
    if (i < 3) {
      EXPECT_EQ(step["probe"], "0800.exr") << i;
      ASSERT_TRUE(step["sun"].is_object()) << step.dump();
      Dir got{};
      for (std::size_t k = 0; k < 3; ++k) got[k] = step["sun"]["direction"][k];
      EXPECT_LT(std::acos(std::min(1.0, dot(got, morning_sun))) * 180 / kPi, 0.5) << step.dump();
      EXPECT_GT(step["sun"]["illuminance"].get<double>(), 0.0);
      ++with_sun;
    } else {
      EXPECT_EQ(step["probe"], "16-00.exr") << i;
      EXPECT_TRUE(step["sun"].is_null()) << step.dump();
    }
  }
  EXPECT_EQ(with_sun, 3);
}

}  // namespace
