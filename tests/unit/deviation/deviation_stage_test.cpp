// bakeDeviation inside runBake (issue 15 item 2): real bakes of a reference and a model, the
// published `deviation` attribute decoded from every patch of every node of the model file.
//  - a smooth generated relief and the same relief with a 0.5 mm bump of radius 10 mm: the bump
//    centre reads 0.5 mm within 2 %, every vertex outside the bump within one quantization step;
//  - ICP on igea (../shared/data) moved by 2 degrees and 3 mm recovers the motion within
//    0.01 degrees / 0.01 mm;
//  - a pair without overlap fails the bake naming why; a scene without the effect ships no
//    attribute; a missing reference file fails naming it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <numbers>

#include <draco/compression/decode.h>
#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "ingest/ingest.h"
#include "parallel_for.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kBumpHeight = 0.5;  // mm
constexpr double kBumpRadius = 10.0;
constexpr double kCentreX = 20.0, kCentreY = -15.0;

// A smooth carved slab, 200 x 200 mm, ~1 mm vertex spacing: curvature radii are far above the
// bump's height, so the closest reference point to the bump's apex is straight below it.
double reliefHeight(double x, double y) {
  return 6.0 * std::sin(x / 23.0) * std::cos(y / 31.0) + 2.5 * std::sin((x + 2.0 * y) / 17.0);
}
std::array<double, 3> reliefNormal(double x, double y) {
  const double dx = 6.0 / 23.0 * std::cos(x / 23.0) * std::cos(y / 31.0) + 2.5 / 17.0 * std::cos((x + 2.0 * y) / 17.0);
  const double dy = -6.0 / 31.0 * std::sin(x / 23.0) * std::sin(y / 31.0) + 5.0 / 17.0 * std::cos((x + 2.0 * y) / 17.0);
  const double length = std::sqrt(dx * dx + dy * dy + 1.0);
  return {-dx / length, -dy / length, 1.0 / length};
}

// A raised cosine: height at the centre, 0 with zero slope at the radius.
double bump(double r) {
  return r >= kBumpRadius ? 0.0 : kBumpHeight * 0.5 * (1.0 + std::cos(std::numbers::pi * r / kBumpRadius));
}

Mesh smoothRelief(bool with_bump) {
  const int n = 201;  // vertices per side, 1 mm apart
  Mesh mesh;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = -100.0 + i, y = -100.0 + j;
      std::array<double, 3> p = {x, y, reliefHeight(x, y)};
      if (with_bump) {
        const double h = bump(std::hypot(x - kCentreX, y - kCentreY));
        const auto normal = reliefNormal(x, y);
        for (int k = 0; k < 3; ++k) p[k] += h * normal[k];
      }
      mesh.positions.push_back({float(p[0]), float(p[1]), float(p[2])});
    }
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const auto a = std::uint32_t(j * n + i), b = a + 1, c = a + std::uint32_t(n), d = c + 1;
      mesh.triangles.push_back({a, b, d});
      mesh.triangles.push_back({a, d, c});
    }
  }
  return mesh;
}

// A rigid motion: rotation by `degrees` about `axis` through the origin, then `translation`.
struct Motion {
  std::array<double, 9> r{};
  std::array<double, 3> t{};
};
Motion motion(std::array<double, 3> axis, double degrees, std::array<double, 3> translation) {
  const double length = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
  for (double& a : axis) a /= length;
  const double angle = degrees * std::numbers::pi / 180.0, c = std::cos(angle), s = std::sin(angle), v = 1 - c;
  const auto& k = axis;
  return {{c + k[0] * k[0] * v, k[0] * k[1] * v - k[2] * s, k[0] * k[2] * v + k[1] * s, k[1] * k[0] * v + k[2] * s,
           c + k[1] * k[1] * v, k[1] * k[2] * v - k[0] * s, k[2] * k[0] * v - k[1] * s, k[2] * k[1] * v + k[0] * s,
           c + k[2] * k[2] * v},
          translation};
}
Mesh moved(Mesh mesh, const Motion& m) {
  for (Vec3f& p : mesh.positions) {
    const std::array<double, 3> x = {mesh.origin[0] + p[0], mesh.origin[1] + p[1], mesh.origin[2] + p[2]};
    for (int i = 0; i < 3; ++i) {
      p[i] = float(m.r[i * 3] * x[0] + m.r[i * 3 + 1] * x[1] + m.r[i * 3 + 2] * x[2] + m.t[i] - mesh.origin[i]);
    }
  }
  mesh.normals.clear();
  return mesh;
}

// One decoded vertex of the published model: its position and its `deviation` value.
struct Sample {
  std::array<float, 3> position;
  std::int16_t q;
};

class DeviationStageTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_deviation_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  protocol::StatusOr<std::vector<StageReport>> bake(const Mesh& mesh, const std::string& name,
                                                    const std::string& scene_json,
                                                    std::optional<fs::path> reference = std::nullopt,
                                                    int position_bits = 16) {
    EXPECT_TRUE(writePly(mesh, dir_ / (name + ".ply")).isOk());
    BakeInputs in;
    in.mesh = dir_ / (name + ".ply");
    in.out = dir_ / (name + ".sqlite");
    if (reference) in.files["reference"] = *reference;
    auto scene = protocol::parseScene(scene_json);
    EXPECT_TRUE(scene.isOk()) << scene.status().message();
    in.scene = *scene;
    BakeSettings settings;
    settings.position_bits = position_bits;
    return runBake(in, {}, settings);
  }

  // Every vertex of every patch of every node, with the index's `deviation` entry.
  std::vector<Sample> decodeDeviation(const std::string& name, json& entry) {
    std::vector<Sample> out;
    auto file = catalog::ModelFile::open(dir_ / (name + ".sqlite"));
    EXPECT_TRUE(file.isOk()) << file.status().message();
    if (!file.isOk()) return out;
    const json index = json::parse((*file)->indexJson());
    for (const auto& a : index["attributes"])
      if (a["name"] == "deviation") entry = a;
    EXPECT_TRUE(entry.is_object()) << "no deviation attribute in " << index["attributes"].dump();
    if (!entry.is_object()) return out;
    const int id = entry["dracoId"];
    for (const auto& node : index["nodes"]) {
      auto chunk = (*file)->chunk(node["id"].get<std::int64_t>());
      EXPECT_TRUE(chunk.isOk());
      for (const auto& patch : node["patches"]) {
        draco::DecoderBuffer buffer;
        buffer.Init(chunk->bytes->data() + patch["offset"].get<std::size_t>(), patch["size"].get<std::size_t>());
        draco::Decoder decoder;
        auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
        EXPECT_TRUE(decoded.ok());
        if (!decoded.ok()) continue;
        const draco::Mesh& mesh = *decoded.value();
        const draco::PointAttribute* position = mesh.GetNamedAttribute(draco::GeometryAttribute::POSITION);
        const draco::PointAttribute* deviation = mesh.GetAttributeByUniqueId(static_cast<std::uint32_t>(id));
        EXPECT_NE(deviation, nullptr);
        if (deviation == nullptr) continue;
        for (draco::PointIndex i(0); i < mesh.num_points(); ++i) {
          Sample s{};
          position->GetMappedValue(i, s.position.data());
          deviation->GetMappedValue(i, &s.q);
          out.push_back(s);
        }
      }
    }
    return out;
  }

  fs::path dir_;
};

const StageReport* report(const std::vector<StageReport>& reports, const std::string& name) {
  for (const StageReport& r : reports)
    if (r.name == name) return &r;
  return nullptr;
}

TEST_F(DeviationStageTest, bumpCentreReadsItsHeightAndElsewhereIsWithinOneQuantizationStep) {
  // The reference at 24-bit positions (1.2e-5 mm over 200 mm), so its published surface is
  // finer than the deviation's own step (1 mm / 32767 = 3.1e-5 mm).
  auto reference = bake(smoothRelief(false), "reference", R"({"effects":{}})", std::nullopt, 24);
  ASSERT_TRUE(reference.isOk()) << reference.status().message();
  auto reports =
      bake(smoothRelief(true), "bumped", R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})",
           dir_ / "reference.sqlite");
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  const StageReport* stage = report(*reports, "bakeDeviation");
  ASSERT_NE(stage, nullptr);
  EXPECT_EQ(stage->metrics["noMatchFraction"], 0.0);
  EXPECT_EQ(stage->metrics["referenceTriangles"], 80000);

  json entry;
  const std::vector<Sample> samples = decodeDeviation("bumped", entry);
  ASSERT_FALSE(samples.empty());
  EXPECT_EQ(entry["type"], "int16");
  EXPECT_EQ(entry["encoding"], "snorm16");
  EXPECT_EQ(entry["noMatch"], -32768);
  EXPECT_EQ(entry["units"], "mm");
  const double step = entry["scale"];
  EXPECT_DOUBLE_EQ(step, 1.0 / 32767.0);
  EXPECT_NEAR(entry["range"][1].get<double>(), kBumpHeight, 0.02 * kBumpHeight);

  // The apex: the decoded vertex nearest the bump centre in plan (the grid vertex there, moved
  // along the slanted normal by the bump); every node that has it must read 0.5 mm.
  const Sample* apex = &samples[0];
  auto plan = [](const Sample& s) { return std::hypot(s.position[0] - kCentreX, s.position[1] - kCentreY); };
  for (const Sample& s : samples)
    if (plan(s) < plan(*apex)) apex = &s;
  ASSERT_LT(plan(*apex), 0.5);
  std::size_t outside = 0, apex_copies = 0;
  std::map<std::array<float, 3>, std::int16_t> value_at;
  for (const Sample& s : samples) {
    if (s.position == apex->position) {
      ++apex_copies;
      EXPECT_NEAR(s.q * step, kBumpHeight, 0.02 * kBumpHeight);
    }
    if (plan(s) > kBumpRadius + 1.0) {  // beyond the bump, with a margin for the normal's slant
      ++outside;
      ASSERT_LE(std::abs(s.q), 1) << "at " << s.position[0] << ", " << s.position[1] << ": " << s.q * step << " mm";
    }
    // Coarse and fine nodes agree on a shared vertex.
    auto [it, inserted] = value_at.emplace(s.position, s.q);
    if (!inserted) ASSERT_EQ(it->second, s.q);
  }
  EXPECT_GE(apex_copies, 1u);
  std::cout << "apex " << apex->q * step << " mm in " << apex_copies << " nodes, " << outside
            << " vertex copies outside the bump\n";
  EXPECT_GT(outside, 30000u);
}

TEST_F(DeviationStageTest, icpRecoversAKnownMotionOfIgea) {
  const fs::path igea = fs::path(PATINA_SOURCE_DIR) / "../shared/data/igea.ply";
  ASSERT_TRUE(fs::exists(igea)) << igea << " is missing (../shared/data, see its README)";
  auto ingested = ingestMesh(igea);
  ASSERT_TRUE(ingested.isOk()) << ingested.status().message();
  const Mesh& scan = ingested->mesh;
  // igea's coordinates are in metres (a 10 cm head): 2 degrees about a skew axis, 3 mm.
  const Motion applied = motion({1.0, 2.0, 3.0}, 2.0, {0.003 * 0.6, -0.003 * 0.8, 0.0});
  auto reference = bake(scan, "igea", R"({"units":"m","effects":{}})");
  ASSERT_TRUE(reference.isOk()) << reference.status().message();
  auto reports =
      bake(moved(scan, applied), "igea-moved",
           R"({"units":"m","effects":{"deviation":{"reference":{"model":1},"maxDistance":0.001,"align":"icp"}}})",
           dir_ / "igea.sqlite");
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  const StageReport* stage = report(*reports, "bakeDeviation");
  ASSERT_NE(stage, nullptr);
  const json& icp = stage->metrics["icp"];
  ASSERT_TRUE(icp.is_object()) << stage->metrics.dump();
  EXPECT_GT(icp["iterations"].get<int>(), 1);
  EXPECT_LT(icp["rmsResidual"].get<double>(), 1e-5);  // 0.01 mm
  // recovered (model -> reference) after applied (reference -> model) must be the identity.
  const json& m = icp["transform"];
  std::array<double, 9> r{};
  std::array<double, 3> t{};
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      for (int k = 0; k < 3; ++k) r[i * 3 + j] += m[i * 4 + k].get<double>() * applied.r[k * 3 + j];
      t[i] += m[i * 4 + j].get<double>() * applied.t[j];
    }
    t[i] += m[i * 4 + 3].get<double>();
  }
  const double residual_degrees =
      std::acos(std::clamp((r[0] + r[4] + r[8] - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  EXPECT_LT(residual_degrees, 0.01);
  EXPECT_LT(std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]), 1e-5);  // 0.01 mm
  EXPECT_NEAR(icp["rotationDeg"].get<double>(), 2.0, 0.01);
  // Registered, the copy lies on the reference: every vertex matched, near zero.
  EXPECT_EQ(stage->metrics["noMatchFraction"], 0.0);
  EXPECT_LT(stage->metrics["rms"].get<double>(), 1e-5);
}

TEST_F(DeviationStageTest, aPairWithoutOverlapFailsNamingWhy) {
  Mesh mesh = smoothRelief(false);
  ASSERT_TRUE(bake(mesh, "reference", R"({"effects":{}})").isOk());
  const Mesh far = moved(mesh, motion({0, 0, 1}, 0, {500.0, 0, 0}));
  auto measured = bake(far, "far", R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})",
                       dir_ / "reference.sqlite");
  ASSERT_FALSE(measured.isOk());
  EXPECT_EQ(measured.status().code(), protocol::StatusCode::kFailedPrecondition);
  EXPECT_EQ(measured.status().message(),
            "bakeDeviation: no overlap: none of the 40401 vertices lies within maxDistance 1 of the reference "
            "reference.sqlite");
  auto aligned =
      bake(far, "far", R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1,"align":"icp"}}})",
           dir_ / "reference.sqlite");
  ASSERT_FALSE(aligned.isOk());
  EXPECT_EQ(aligned.status().message(),
            "bakeDeviation: align icp: no overlap: 0 of 40401 model points lie within 28.3346 of the reference (at "
            "least 404 needed)");
  EXPECT_FALSE(fs::exists(dir_ / "far.sqlite"));
}

TEST_F(DeviationStageTest, aMissingReferenceFileFailsNamingIt) {
  auto measured = bake(smoothRelief(false), "model",
                       R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})", dir_ / "none.sqlite");
  ASSERT_FALSE(measured.isOk());
  EXPECT_EQ(measured.status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(measured.status().message(),
            "bakeDeviation: reference " + (dir_ / "none.sqlite").string() + ": no such model file");
  auto without =
      bake(smoothRelief(false), "model", R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})");
  ASSERT_FALSE(without.isOk());
  EXPECT_EQ(without.status().message(),
            "bakeDeviation: scene.effects.deviation: no reference file (patina-bake bake --reference F, or the "
            "job's inputs.reference)");
}

TEST_F(DeviationStageTest, anExceptionOnAWorkerThreadOfTheStageFailsTheBakeWithItsMessage) {
  Mesh mesh = smoothRelief(false);
  ASSERT_TRUE(bake(mesh, "reference", R"({"effects":{}})").isOk());
  ASSERT_TRUE(writePly(moved(mesh, motion({0, 0, 1}, 1, {0.5, 0, 0})), dir_ / "model.ply").isOk());
  BakeInputs in;
  in.mesh = dir_ / "model.ply";
  in.out = dir_ / "model.sqlite";
  in.files["reference"] = dir_ / "reference.sqlite";
  in.scene =
      *protocol::parseScene(R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1,"align":"icp"}}})");
  BakeSettings settings;
  settings.threads = 2;
  bool armed = false;
  BakeObserver observer;
  // ICP reports progress after each iteration: the next iteration's loop starts a worker thread.
  observer.on_progress = [&](std::string_view name, double) {
    if (name == "bakeDeviation" && !armed) {
      armed = true;
      failNextWorkerForTesting("worker thread of bakeDeviation failed");
    }
  };
  auto result = runBake(in, observer, settings);
  failNextWorkerForTesting("");
  ASSERT_TRUE(armed);
  ASSERT_FALSE(result.isOk());
  EXPECT_EQ(result.status().code(), protocol::StatusCode::kInternal);
  EXPECT_EQ(result.status().message(), "bakeDeviation: worker thread of bakeDeviation failed");
  EXPECT_FALSE(fs::exists(in.out));
}

TEST_F(DeviationStageTest, sceneWithoutDeviationShipsNoAttribute) {
  auto reports = bake(smoothRelief(false), "plain", R"({"effects":{"ambientOcclusion":{"rays":4}}})");
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  EXPECT_EQ(report(*reports, "bakeDeviation"), nullptr);
  EXPECT_EQ(planStages(*protocol::parseScene(R"({"effects":{}})")),
            (std::vector<std::string>{"ingest", "buildHierarchy", "encodePatches", "publish"}));
  EXPECT_EQ(planStages(*protocol::parseScene(R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})")),
            (std::vector<std::string>{"ingest", "buildHierarchy", "bakeDeviation", "encodePatches", "publish"}));
  auto file = catalog::ModelFile::open(dir_ / "plain.sqlite");
  ASSERT_TRUE(file.isOk());
  for (const auto& a : json::parse((*file)->indexJson())["attributes"]) EXPECT_NE(a["name"], "deviation");
}

}  // namespace
}  // namespace patina::bake
