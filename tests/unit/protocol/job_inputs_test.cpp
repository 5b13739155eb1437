// Job inputs (protocol/job_inputs.h): what the server writes and the worker reads.
#include "patina/protocol/job_inputs.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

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
  EXPECT_EQ(
      message("{\"meshes\":{}}"),
      "inputs.meshes: unknown field (expected one of mesh, photos, cameras, probes, scene, reference, scanFiles)");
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

// Issue 18 item 6: the model's captured sky probes travel in the job with their local times.
TEST(JobInputs, probesRoundTripWithTheirTimes) {
  const json doc = {
      {"mesh", {{"sha256", kSha}}},
      {"probes",
       {{"0630.exr", {{"sha256", kSha}, {"time", "06:30"}}}, {"12-00.hdr", {{"sha256", kSha2}, {"time", "12:00"}}}}},
      {"scene", {{"version", 1}, {"kind", "site"}, {"effects", {{"sky", {{"probes", "upload"}}}}}}}};
  auto inputs = JobInputs::fromJson(doc);
  ASSERT_TRUE(inputs.isOk()) << inputs.status().toString();
  ASSERT_EQ(inputs->probes.size(), 2u);
  EXPECT_EQ(inputs->probes.at("0630.exr"), (SkyProbeRef{kSha, "06:30"}));
  EXPECT_EQ(inputs->probes.at("12-00.hdr"), (SkyProbeRef{kSha2, "12:00"}));
  ASSERT_TRUE(inputs->scene && inputs->scene->sky);
  EXPECT_EQ(inputs->scene->sky->probes, "upload");
  auto back = JobInputs::parse(inputs->toJsonText());
  ASSERT_TRUE(back.isOk()) << back.status().toString();
  EXPECT_EQ(back->probes, inputs->probes);
  EXPECT_EQ(back->toJson(), inputs->toJson());
  EXPECT_EQ(back->toJson()["probes"], doc["probes"]);
  // No probes: no member (model inputs written before probes read back the same).
  EXPECT_FALSE(JobInputs{}.toJson().contains("probes"));
}

TEST(JobInputs, rejectsMalformedProbesNamingThePath) {
  auto message = [](const json& probes) { return JobInputs::fromJson({{"probes", probes}}).status().message(); };
  EXPECT_EQ(message(json::array()), "inputs.probes: must be an object, got []");
  EXPECT_EQ(message({{"0630.png", {{"sha256", kSha}, {"time", "06:30"}}}}),
            "inputs.probes[\"0630.png\"]: not a probe file name (letters, digits, '.', '-', '_', ending in .exr or "
            ".hdr)");
  EXPECT_EQ(message({{"0630.exr", {{"sha256", kSha}}}}), "inputs.probes[\"0630.exr\"].time: missing");
  EXPECT_EQ(message({{"0630.exr", {{"sha256", "abc"}, {"time", "06:30"}}}}),
            "inputs.probes[\"0630.exr\"].sha256: must be a SHA-256 (64 lower-case hex digits), got \"abc\"");
  EXPECT_EQ(message({{"0630.exr", {{"sha256", kSha}, {"time", "25:00"}}}}),
            "inputs.probes[\"0630.exr\"].time: must be a local time \"HH:MM\" in [00:00, 24:00], got \"25:00\"");
  EXPECT_EQ(message({{"0630.exr", {{"sha256", kSha}, {"time", "06:30"}, {"size", 1}}}}),
            "inputs.probes[\"0630.exr\"].size: unknown field (expected one of sha256, time)");
  EXPECT_EQ(message({{"0630.exr", {{"sha256", kSha}, {"time", "06:30"}}},
                     {"06-30.exr", {{"sha256", kSha2}, {"time", "06:30"}}}}),
            "inputs.probes[\"0630.exr\"].time: \"06:30\" is also the time of probe 06-30.exr (one probe per time)");
}

TEST(SkyProbeName, timeComesFromTheName) {
  EXPECT_EQ(skyProbeTime("0630.exr").value(), "06:30");
  EXPECT_EQ(skyProbeTime("06-30.hdr").value(), "06:30");
  EXPECT_EQ(skyProbeTime("1805.EXR").value(), "18:05");
  EXPECT_EQ(skyProbeTime("0000.hdr").value(), "00:00");
  EXPECT_EQ(skyProbeTime("24-00.exr").value(), "24:00");
  const std::string rule =
      "probe name: must be HHMM.exr, HH-MM.exr, HHMM.hdr or HH-MM.hdr (the local time of the capture on "
      "sun.timeZone's clock, 00:00 to 24:00), got ";
  for (const char* bad : {"sky.exr", "0630.png", "630.exr", "06:30.exr", "2401.exr", "0660.hdr", "06-3.exr",
                          "0630.exr.exr", "../0630.exr", ".exr"}) {
    auto time = skyProbeTime(bad);
    ASSERT_FALSE(time.isOk()) << bad;
    EXPECT_EQ(time.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(time.status().message(), rule + "\"" + bad + "\"");
  }
  EXPECT_TRUE(isSkyProbeName("dawn_sky.HDR"));
  EXPECT_FALSE(isSkyProbeName("probes.json"));
}

// The probes folder's manifest (worker -> encodeSky): written by toJson, read back sorted by
// time; a bad entry is refused naming its path.
TEST(SkyProbeManifest, roundTripsSortedByTimeAndRefusesBadEntriesNamingThem) {
  SkyProbeManifest manifest;
  manifest.probes = {{"1600.exr", "16:00", 0}, {"06-30.hdr", "06:30", 0}};
  auto back = SkyProbeManifest::parse(manifest.toJson().dump(), "probes.json");
  ASSERT_TRUE(back.isOk()) << back.status().message();
  ASSERT_EQ(back->probes.size(), 2u);
  EXPECT_EQ(back->probes[0], (SkyProbeManifest::Entry{"06-30.hdr", "06:30", 390}));
  EXPECT_EQ(back->probes[1], (SkyProbeManifest::Entry{"1600.exr", "16:00", 960}));
  for (const auto& [text, message] : std::vector<std::pair<std::string, std::string>>{
           {"{", "probes.json: not valid JSON"},
           {R"({"probes":[]})", R"(probes.json: must be {"probes": [{"file", "time"}, ...]} with at least one probe)"},
           {R"({"probes":[{"file":"../x.exr","time":"06:30"}]})",
            "probes.json: probes[0].file: must be a file name in the probes folder"},
           {R"({"probes":[{"file":"a.exr","time":"25:00"}]})",
            R"(probes.json: probes[0].time: must be a local time "HH:MM" in [00:00, 24:00])"},
           {R"({"probes":[{"file":"a.exr","time":"06:30"},{"file":"b.exr","time":"06:30"}]})",
            "probes.json: probes[1].time: 06:30 is also the time of a.exr (one probe per time)"}}) {
    auto parsed = SkyProbeManifest::parse(text, "probes.json");
    ASSERT_FALSE(parsed.isOk()) << text;
    EXPECT_EQ(parsed.status().message(), message);
  }
}

// Issue 16: a scan's other files uploaded by name.
TEST(JobInputs, scanFilesRoundTripAndNamesArePlain) {
  auto parsed =
      JobInputs::parse(R"({"scanFiles":{"spot.mtl":")" + kSha + R"(","spot_texture.png":")" + kSha2 + R"("}})");
  ASSERT_TRUE(parsed.isOk()) << parsed.status().toString();
  EXPECT_EQ(parsed->scan_files.at("spot.mtl"), kSha);
  EXPECT_EQ(parsed->scan_files.at("spot_texture.png"), kSha2);
  auto again = JobInputs::parse(parsed->toJsonText());
  ASSERT_TRUE(again.isOk());
  EXPECT_EQ(again->scan_files, parsed->scan_files);
  EXPECT_FALSE(JobInputs::parse("{}")->toJson().contains("scanFiles"));
  auto bad = JobInputs::parse(R"({"scanFiles":{"../x.png":")" + kSha + R"("}})");
  ASSERT_FALSE(bad.isOk());
  EXPECT_NE(bad.status().message().find("must be a plain file name"), std::string::npos) << bad.status().message();
}

}  // namespace
}  // namespace patina::protocol
