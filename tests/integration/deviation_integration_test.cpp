// Issue 15 item 2 through the API: a real patina-server on 127.0.0.1 with a real patina-bake
// worker. A bake request whose deviation reference does not resolve is refused naming it (404 /
// 400) and leaves the stored scene as it was; one that resolves carries the reference version's
// file in the job's inputs, names the version it resolved in the job's scene, and publishes the
// `deviation` attribute measured against that version.
#include <gtest/gtest.h>

#include "generate/generate.h"
#include "patina/catalog/catalog.h"
#include "patina/protocol/job_inputs.h"
#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

json deviationScene(const json& reference) {
  return {{"effects", {{"deviation", {{"reference", reference}, {"maxDistance", 2}}}}}};
}

TEST(DeviationIntegrationTest, referencesAreResolvedWhenTheBakeIsQueuedAndMeasuredByTheWorker) {
  TempDir dir("deviation");
  std::string staff;
  {
    auto catalog = patina::testsupport::openCatalogFor(dir.path());
    ASSERT_TRUE(catalog.isOk());
    staff = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
  }
  auto mesh = patina::bake::generateMesh({"relief", 20000, 3});
  ASSERT_TRUE(mesh.isOk());
  ASSERT_TRUE(patina::bake::writePly(*mesh, dir.path() / "relief.ply").isOk());
  const std::string ply = readFile(dir.path() / "relief.ply");

  ServerProcess server;
  server.start(dir.path(), {"--workers", "1", "--worker-arg", "--poll-ms", "--worker-arg", "100"});
  const std::map<std::string, std::string> auth = {{"Authorization", "Bearer " + staff},
                                                   {"Content-Type", "application/json"}};
  const std::map<std::string, std::string> upload = {{"Authorization", "Bearer " + staff},
                                                     {"Content-Type", "application/octet-stream"}};
  auto create = [&](const std::string& name, const json& scene) {
    auto created = httpRequest(server.port(), http::verb::post, "/api/models",
                               json{{"name", name}, {"scene", scene}}.dump(), auth);
    EXPECT_EQ(created.status, 201) << created.body;
    return created.json()["id"].get<std::int64_t>();
  };
  const std::int64_t before = create("before", {{"effects", json::object()}});
  auto put = httpRequest(server.port(), http::verb::put,
                         "/api/models/" + std::to_string(before) + "/mesh?filename=relief.ply", ply, upload);
  ASSERT_EQ(put.status, 202) << put.body;
  ASSERT_EQ(waitForJob(server.port(), staff, put.json()["job"])["state"], "done");
  const std::int64_t unbaked = create("unbaked", {{"effects", json::object()}});
  const std::int64_t after = create("after", deviationScene({{"model", before}}));
  const std::string bake_path = "/api/models/" + std::to_string(after) + "/bake";

  // References that do not resolve: refused naming them, the stored scene unchanged.
  auto missing_model = httpRequest(server.port(), http::verb::post, bake_path,
                                   json{{"scene", deviationScene({{"model", 999}})}}.dump(), auth);
  EXPECT_EQ(missing_model.status, 404);
  EXPECT_EQ(missing_model.json()["error"]["message"], "scene.effects.deviation.reference.model: model 999 not found");
  auto missing_version = httpRequest(server.port(), http::verb::post, bake_path,
                                     json{{"scene", deviationScene({{"model", before}, {"version", 7}})}}.dump(), auth);
  EXPECT_EQ(missing_version.status, 404);
  EXPECT_EQ(missing_version.json()["error"]["message"],
            "scene.effects.deviation.reference.version: model " + std::to_string(before) + " has no version 7");
  auto never_baked = httpRequest(server.port(), http::verb::post, bake_path,
                                 json{{"scene", deviationScene({{"model", unbaked}})}}.dump(), auth);
  EXPECT_EQ(never_baked.status, 400);
  EXPECT_EQ(never_baked.json()["error"]["message"], "scene.effects.deviation.reference.model: model " +
                                                        std::to_string(unbaked) + " has no published version yet");
  auto stored = httpRequest(server.port(), http::verb::get, "/api/models/" + std::to_string(after), "", auth);
  ASSERT_EQ(stored.status, 200);
  EXPECT_EQ(stored.json()["scene"]["effects"]["deviation"]["reference"], json({{"model", before}}));

  // The same scan as "after": the upload queues the bake, the worker measures against version 1.
  auto put_after = httpRequest(server.port(), http::verb::put,
                               "/api/models/" + std::to_string(after) + "/mesh?filename=relief.ply", ply, upload);
  ASSERT_EQ(put_after.status, 202) << put_after.body;
  const std::int64_t job_id = put_after.json()["job"];
  const json job = waitForJob(server.port(), staff, job_id);
  ASSERT_EQ(job["state"], "done") << job.dump();
  json metrics;
  for (const auto& s : job["stages"])
    if (s["name"] == "bakeDeviation") metrics = s["metrics"];
  ASSERT_TRUE(metrics.is_object()) << job.dump();
  EXPECT_EQ(metrics["noMatchFraction"], 0.0);
  EXPECT_EQ(metrics["referenceTriangles"], mesh->triangleCount());
  EXPECT_LT(metrics["rms"].get<double>(), 0.01);  // the same scan: the position grid's rounding only

  auto catalog = patina::testsupport::openCatalogFor(dir.path());
  ASSERT_TRUE(catalog.isOk());
  auto record = (*catalog)->job(job_id);
  ASSERT_TRUE(record.isOk());
  auto inputs = patina::protocol::JobInputs::parse(record->inputs_json);
  ASSERT_TRUE(inputs.isOk()) << inputs.status().message();
  ASSERT_TRUE(inputs->reference.has_value());
  auto reference_version = (*catalog)->versionByNumber(before, 1);
  ASSERT_TRUE(reference_version.isOk());
  EXPECT_EQ(*inputs->reference, (patina::protocol::ReferenceVersion{before, 1, reference_version->path}));
  EXPECT_EQ(inputs->scene->deviation->reference_version, 1);

  auto served = httpRequest(server.port(), http::verb::get, "/api/models/" + std::to_string(after), "", auth);
  ASSERT_EQ(served.status, 200);
  auto index = httpRequest(server.port(), http::verb::get, served.json()["index"].get<std::string>(), "", auth);
  ASSERT_EQ(index.status, 200);
  const json attributes = index.json()["attributes"];
  json entry;
  for (const auto& a : attributes)
    if (a["name"] == "deviation") entry = a;
  ASSERT_TRUE(entry.is_object()) << index.body.substr(0, 400);
  EXPECT_EQ(entry["type"], "int16");
  EXPECT_EQ(entry["maxDistance"], 2);
  server.stop();
}

}  // namespace
