// Issue 4 "POST /api/models/{id}/bake reruns only what changed", issue 7 "changing only
// ambientOcclusion.rays re-runs only that stage": a real patina-server on 127.0.0.1 with a real
// patina-bake worker over real SQLite files and the worker's bake cache in DATA/cache/.
#include <draco/compression/decode.h>
#include <gtest/gtest.h>

#include <set>

#include "generate/generate.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

json sceneWithAoRays(int rays) {
  return {{"version", 1}, {"kind", "object"}, {"effects", {{"ambientOcclusion", {{"rays", rays}}}}}};
}

// stage name -> reused, from a job record.
std::map<std::string, bool> reusedStages(const json& job) {
  std::map<std::string, bool> out;
  for (const auto& s : job["stages"]) out[s["name"].get<std::string>()] = s.value("reused", false);
  return out;
}

TEST(RebakeIntegrationTest, aBakeWithOnlyAoRaysChangedReusesTheRestAndPublishesANewVersion) {
  TempDir dir("rebake");
  std::string staff;
  {
    auto catalog = patina::testsupport::openCatalogFor(dir.path());
    ASSERT_TRUE(catalog.isOk());
    staff = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
  }
  auto mesh = patina::bake::generateMesh({"relief", 20000, 11});
  ASSERT_TRUE(mesh.isOk());
  ASSERT_TRUE(patina::bake::writePly(*mesh, dir.path() / "relief.ply").isOk());

  ServerProcess server;
  server.start(dir.path(), {"--workers", "1", "--worker-arg", "--poll-ms", "--worker-arg", "100"});
  const std::map<std::string, std::string> auth = {{"Authorization", "Bearer " + staff},
                                                   {"Content-Type", "application/json"}};
  auto created = httpRequest(server.port(), http::verb::post, "/api/models",
                             json{{"name", "relief"}, {"scene", sceneWithAoRays(8)}}.dump(), auth);
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int64_t model = created.json()["id"];
  auto put =
      httpRequest(server.port(), http::verb::put, "/api/models/" + std::to_string(model) + "/mesh?filename=relief.ply",
                  readFile(dir.path() / "relief.ply"),
                  {{"Authorization", "Bearer " + staff}, {"Content-Type", "application/octet-stream"}});
  ASSERT_EQ(put.status, 202) << put.body;
  json first = waitForJob(server.port(), staff, put.json()["job"]);
  ASSERT_EQ(first["state"], "done") << first.dump();
  for (const auto& [stage, reused] : reusedStages(first)) EXPECT_FALSE(reused) << stage;
  const fs::path cache = dir.path() / "cache" / ("model" + std::to_string(model));
  std::set<std::string> entries;
  for (const auto& e : fs::directory_iterator(cache)) entries.insert(e.path().filename().string().substr(0, 6));
  EXPECT_EQ(entries, (std::set<std::string>{"ingest", "buildH", "bakeAm"}));

  // Re-bake with only the AO rays changed.
  auto bake = httpRequest(server.port(), http::verb::post, "/api/models/" + std::to_string(model) + "/bake",
                          json{{"scene", sceneWithAoRays(16)}}.dump(), auth);
  ASSERT_EQ(bake.status, 202) << bake.body;
  json second = waitForJob(server.port(), staff, bake.json()["job"]);
  ASSERT_EQ(second["state"], "done") << second.dump();
  // The ingest is reused too: AO traces by blocks from the cached hierarchy, so no stage of the
  // re-bake reads the full-resolution mesh.
  EXPECT_EQ(reusedStages(second), (std::map<std::string, bool>{{"ingest", true},
                                                               {"buildHierarchy", true},
                                                               {"bakeAmbientOcclusion", false},
                                                               {"encodePatches", false},
                                                               {"publish", false}}));
  for (const auto& s : second["stages"]) {
    if (s["name"] == "buildHierarchy") EXPECT_EQ(s["metrics"]["reused"], true);
    if (s["name"] == "bakeAmbientOcclusion") EXPECT_EQ(s["metrics"]["raysPerVertex"], 16);
  }
  EXPECT_NE(second["version"], first["version"]);

  // The new version is the one served, and every chunk decodes with Draco.
  auto m = httpRequest(server.port(), http::verb::get, "/api/models/" + std::to_string(model), "", auth);
  ASSERT_EQ(m.status, 200) << m.body;
  EXPECT_EQ(m.json()["version"], 2);
  EXPECT_EQ(m.json()["scene"]["effects"]["ambientOcclusion"]["rays"], 16);
  auto index_res = httpRequest(server.port(), http::verb::get, m.json()["index"].get<std::string>(), "", auth);
  ASSERT_EQ(index_res.status, 200);
  const json index = index_res.json();
  bool has_ao = false;
  for (const auto& a : index["attributes"]) has_ao = has_ao || a["name"] == "ao";
  EXPECT_TRUE(has_ao);
  const std::string base =
      m.json()["index"].get<std::string>().substr(0, m.json()["index"].get<std::string>().rfind('/') + 1);
  std::uint64_t finest = 0;
  for (const auto& node : index["nodes"]) {
    auto chunk = httpRequest(server.port(), http::verb::get, base + node["url"].get<std::string>(), "", auth);
    ASSERT_EQ(chunk.status, 200) << node["url"];
    for (const auto& patch : node["patches"]) {
      draco::DecoderBuffer buffer;
      buffer.Init(chunk.body.data() + patch["offset"].get<std::size_t>(), patch["size"].get<std::size_t>());
      draco::Decoder decoder;
      auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
      ASSERT_TRUE(decoded.ok()) << decoded.status().error_msg_string();
      EXPECT_EQ(decoded.value()->num_faces(), patch["triangles"].get<std::uint64_t>());
      if (patch["child"].is_null()) finest += decoded.value()->num_faces();
    }
  }
  EXPECT_EQ(finest, mesh->triangleCount());
  // The cache now holds exactly the second bake's entries (one AO entry, for 16 rays).
  int files = 0;
  for (const auto& e : fs::directory_iterator(cache)) files += e.is_regular_file();
  EXPECT_EQ(files, 3);
  server.stop();
}

}  // namespace
