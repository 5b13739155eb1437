// Version history against a real server (issue 15 item 3, DESIGN.md "Inspection tools"): the list,
// roll back and forward, and what a rollback must not break — the older version's exact bytes,
// the model record and list following at once, and the immutable caching of version URLs.
#include "server_fixture.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

class VersionRoutesTest : public ServerFixture {
 protected:
  // Publishes a second version of the fixture model with other chunk bytes (salt 1), as a
  // worker would, before the server starts.
  void publishSecondVersion() {
    auto opened = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite");
    ASSERT_TRUE(opened.isOk()) << opened.status().toString();
    auto& cat = *opened.value();
    auto job = cat.enqueueJob(model_, R"({"scene":{"version":1,"kind":"print","units":"mm","effects":{}}})");
    ASSERT_TRUE(job.isOk());
    ASSERT_TRUE(cat.claimJob("fixture", 60000)->has_value());
    fs::path staged = dir_.path() / "staging" / "second.sqlite";
    writeModelFile(staged, 1);
    auto version = patina::catalog::publishStagedVersion(cat, job->id, "fixture", dir_.path(), staged,
                                                         R"([{"name":"ingest","seconds":1.5}])");
    ASSERT_TRUE(version.isOk()) << version.status().toString();
    ASSERT_EQ(version->number, 2);
  }

  HttpResult post(const std::string& target, const std::map<std::string, std::string>& h) {
    return httpRequest(server_.port(), http::verb::post, target, "", h);
  }

  std::string versionsUrl() const { return modelPath() + "/versions"; }
  std::string indexUrl(int v) const { return modelPath() + "/versions/" + std::to_string(v) + "/index.json"; }
  std::string chunkUrl(int v, int node) const {
    return modelPath() + "/versions/" + std::to_string(v) + "/nodes/" + std::to_string(node);
  }
};

}  // namespace

TEST_F(VersionRoutesTest, listShowsEveryVersionWithSceneJobStatsAndTheCurrentOne) {
  publishSecondVersion();
  startServer();
  auto r = get(versionsUrl(), as(staff_));
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.header("cache-control"), "no-store");
  json list = r.json();
  ASSERT_TRUE(list.is_array());
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0]["version"], 1);
  EXPECT_EQ(list[0]["current"], false);
  EXPECT_EQ(list[0]["job"], 1);
  EXPECT_EQ(list[0]["index"], indexUrl(1));
  EXPECT_EQ(list[0]["stats"]["triangles"], 40);
  EXPECT_EQ(list[0]["stats"]["nodes"], 2);
  EXPECT_EQ(list[0]["stats"]["bytes"], chunkBytes(0).size() + chunkBytes(1).size());
  EXPECT_TRUE(list[0]["scene"].is_null()) << "the fixture's first job has no inputs";
  EXPECT_EQ(list[1]["version"], 2);
  EXPECT_EQ(list[1]["current"], true);
  EXPECT_EQ(list[1]["job"], 2);
  EXPECT_EQ(list[1]["scene"]["kind"], "print");
  EXPECT_EQ(list[1]["stats"]["triangles"], 40);
  EXPECT_EQ(list[1]["stats"]["bakeSeconds"], 1.5);
  EXPECT_EQ(list[1]["state"], "published");
  EXPECT_TRUE(list[1]["created"].is_number_integer());
}

TEST_F(VersionRoutesTest, rollBackServesTheOlderVersionsExactBytesAndTheModelListAndRecordFollow) {
  publishSecondVersion();
  startServer();
  auto model = get(modelPath()).json();
  EXPECT_EQ(model["version"], 2);
  EXPECT_EQ(model["index"], indexUrl(2));
  // What each version's URLs answer before the rollback.
  auto index1 = get(indexUrl(1), {{"Accept-Encoding", "identity"}});
  auto index2 = get(indexUrl(2), {{"Accept-Encoding", "identity"}});
  ASSERT_EQ(index1.status, 200);
  ASSERT_EQ(index2.status, 200);
  EXPECT_NE(index1.body, index2.body);
  EXPECT_NE(index1.header("etag"), index2.header("etag"));
  auto chunk2 = get(chunkUrl(2, 1));
  EXPECT_EQ(chunk2.body, chunkBytes(1, 1));

  auto back = post(versionsUrl() + "/1/current", as(staff_));
  ASSERT_EQ(back.status, 200) << back.body;
  EXPECT_EQ(back.json()["version"], 1);
  EXPECT_EQ(back.json()["current"], true);

  // The model record and the list name version 1 at once; neither is cacheable as immutable.
  auto after = get(modelPath());
  EXPECT_EQ(after.json()["version"], 1);
  EXPECT_EQ(after.json()["index"], indexUrl(1));
  EXPECT_EQ(after.header("cache-control").find("immutable"), std::string::npos);
  json listed;
  json models = get("/api/models").json();
  for (const auto& m : models["models"]) {
    if (m["id"] == model_) listed = m;
  }
  EXPECT_EQ(listed["version"], 1);
  EXPECT_EQ(listed["index"], indexUrl(1));
  auto versions = get(versionsUrl(), as(staff_)).json();
  EXPECT_EQ(versions[0]["current"], true);
  EXPECT_EQ(versions[1]["current"], false);

  // Version 1's URLs answer exactly what they answered before, with the same strong ETags and
  // immutable caching; a cached copy still validates (304). Version 2's URLs are unchanged too.
  auto again1 = get(indexUrl(1), {{"Accept-Encoding", "identity"}});
  EXPECT_EQ(again1.body, index1.body);
  EXPECT_EQ(again1.header("etag"), index1.header("etag"));
  EXPECT_EQ(again1.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(get(indexUrl(1), {{"If-None-Match", index1.header("etag")}}).status, 304);
  for (int node : {0, 1}) {
    auto chunk = get(chunkUrl(1, node));
    ASSERT_EQ(chunk.status, 200);
    EXPECT_EQ(chunk.body, chunkBytes(node)) << "node " << node;
    EXPECT_EQ(chunk.header("cache-control"), "public, max-age=31536000, immutable");
    EXPECT_EQ(chunk.header("etag"), "\"" + patina::catalog::sha256Hex(chunkBytes(node)) + "\"");
  }
  EXPECT_EQ(get(indexUrl(2), {{"Accept-Encoding", "identity"}}).body, index2.body);
  EXPECT_EQ(get(chunkUrl(2, 1)).body, chunkBytes(1, 1));

  // And forward again.
  ASSERT_EQ(post(versionsUrl() + "/2/current", as(staff_)).status, 200);
  EXPECT_EQ(get(modelPath()).json()["index"], indexUrl(2));
}

TEST_F(VersionRoutesTest, versionRoutesRejectMissingVersionsModelsAndLowerRoles) {
  startServer();
  auto missing = post(versionsUrl() + "/7/current", as(staff_));
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.json()["error"]["message"], "model 1 has no version 7");
  auto not_a_number = post(versionsUrl() + "/v2/current", as(staff_));
  EXPECT_EQ(not_a_number.status, 404);
  EXPECT_EQ(not_a_number.json()["error"]["message"], "version 'v2' not found");
  auto zero = post(versionsUrl() + "/0/current", as(staff_));
  EXPECT_EQ(zero.status, 404);
  EXPECT_EQ(zero.json()["error"]["message"], "version '0' not found");
  auto no_model = post("/api/models/99/versions/1/current", as(staff_));
  EXPECT_EQ(no_model.status, 404);
  EXPECT_EQ(no_model.json()["error"]["message"], "model 99 not found");
  EXPECT_EQ(get("/api/models/99/versions", as(staff_)).json()["error"]["message"], "model 99 not found");
  auto viewer = post(versionsUrl() + "/1/current", as(viewer_));
  EXPECT_EQ(viewer.status, 403);
  EXPECT_EQ(viewer.json()["error"]["message"], "this route needs a staff token, not viewer");
  EXPECT_EQ(post(versionsUrl() + "/1/current", {}).status, 401);
  EXPECT_EQ(get(versionsUrl(), as(viewer_)).status, 403);
  EXPECT_EQ(get(versionsUrl()).status, 401);
  // A model that was never baked lists no versions.
  auto empty = get("/api/models/" + std::to_string(hidden_) + "/versions", as(staff_));
  EXPECT_EQ(empty.status, 200);
  EXPECT_EQ(empty.json(), json::array());
  EXPECT_EQ(get(modelPath()).json()["version"], 1);
}
