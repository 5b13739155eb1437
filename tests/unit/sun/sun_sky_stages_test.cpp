// bakeSunShadows / encodeSky as stages and inside runBake: every node, coarse ones included,
// carries the kernel's mask for its vertices; the index lists `sunmask` with the schedule and
// the `sky` object; a scene without sun/sky runs neither stage and ships neither; uploaded
// probes light each step with the probe nearest in time (sky.probe); more than 256 steps
// continue in `sunmask1`, ...
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>

#include <OpenImageIO/imageio.h>
#include <draco/compression/decode.h>
#include <nlohmann/json.hpp>

#include "../lighting/analytic_meshes.h"
#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "lighting/dag_vertices.h"
#include "lighting/occlusion_transfer.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"
#include "raycast/ray_scene.h"
#include "stages/stages.h"
#include "sun/sky_probe.h"
#include "sun/sun_schedule.h"
#include "sun/sun_shadows.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

const VertexAttribute* findAttribute(const PatchNode& node, const std::string& name) {
  for (const VertexAttribute& a : node.attributes)
    if (a.name == name) return &a;
  return nullptr;
}

protocol::SunEffect athens(int steps) {
  protocol::SunEffect e;
  e.latitude = 37.9715;
  e.longitude = 23.7267;
  e.date = "2004-08-01";
  e.time_zone = "+03:00";
  e.steps = steps;
  return e;
}

TEST(SunStages, sunShadowsReachEveryNodeAndMatchTheKernel) {
  BakeInputs inputs;
  BakeState state;
  BakeObserver observer;
  state.inputs = &inputs;
  state.mesh = testing::relief(64);
  state.mesh.normals = lighting::areaWeightedNormals(state.mesh);
  HierarchyOptions options;
  options.max_cell_triangles = 2048;
  options.root_triangles = 512;
  auto dag = buildPatchDag(state.mesh, options);
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  state.dag = std::move(dag).value();
  ASSERT_GT(state.dag.nodes.size(), 3u);
  inputs.scene.sun = athens(40);

  const nlohmann::json metrics = bakeSunShadows(state, StageContext("bakeSunShadows", observer));
  EXPECT_EQ(metrics["steps"], 40);
  EXPECT_EQ(metrics["words"], 3);  // uint16 words
  EXPECT_EQ(metrics["stepsSunUp"], 40);

  const RayScene scene(state.mesh);
  const lighting::DagVertices points = lighting::collectDagVertices(state.dag, state.mesh);
  std::vector<sun::SunStepDirection> steps;
  for (const sun::SunStep& s : sun::sunSchedule(athens(40)).steps)
    steps.push_back({{float(s.direction[0]), float(s.direction[1]), float(s.direction[2])}, s.up});
  const auto expected = sun::computeSunMasks(scene, points.positions, points.normals, steps, 1);
  std::size_t lit = 0, bits = 0;
  int coarse = 0;
  for (const PatchNode& node : state.dag.nodes) {
    const VertexAttribute* m = findAttribute(node, "sunmask");
    ASSERT_NE(m, nullptr) << node.id;
    EXPECT_EQ(m->type, AttributeType::kUint16);
    EXPECT_EQ(m->components, 3);
    EXPECT_EQ(m->encoding["encoding"], "bitmask-uint16");
    EXPECT_EQ(m->encoding["schedule"]["times"].size(), 40u);
    ASSERT_EQ(m->data.size(), node.vertexCount() * 6);
    for (std::size_t i = 0; i < node.vertexCount(); ++i) {
      const std::uint32_t p = points.point_of_source[node.source_vertices[i]];
      for (int step = 0; step < 48; ++step) {
        // Step i: uint16 word i / 16, bit i % 16 (little-endian bytes).
        const std::uint8_t* b = m->data.data() + (i * 3 + std::size_t(step / 16)) * 2;
        const bool got = ((std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8) >> (step % 16)) & 1u;
        const bool want = step < 40 && ((expected[std::size_t(p) * 2 + std::size_t(step / 32)] >> (step % 32)) & 1u);
        ASSERT_EQ(got, want) << "node " << node.id << " vertex " << i << " step " << step;
        lit += got;
      }
      bits += 40;
    }
    coarse += node.level > 0;
  }
  EXPECT_GT(coarse, 0);
  // A relief in the sun: slopes facing away half the day, some cast shadows, never all lit.
  EXPECT_GT(lit, bits / 4);
  EXPECT_LT(lit, bits);
}

TEST(SunStages, stagesWithoutTheirEffectRefuse) {
  BakeInputs inputs;
  BakeState state;
  state.inputs = &inputs;
  BakeObserver observer;
  try {
    (void)bakeSunShadows(state, StageContext("bakeSunShadows", observer));
    FAIL() << "no throw";
  } catch (const StageError& e) {
    EXPECT_EQ(e.status().message(), "the scene has no sun effect");
  }
  try {
    (void)encodeSky(state, StageContext("encodeSky", observer));
    FAIL() << "no throw";
  } catch (const StageError& e) {
    EXPECT_EQ(e.status().message(), "the scene has no sky effect");
  }
}

TEST(SunStages, cancellationFailsTheSunStage) {
  BakeInputs inputs;
  BakeState state;
  state.inputs = &inputs;
  state.mesh = testing::relief(32);
  state.mesh.normals = lighting::areaWeightedNormals(state.mesh);
  auto dag = buildPatchDag(state.mesh, {});
  ASSERT_TRUE(dag.isOk()) << dag.status().message();
  state.dag = std::move(dag).value();
  inputs.scene.sun = athens(92);
  BakeObserver observer;
  observer.cancelled = [] { return true; };
  try {
    (void)bakeSunShadows(state, StageContext("bakeSunShadows", observer));
    FAIL() << "no throw";
  } catch (const StageError& e) {
    EXPECT_EQ(e.status().message(), "bake cancelled");
    EXPECT_EQ(e.status().code(), protocol::StatusCode::kFailedPrecondition);
  }
  for (const PatchNode& node : state.dag.nodes) EXPECT_EQ(findAttribute(node, "sunmask"), nullptr);
}

TEST(SunStages, skyWithoutSunIsOvercastOnly) {
  BakeInputs inputs;
  BakeState state;
  state.inputs = &inputs;
  BakeObserver observer;
  inputs.scene.sky = protocol::SkyEffect{};
  const nlohmann::json metrics = encodeSky(state, StageContext("encodeSky", observer));
  EXPECT_EQ(metrics["clearSky"], false);
  const nlohmann::json& sky = state.index_extensions["sky"];
  EXPECT_FALSE(sky.contains("clear"));
  EXPECT_EQ(sky["overcast"]["sh"].size(), 9u);
  EXPECT_NEAR(sky["overcast"]["sh"][0][0].get<double>(), 2 * std::sqrt(M_PI) / 3, 1e-6);
}

class SunPipelineTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_sun_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto generated = generateMesh({"relief", 8000, 3});
    ASSERT_TRUE(generated.isOk()) << generated.status().message();
    ASSERT_TRUE(writePly(*generated, dir_ / "relief.ply").isOk());
  }
  void TearDown() override { fs::remove_all(dir_); }

  BakeInputs inputs(const std::string& scene_json) {
    BakeInputs in;
    in.mesh = dir_ / "relief.ply";
    in.out = dir_ / "model.sqlite";
    auto scene = protocol::parseScene(scene_json);
    EXPECT_TRUE(scene.isOk()) << scene.status().message();
    if (scene.isOk()) in.scene = *scene;
    return in;
  }

  nlohmann::json index() {
    auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
    EXPECT_TRUE(file.isOk()) << file.status().message();
    return nlohmann::json::parse((*file)->indexJson());
  }

  fs::path dir_;
};

std::vector<std::string> stageNames(const std::vector<StageReport>& reports) {
  std::vector<std::string> names;
  names.reserve(reports.size());
  for (const StageReport& r : reports) names.push_back(r.name);
  return names;
}

TEST_F(SunPipelineTest, siteSceneShipsSunmaskAndSkyThatDecode) {
  auto reports = runBake(inputs(R"({"version":1,"kind":"site","units":"m","effects":{
      "shOcclusion":{"rays":8},
      "sun":{"latitude":37.9715,"longitude":23.7267,"date":"2004-08-01","timeZone":"+03:00","steps":92},
      "sky":{"or":{"model":"analytic","turbidity":3}}}})"),
                         {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  EXPECT_EQ(stageNames(*reports),
            (std::vector<std::string>{"ingest", "buildHierarchy", "bakeShOcclusion", "bakeSunShadows", "encodeSky",
                                      "encodePatches", "publish"}));
  const nlohmann::json idx = index();
  const nlohmann::json* entry = nullptr;
  for (const auto& a : idx["attributes"])
    if (a["name"] == "sunmask") entry = &a;
  ASSERT_NE(entry, nullptr);
  EXPECT_EQ((*entry)["type"], "uint16");
  EXPECT_EQ((*entry)["components"], 6);
  EXPECT_EQ((*entry)["steps"], 92);
  EXPECT_EQ((*entry)["schedule"]["directions"].size(), 92u);
  EXPECT_EQ((*entry)["schedule"]["times"][0].get<std::string>().substr(0, 11), "2004-08-01T");
  ASSERT_TRUE(idx.contains("sky"));
  EXPECT_EQ(idx["sky"]["clear"]["steps"].size(), 92u);
  EXPECT_EQ(idx["sky"]["clear"]["steps"][46]["sh"].size(), 9u);
  EXPECT_GT(idx["sky"]["clear"]["steps"][46]["sh"][0][2].get<double>(), 0.0);

  // The mask decodes from a real chunk with Google's decoder; high bits of word 5 are 0.
  const int id = (*entry)["dracoId"];
  auto file = catalog::ModelFile::open(dir_ / "model.sqlite");
  ASSERT_TRUE(file.isOk());
  std::size_t points = 0, lit = 0;
  for (const auto& node : idx["nodes"]) {
    auto chunk = (*file)->chunk(node["id"].get<std::int64_t>());
    ASSERT_TRUE(chunk.isOk());
    for (const auto& patch : node["patches"]) {
      draco::DecoderBuffer buffer;
      buffer.Init(reinterpret_cast<const char*>(chunk->bytes->data()) + patch["offset"].get<std::size_t>(),
                  patch["size"].get<std::size_t>());
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      ASSERT_TRUE(decoded.ok());
      const draco::PointAttribute* a = decoded.value()->GetAttributeByUniqueId(std::uint32_t(id));
      ASSERT_NE(a, nullptr);
      ASSERT_EQ(a->num_components(), 6);
      for (draco::PointIndex i(0); i < decoded.value()->num_points(); ++i) {
        std::uint16_t w[6] = {};
        a->GetMappedValue(i, w);
        ASSERT_EQ(w[5] >> (92 - 80), 0);
        for (const std::uint16_t v : w) lit += std::size_t(std::popcount(v));
        ++points;
      }
    }
  }
  EXPECT_GT(points, 0u);
  EXPECT_GT(lit, points * 92 / 4);
}

TEST_F(SunPipelineTest, sceneWithoutSunOrSkyRunsNeitherAndShipsNeither) {
  const auto in = inputs(R"({"version":1,"kind":"site","units":"m","effects":{"shOcclusion":{"rays":4}}})");
  const auto plan = planStages(in.scene);
  EXPECT_EQ(std::count(plan.begin(), plan.end(), "bakeSunShadows"), 0);
  EXPECT_EQ(std::count(plan.begin(), plan.end(), "encodeSky"), 0);
  auto reports = runBake(in, {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  const nlohmann::json idx = index();
  for (const auto& a : idx["attributes"])
    EXPECT_EQ(a["name"].get<std::string>().rfind("sunmask", 0), std::string::npos);
  EXPECT_FALSE(idx.contains("sky"));
  EXPECT_EQ(idx.dump().find("sunmask"), std::string::npos);
}

// Issue 18 item 6: sky.probes "upload" needs the sun's steps and the probes themselves.
TEST_F(SunPipelineTest, uploadedProbesNeedTheSunAndTheProbes) {
  auto no_sun = runBake(inputs(R"({"version":1,"kind":"site","units":"m","effects":{
      "sky":{"probes":"upload","or":{"model":"analytic","turbidity":3}}}})"),
                        {});
  ASSERT_FALSE(no_sun.isOk());
  EXPECT_EQ(no_sun.status().code(), protocol::StatusCode::kInvalidArgument);
  EXPECT_EQ(no_sun.status().message(),
            "encodeSky: scene.effects.sky.probes: \"upload\" needs effects.sun (its steps are the times the probes "
            "are chosen for, its northAzimuthDeg orients them)");
  auto no_probes = runBake(inputs(R"({"version":1,"kind":"site","units":"m","effects":{
      "sun":{"latitude":37.97,"longitude":23.73,"date":"2004-08-01","timeZone":"+03:00","steps":4},
      "sky":{"probes":"upload"}}})"),
                           {});
  ASSERT_FALSE(no_probes.isOk());
  EXPECT_EQ(no_probes.status().code(), protocol::StatusCode::kFailedPrecondition);
  EXPECT_EQ(no_probes.status().message(),
            "encodeSky: scene.effects.sky.probes: \"upload\", but the bake has no sky probes (upload them: PUT "
            "/api/models/{id}/probes/{name}; offline: patina-bake bake --probes DIR)");
  EXPECT_FALSE(fs::exists(dir_ / "model.sqlite"));
}

// A W x W/2 latitude-longitude probe (sky_probe.h's frame): a uniform grey sky of radiance
// `sky`, plus a 0.6-degree-radius disc of radiance `sun` towards `sun_dir` when `sun` > 0
// (pixels near it antialiased with 4 x 4 samples).
void writeProbe(const fs::path& file, int width, double north, double sky, double sun,
                const std::array<double, 3>& sun_dir) {
  const int height = width / 2;
  const double cos_disc = std::cos(0.6 * std::numbers::pi / 180), cos_near = std::cos(3.0 * std::numbers::pi / 180);
  auto dot = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  std::vector<float> pixels(std::size_t(width) * std::size_t(height) * 3);
  for (int r = 0; r < height; ++r)
    for (int c = 0; c < width; ++c) {
      double l = sky;
      if (sun > 0 && dot(sun::probeDirection((c + 0.5) / width, (r + 0.5) / height, north), sun_dir) > cos_near) {
        int inside = 0;
        for (int i = 0; i < 4; ++i)
          for (int j = 0; j < 4; ++j)
            inside += dot(sun::probeDirection((c + (i + 0.5) / 4) / width, (r + (j + 0.5) / 4) / height, north),
                          sun_dir) > cos_disc;
        l += sun * inside / 16.0;
      }
      for (int k = 0; k < 3; ++k)
        pixels[(std::size_t(r) * std::size_t(width) + std::size_t(c)) * 3 + std::size_t(k)] = float(l);
    }
  auto out = OIIO::ImageOutput::create(file.string());
  ASSERT_TRUE(out) << OIIO::geterror();
  ASSERT_TRUE(out->open(file.string(), OIIO::ImageSpec(width, height, 3, OIIO::TypeDesc::FLOAT))) << out->geterror();
  ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data())) << out->geterror();
  ASSERT_TRUE(out->close());
}

// Issue 18 item 6: each sun step gets the probe nearest in time; its disc is the step's sun
// (direction within 0.5 deg), the rest its SH, both scaled by sky.probeScale; `clear` stays.
TEST_F(SunPipelineTest, uploadedProbesLightEachStepWithTheProbeNearestInTime) {
  const double north = 30, scale = 0.5;
  const double e = 40 * std::numbers::pi / 180, a = (120 + north) * std::numbers::pi / 180;
  const std::array<double, 3> sun_dir{std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e)};
  const fs::path probes = dir_ / "probes";
  fs::create_directories(probes);
  writeProbe(probes / "morning.exr", 1024, north, 2.0, 2.0e4, sun_dir);
  writeProbe(probes / "afternoon.exr", 256, north, 1.0, 0.0, sun_dir);
  std::ofstream(probes / "probes.json")
      << R"({"probes":[{"file":"afternoon.exr","time":"16:00"},{"file":"morning.exr","time":"08:00"}]})";
  BakeInputs in = inputs(R"({"version":1,"kind":"site","units":"m","effects":{
      "sun":{"latitude":37.97,"longitude":23.73,"date":"2004-08-01","timeZone":"+03:00","steps":6,
             "northAzimuthDeg":30,"startTime":"06:00","endTime":"18:00"},
      "sky":{"probes":"upload","probeScale":0.5}}})");
  in.files["probes"] = probes;
  auto reports = runBake(in, {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  const nlohmann::json idx = index();
  ASSERT_TRUE(idx["sky"].contains("clear"));
  EXPECT_EQ(idx["sky"]["clear"]["steps"].size(), 6u);
  const nlohmann::json& probe = idx["sky"]["probe"];
  EXPECT_EQ(probe["source"], "upload");
  EXPECT_EQ(probe["files"], nlohmann::json({"morning.exr", "afternoon.exr"}));
  EXPECT_EQ(probe["times"], nlohmann::json({"08:00", "16:00"}));
  EXPECT_EQ(probe["probeScale"], scale);
  ASSERT_EQ(probe["steps"].size(), 6u);
  // Steps at 07:00, 09:00, 11:00 | 13:00, 15:00, 17:00: 12:00 is the midpoint of the probes.
  const double two_sqrt_pi = 2 * std::sqrt(std::numbers::pi);
  for (std::size_t i = 0; i < 6; ++i) {
    const nlohmann::json& step = probe["steps"][i];
    EXPECT_EQ(step["time"], idx["sky"]["clear"]["steps"][i]["time"]);
    const bool morning = i < 3;
    EXPECT_EQ(step["probe"], morning ? "morning.exr" : "afternoon.exr") << i;
    EXPECT_EQ(step["probeTime"], morning ? "08:00" : "16:00");
    ASSERT_EQ(step["sh"].size(), 9u);
    // A uniform sky L projects to L00 = 2 sqrt(pi) L, the rest 0 (the disc removed from it).
    EXPECT_NEAR(step["sh"][0][1].get<double>(), scale * (morning ? 2.0 : 1.0) * two_sqrt_pi, 2e-3) << i;
    for (std::size_t j = 1; j < 9; ++j) EXPECT_NEAR(step["sh"][j][0].get<double>(), 0.0, 2e-3) << i << " " << j;
    if (!morning) {
      EXPECT_TRUE(step["sun"].is_null());
      EXPECT_EQ(step["sunNote"], "no pixel brighter than 100 x the median luminance");
      continue;
    }
    ASSERT_TRUE(step["sun"].is_object()) << step.dump();
    std::array<double, 3> got{};
    for (std::size_t k = 0; k < 3; ++k) got[k] = step["sun"]["direction"][k];
    const double d = got[0] * sun_dir[0] + got[1] * sun_dir[1] + got[2] * sun_dir[2];
    EXPECT_LT(std::acos(std::min(1.0, d)) * 180 / std::numbers::pi, 0.5);
    // Irradiance: scale x L_sun x the disc's solid angle, grey, illuminance its luminance.
    const double want = scale * 2.0e4 * 2 * std::numbers::pi * (1 - std::cos(0.6 * std::numbers::pi / 180));
    for (std::size_t k = 0; k < 3; ++k) EXPECT_NEAR(step["sun"]["irradiance"][k].get<double>(), want, 0.03 * want);
    EXPECT_NEAR(step["sun"]["illuminance"].get<double>(), step["sun"]["irradiance"][1].get<double>(), 1e-3 * want);
  }
  const StageReport* sky_report = nullptr;
  for (const StageReport& r : *reports)
    if (r.name == "encodeSky") sky_report = &r;
  ASSERT_NE(sky_report, nullptr);
  EXPECT_EQ(sky_report->metrics["probes"], 2);
  EXPECT_EQ(sky_report->metrics["probesWithSun"], 1);
}

// A probe the reader refuses fails the bake naming the file (the server refuses it earlier).
TEST_F(SunPipelineTest, aBadProbeFileFailsTheBakeNamingIt) {
  const fs::path probes = dir_ / "probes";
  fs::create_directories(probes);
  std::ofstream(probes / "noon.exr") << "not an image";
  std::ofstream(probes / "probes.json") << R"({"probes":[{"file":"noon.exr","time":"12:00"}]})";
  BakeInputs in = inputs(R"({"version":1,"kind":"site","units":"m","effects":{
      "sun":{"steps":2},"sky":{"probes":"upload"}}})");
  in.files["probes"] = probes;
  auto reports = runBake(in, {});
  ASSERT_FALSE(reports.isOk());
  EXPECT_EQ(
      reports.status().message().rfind("encodeSky: " + (probes / "noon.exr").string() + ": not a readable image", 0),
      0u)
      << reports.status().message();
}

TEST_F(SunPipelineTest, moreThan256StepsContinueInSunmask1And2) {
  auto reports = runBake(inputs(R"({"version":1,"kind":"site","units":"m","effects":{
      "sun":{"latitude":43.72,"longitude":10.40,"date":"2024-06-20","timeZone":"+02:00","steps":600}}})"),
                         {});
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  std::map<std::string, nlohmann::json> by_name;
  const nlohmann::json idx = index();
  for (const auto& a : idx["attributes"]) by_name[a["name"].get<std::string>()] = a;
  ASSERT_TRUE(by_name.count("sunmask"));
  ASSERT_TRUE(by_name.count("sunmask1"));
  ASSERT_TRUE(by_name.count("sunmask2"));
  EXPECT_FALSE(by_name.count("sunmask3"));
  EXPECT_EQ(by_name["sunmask"]["components"], 16);
  EXPECT_EQ(by_name["sunmask"]["stepCount"], 256);
  EXPECT_TRUE(by_name["sunmask"].contains("schedule"));
  EXPECT_EQ(by_name["sunmask1"]["components"], 16);
  EXPECT_EQ(by_name["sunmask1"]["firstStep"], 256);
  EXPECT_EQ(by_name["sunmask2"]["components"], 6);
  EXPECT_EQ(by_name["sunmask2"]["firstStep"], 512);
  EXPECT_EQ(by_name["sunmask2"]["stepCount"], 88);
  EXPECT_FALSE(by_name["sunmask2"].contains("schedule"));
}

}  // namespace
}  // namespace patina::bake
