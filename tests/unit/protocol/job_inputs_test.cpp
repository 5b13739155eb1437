// Job inputs (protocol/job_inputs.h): what the server writes and the worker reads.
#include "patina/protocol/job_inputs.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace patina::protocol {
namespace {

using nlohmann::json;

const std::string kSha(64, 'a');
const std::string kSha2(64, 'b');

TEST(JobInputs, roundTripsEveryMember) {
  const json doc = {{"mesh", {{"sha256", kSha}, {"size", 1234}, {"filename", "igea.ply"}}},
                    {"photos", {{"IMG_1.jpg", kSha2}}},
                    {"cameras", {{"sha256", kSha2}, {"filename", "cameras.json"}}},
                    {"scene", {{"version", 1}, {"kind", "print"}}}};
  auto inputs = JobInputs::fromJson(doc);
  ASSERT_TRUE(inputs.isOk()) << inputs.status().toString();
  EXPECT_EQ(inputs->mesh->sha256, kSha);
  EXPECT_EQ(*inputs->mesh->size, 1234u);
  EXPECT_EQ(*inputs->mesh->filename, "igea.ply");
  EXPECT_EQ(inputs->photos.at("IMG_1.jpg"), kSha2);
  EXPECT_EQ(*inputs->cameras->filename, "cameras.json");
  ASSERT_TRUE(inputs->scene.has_value());
  EXPECT_EQ(inputs->scene->kind, SceneKind::kPrint);
  json again = inputs->toJson();
  EXPECT_EQ(again["scene"], sceneToJson(*inputs->scene));
  again.erase("scene");
  json expected = doc;
  expected.erase("scene");
  EXPECT_EQ(again, expected);
}

TEST(JobInputs, modelInputsWithoutMeshOrSceneAreValid) {
  auto inputs = JobInputs::parse("{\"photos\":{\"a.png\":\"" + kSha + "\"}}");
  ASSERT_TRUE(inputs.isOk()) << inputs.status().toString();
  EXPECT_FALSE(inputs->mesh.has_value());
  EXPECT_FALSE(inputs->scene.has_value());
  EXPECT_EQ(inputs->toJsonText(), "{\"photos\":{\"a.png\":\"" + kSha + "\"}}");
  EXPECT_EQ(JobInputs{}.toJsonText(), "{}");
}

TEST(JobInputs, absentFilenameStaysAbsent) {
  auto inputs = JobInputs::fromJson({{"cameras", {{"sha256", kSha}}}});
  ASSERT_TRUE(inputs.isOk());
  EXPECT_FALSE(inputs->cameras->filename.has_value());
  EXPECT_EQ(inputs->toJson(), json({{"cameras", {{"sha256", kSha}}}}));
}

TEST(JobInputs, rejectsMalformedDocumentsNamingThePath) {
  auto message = [](const std::string& text) { return JobInputs::parse(text).status().message(); };
  EXPECT_EQ(message("nope"), "inputs: not valid JSON");
  EXPECT_EQ(message("[]"), "inputs: must be an object, got []");
  EXPECT_EQ(message("{\"meshes\":{}}"),
            "inputs.meshes: unknown field (expected one of mesh, photos, cameras, scene, reference)");
  EXPECT_EQ(message("{\"mesh\":{\"sha256\":\"abc\"}}"),
            "inputs.mesh.sha256: must be a SHA-256 (64 lower-case hex digits), got \"abc\"");
  EXPECT_EQ(message("{\"mesh\":{\"filename\":\"a.ply\"}}"), "inputs.mesh.sha256: missing");
  EXPECT_EQ(message("{\"mesh\":{\"sha256\":\"" + kSha + "\",\"size\":-1}}"),
            "inputs.mesh.size: must be an integer in [0, 18446744073709551615], got -1");
  EXPECT_EQ(message("{\"cameras\":{\"sha256\":\"" + kSha + "\",\"size\":1}}"),
            "inputs.cameras.size: unknown field (expected one of sha256, filename)");
  EXPECT_EQ(message("{\"photos\":{\"a b.png\":12}}"),
            "inputs.photos[\"a b.png\"]: must be a SHA-256 (64 lower-case hex digits), got 12");
  EXPECT_EQ(message("{\"photos\":[]}"), "inputs.photos: must be an object, got []");
  EXPECT_EQ(message("{\"scene\":{\"kind\":\"moon\"}}"),
            JobInputs::fromJson({{"scene", {{"kind", "moon"}}}}).status().message());
  EXPECT_EQ(JobInputs::parse("{\"scene\":{\"version\":2}}").status().code(), StatusCode::kUnsupported);
}

TEST(JobInputs, referenceRoundTrips) {
  const json doc = {{"mesh", {{"sha256", kSha}}},
                    {"reference", {{"model", 3}, {"version", 2}, {"file", "models/3/2.sqlite"}}}};
  auto inputs = JobInputs::fromJson(doc);
  ASSERT_TRUE(inputs.isOk()) << inputs.status().toString();
  ASSERT_TRUE(inputs->reference.has_value());
  EXPECT_EQ(*inputs->reference, (ReferenceVersion{3, 2, "models/3/2.sqlite"}));
  EXPECT_EQ(inputs->toJson(), doc);
}

TEST(JobInputs, referenceFileMustBeAVersionFile) {
  auto message = [](const json& reference) {
    return JobInputs::fromJson({{"reference", reference}}).status().message();
  };
  EXPECT_EQ(message({{"model", 3}, {"version", 2}}), "inputs.reference.file: missing");
  EXPECT_EQ(message({{"model", 0}, {"version", 2}, {"file", "models/3/2.sqlite"}}),
            "inputs.reference.model: must be an integer in [1, 9223372036854775807], got 0");
  EXPECT_EQ(message({{"model", 3}, {"version", 2}, {"file", "models/../../etc/2.sqlite"}}),
            "inputs.reference.file: must be a version file under \"models/<model>/\", got "
            "\"models/../../etc/2.sqlite\"");
  EXPECT_EQ(message({{"model", 3}, {"version", 2}, {"file", "/models/3/2.sqlite"}}),
            "inputs.reference.file: must be a version file under \"models/<model>/\", got "
            "\"/models/3/2.sqlite\"");
  EXPECT_EQ(message({{"model", 3}, {"version", 2}, {"file", "models/3/2/../../../x"}}),
            "inputs.reference.file: must be a version file under \"models/<model>/\", got "
            "\"models/3/2/../../../x\"");
  EXPECT_TRUE(
      JobInputs::fromJson({{"reference", {{"model", 3}, {"version", 2}, {"file", "models/3/2/index.json"}}}}).isOk());
  EXPECT_EQ(message({{"model", 3}, {"version", 2}, {"file", "models/3/2.sqlite"}, {"sha256", kSha}}),
            "inputs.reference.sha256: unknown field (expected one of model, version, file)");
}

// Issue 11 item 5: the named input files a job's stages read, by the names of the worker's
// stage table.
TEST(JobInputs, filesNameTheReferenceVersionFileByItsInputName) {
  JobInputs inputs;
  EXPECT_TRUE(inputs.files().empty());
  inputs.reference = ReferenceVersion{3, 2, "models/3/2"};
  EXPECT_EQ(inputs.files(), (std::map<std::string, std::string>{{"reference", "models/3/2"}}));
  auto back = JobInputs::fromJson(inputs.toJson());
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_EQ(back->files(), inputs.files());
}

}  // namespace
}  // namespace patina::protocol
