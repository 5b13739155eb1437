// patina-server's HTTP and WebSocket behaviour against a real server process (issue 4, items 4-7).
#include <sys/resource.h>
#include <zlib.h>

#include <cstdlib>
#include <iostream>

#include "server_fixture.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

std::string gunzip(const std::string& gz) {
  z_stream zs{};
  inflateInit2(&zs, 15 + 16);
  std::string out(1 << 20, '\0');
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(gz.data()));
  zs.avail_in = static_cast<uInt>(gz.size());
  zs.next_out = reinterpret_cast<Bytef*>(out.data());
  zs.avail_out = static_cast<uInt>(out.size());
  inflate(&zs, Z_FINISH);
  out.resize(zs.total_out);
  inflateEnd(&zs);
  return out;
}

long rssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.starts_with("VmRSS:")) return std::stol(line.substr(6));
  }
  return -1;
}

}  // namespace

class ServerHttpTest : public ServerFixture {};

TEST_F(ServerHttpTest, healthReportsStatusAndVersion) {
  startServer();
  auto r = get("/api/health");
  EXPECT_EQ(r.status, 200);
  EXPECT_EQ(r.json()["status"], "ok");
  EXPECT_TRUE(r.json()["version"].is_string());
  EXPECT_EQ(r.header("content-type"), "application/json");
}

TEST_F(ServerHttpTest, modelListsItsPublishedVersionAndHidesPrivateModels) {
  startServer();
  auto m = get(modelPath()).json();
  EXPECT_EQ(m["state"], "ready");
  EXPECT_EQ(m["version"], 1);
  EXPECT_EQ(m["index"], modelPath() + "/versions/1/index.json");
  EXPECT_EQ(m["stats"]["triangles"], 40);
  EXPECT_EQ(m["attributes"][0]["name"], "position");
  auto anonymous = get("/api/models").json();
  EXPECT_EQ(anonymous["models"].size(), 1u);
  EXPECT_EQ(get("/api/models", as(viewer_)).json()["models"].size(), 2u);
  auto hidden = get("/api/models/" + std::to_string(hidden_));
  EXPECT_EQ(hidden.status, 401);
  EXPECT_EQ(hidden.json()["error"]["code"], "private");
  EXPECT_EQ(hidden.json()["error"]["message"],
            "model " + std::to_string(hidden_) + " is private: sign in with a viewer token");
  EXPECT_EQ(get("/api/models/" + std::to_string(hidden_), as(viewer_)).status, 200);
  EXPECT_EQ(get("/api/models/999").json()["error"]["message"], "model 999 not found");
}

TEST_F(ServerHttpTest, indexHasAStrongImmutableEtagAnd304) {
  startServer();
  auto r = get(modelPath() + "/versions/1/index.json");
  ASSERT_EQ(r.status, 200);
  std::string etag = r.header("etag");
  ASSERT_EQ(etag.size(), 66u);
  EXPECT_EQ(etag.front(), '"');
  EXPECT_EQ(r.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(r.json()["nodes"].size(), 2u);
  auto again = get(modelPath() + "/versions/1/index.json", {{"If-None-Match", etag}});
  EXPECT_EQ(again.status, 304);
  EXPECT_TRUE(again.body.empty());
  EXPECT_EQ(again.header("etag"), etag);
  EXPECT_EQ(get(modelPath() + "/versions/2/index.json").json()["error"]["message"], "model 1 has no version 2");
}

// The index and chunks are served from the version cache without a catalog query; a version
// published while the server runs must still appear at once (no negative caching of "no version
// 2"), and the cached version 1 must keep its bytes and ETag (published versions are immutable).
TEST_F(ServerHttpTest, aVersionPublishedWhileServingIsServedAndTheCachedOneKeepsItsBytes) {
  startServer();
  std::string v1 = modelPath() + "/versions/1/index.json", v2 = modelPath() + "/versions/2/index.json";
  auto first = get(v1);
  auto first_gz = get(v1, {{"Accept-Encoding", "gzip"}});
  ASSERT_EQ(first.status, 200);
  EXPECT_EQ(get(v2).status, 404);
  EXPECT_EQ(get(modelPath() + "/versions/2/nodes/0").status, 404);

  auto cat = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite").value();
  auto job = cat->enqueueJob(model_, "{}");
  ASSERT_TRUE(cat->claimJob("fixture", 60000)->has_value());
  fs::path staged = dir_.path() / "staging" / "second.sqlite";
  writeModelFile(staged);
  sqlite3* db = nullptr;
  sqlite3_open(staged.c_str(), &db);
  json index = json::parse(first.body);
  index["padding"] = std::string(4000, '2');
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "UPDATE meta SET value = ? WHERE key = 'index'", -1, &s, nullptr);
  std::string text = index.dump();
  sqlite3_bind_text(s, 1, text.c_str(), -1, SQLITE_TRANSIENT);
  ASSERT_EQ(sqlite3_step(s), SQLITE_DONE);
  sqlite3_finalize(s);
  sqlite3_close(db);
  ASSERT_TRUE(patina::catalog::publishStagedVersion(*cat, job->id, "fixture", dir_.path(), staged, "[]").isOk());

  auto second = get(v2);
  ASSERT_EQ(second.status, 200);
  EXPECT_EQ(second.body, text);
  EXPECT_NE(second.header("etag"), first.header("etag"));
  EXPECT_EQ(gunzip(get(v2, {{"Accept-Encoding", "gzip"}}).body), text);
  EXPECT_EQ(get(v2, {{"If-None-Match", first.header("etag")}}).status, 200);
  EXPECT_EQ(get(v2, {{"If-None-Match", second.header("etag")}}).status, 304);
  EXPECT_EQ(get(modelPath() + "/versions/2/nodes/0").body, chunkBytes(0));
  auto again = get(v1);
  EXPECT_EQ(again.body, first.body);
  EXPECT_EQ(again.header("etag"), first.header("etag"));
  EXPECT_EQ(get(v1, {{"Accept-Encoding", "gzip"}}).body, first_gz.body);
  auto model = get(modelPath()).json();
  EXPECT_EQ(model["version"], 2);
  EXPECT_EQ(model["index"], v2);
}

// The second GET of an index or chunk is written from the server's response cache: it must be
// the route's own answer byte for byte (status line, every header, body), for GET and HEAD, with
// and without gzip; conditional and Range requests still get their own answers.
TEST_F(ServerHttpTest, cachedIndexAndChunkAnswersAreByteForByteTheRoutesOwn) {
  startServer();
  for (const std::string& target : {modelPath() + "/versions/1/index.json", modelPath() + "/versions/1/nodes/1"}) {
    for (const std::string& extra : {std::string(), std::string("Accept-Encoding: gzip\r\n")}) {
      std::string get_request = "GET ";
      get_request.append(target).append(" HTTP/1.1\r\nHost: x\r\n").append(extra).append("\r\n");
      std::string head_request = "HEAD ";
      head_request.append(target).append(" HTTP/1.1\r\nHost: x\r\n").append(extra).append("\r\n");
      std::string close = "GET /api/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
      std::string head_before = rawExchange(server_.port(), head_request + close);  // HEAD is not kept
      std::string first = rawExchange(server_.port(), get_request + close);
      std::string second = rawExchange(server_.port(), std::string(get_request).append(get_request).append(close));
      std::string head_after = rawExchange(server_.port(), head_request + close);
      std::string health = rawExchange(server_.port(), close);
      ASSERT_NE(first.find("HTTP/1.1 200 OK\r\n"), std::string::npos) << first.substr(0, 300);
      ASSERT_GT(first.size(), health.size());
      std::string answer = first.substr(0, first.size() - health.size());
      EXPECT_EQ(second, std::string(answer).append(answer).append(health)) << target << " " << extra;
      EXPECT_EQ(head_after, head_before) << target << " " << extra;
      EXPECT_EQ(head_after, answer.substr(0, answer.find("\r\n\r\n") + 4) + health);
    }
  }
  std::string url = modelPath() + "/versions/1/nodes/1";
  auto etag = get(url).header("etag");
  EXPECT_EQ(get(url, {{"If-None-Match", etag}}).status, 304);
  auto part = get(url, {{"Range", "bytes=10-19"}});
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.body, chunkBytes(1).substr(10, 10));
}

// A private model's version is served to a viewer token and never, through the response cache,
// to anyone without one.
TEST_F(ServerHttpTest, aPrivateVersionIsNeverServedFromTheCacheWithoutAToken) {
  auto cat = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite").value();
  auto job = cat->enqueueJob(hidden_, "{}");
  ASSERT_TRUE(cat->claimJob("fixture", 60000)->has_value());
  fs::path staged = dir_.path() / "staging" / "hidden.sqlite";
  writeModelFile(staged);
  ASSERT_TRUE(patina::catalog::publishStagedVersion(*cat, job->id, "fixture", dir_.path(), staged, "[]").isOk());
  startServer();
  std::string base = "/api/models/" + std::to_string(hidden_) + "/versions/1/";
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(get(base + "index.json", as(viewer_)).status, 200);
    EXPECT_EQ(get(base + "nodes/0", as(viewer_)).body, chunkBytes(0));
    // As for a model that is not there (route_helpers.h requireViewable).
    EXPECT_EQ(get(base + "index.json").status, 404);
    EXPECT_EQ(get(base + "nodes/0").status, 404);
  }
}

TEST_F(ServerHttpTest, jsonIsGzippedWhenTheClientAcceptsIt) {
  startServer();
  auto plain = get(modelPath() + "/versions/1/index.json");
  auto gz = get(modelPath() + "/versions/1/index.json", {{"Accept-Encoding", "gzip"}});
  ASSERT_EQ(gz.status, 200);
  EXPECT_EQ(gz.header("content-encoding"), "gzip");
  EXPECT_LT(gz.body.size(), plain.body.size());
  EXPECT_EQ(gunzip(gz.body), plain.body);
  auto list = get("/api/models", {{"Accept-Encoding", "gzip, br"}});
  EXPECT_EQ(list.header("content-encoding"), "gzip");
  EXPECT_EQ(json::parse(gunzip(list.body))["models"].size(), 1u);
}

TEST_F(ServerHttpTest, chunksHaveEtag304AndServeRanges) {
  startServer();
  std::string url = modelPath() + "/versions/1/nodes/1";
  std::string bytes = chunkBytes(1);
  auto r = get(url);
  ASSERT_EQ(r.status, 200);
  EXPECT_EQ(r.body, bytes);
  EXPECT_EQ(r.header("content-type"), "application/octet-stream");
  EXPECT_EQ(r.header("etag"), "\"" + patina::catalog::sha256Hex(bytes) + "\"");
  EXPECT_EQ(r.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(r.header("accept-ranges"), "bytes");
  EXPECT_EQ(get(url, {{"If-None-Match", r.header("etag")}}).status, 304);
  auto part = get(url, {{"Range", "bytes=100-199"}});
  EXPECT_EQ(part.status, 206);
  EXPECT_EQ(part.header("content-range"), "bytes 100-199/" + std::to_string(bytes.size()));
  EXPECT_EQ(part.body, bytes.substr(100, 100));
  auto tail = get(url, {{"Range", "bytes=-10"}});
  EXPECT_EQ(tail.body, bytes.substr(bytes.size() - 10));
  auto bad = get(url, {{"Range", "bytes=999999-"}});
  EXPECT_EQ(bad.status, 416);
  EXPECT_EQ(bad.header("content-range"), "bytes */" + std::to_string(bytes.size()));
  // If-Range with another ETag: the whole chunk.
  EXPECT_EQ(get(url, {{"Range", "bytes=0-9"}, {"If-Range", "\"other\""}}).status, 200);
  EXPECT_EQ(get(modelPath() + "/versions/1/nodes/7").json()["error"]["message"], "node 7 not found");
}

TEST_F(ServerHttpTest, corsAllowsAuthorizationAndRangeAndExposesEtag) {
  startServer();
  auto pre = httpRequest(server_.port(), http::verb::options, modelPath() + "/versions/1/nodes/0", "",
                         {{"Origin", "http://viewer.example"},
                          {"Access-Control-Request-Method", "GET"},
                          {"Access-Control-Request-Headers", "authorization, range"}});
  EXPECT_EQ(pre.status, 204);
  EXPECT_EQ(pre.header("access-control-allow-origin"), "*");
  EXPECT_NE(pre.header("access-control-allow-headers").find("Authorization"), std::string::npos);
  EXPECT_NE(pre.header("access-control-allow-headers").find("Range"), std::string::npos);
  auto r = get(modelPath() + "/versions/1/nodes/0", {{"Origin", "http://viewer.example"}});
  EXPECT_NE(r.header("access-control-expose-headers").find("ETag"), std::string::npos);
  EXPECT_NE(r.header("access-control-expose-headers").find("Content-Range"), std::string::npos);
}

TEST_F(ServerHttpTest, compareServesTheBundlesComparePageWhenItHasOne) {
  std::ofstream(dir_.path() / "web" / "compare.html") << "<!doctype html><title>compare</title>";
  startServer();
  auto page = get("/compare?left=1@1&right=1@2");
  EXPECT_EQ(page.status, 200);
  EXPECT_EQ(page.header("content-type"), "text/html; charset=utf-8");
  EXPECT_EQ(page.body, "<!doctype html><title>compare</title>");
  EXPECT_EQ(get("/compare.html").body, page.body);
  EXPECT_EQ(get("/compare/1").status, 404);  // not an SPA route: a file that does not exist
}

TEST_F(ServerHttpTest, corsCanBeRestrictedToOneOrigin) {
  startServer({"--cors", "https://museum.example"});
  auto r = get("/api/health", {{"Origin", "https://museum.example"}});
  EXPECT_EQ(r.header("access-control-allow-origin"), "https://museum.example");
  EXPECT_EQ(r.header("vary"), "Origin");
}

TEST_F(ServerHttpTest, staticWebClientHasMimeTypesAndSpaRoutes) {
  startServer();
  auto root = get("/");
  EXPECT_EQ(root.status, 200);
  EXPECT_EQ(root.header("content-type"), "text/html; charset=utf-8");
  EXPECT_EQ(root.body, "<!doctype html><title>patina</title>");
  EXPECT_EQ(get("/view/1").body, root.body);
  EXPECT_EQ(get("/upload").body, root.body);
  EXPECT_EQ(get("/compare?left=1&right=2").body, root.body);  // no compare.html in this bundle
  auto js = get("/assets/app-1.js");
  EXPECT_EQ(js.header("content-type"), "text/javascript; charset=utf-8");
  EXPECT_EQ(js.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(get("/draco.wasm").header("content-type"), "application/wasm");
  EXPECT_EQ(get("/nope.js").status, 404);
  EXPECT_EQ(get("/", {{"If-None-Match", root.header("etag")}}).status, 304);
}

TEST_F(ServerHttpTest, hotspotEditsNeedTheCurrentEtagSoConcurrentEditsGet412) {
  startServer();
  std::string base = modelPath() + "/hotspots";
  json spot = {{"position", {1.5, 2, 3}},
               {"normal", {0, 0, 2}},
               {"title", "Left eye"},
               {"body", "Painted <script>alert(1)</script>**twice**"},
               {"kind", "link"},
               {"target", "https://museum.example/igea"},
               {"ordinal", 2}};
  auto created = httpRequest(server_.port(), http::verb::post, base, spot.dump(), staffJson());
  ASSERT_EQ(created.status, 201) << created.body;
  json h = created.json();
  EXPECT_EQ(h["body"], "Painted alert(1)**twice**");
  EXPECT_EQ(h["normal"], json({0.0, 0.0, 1.0}));
  std::string etag = created.header("etag");
  std::string url = base + "/" + std::to_string(h["id"].get<int>());
  EXPECT_EQ(get(url).header("etag"), etag);

  // Two editors start from the same ETag: the first wins, the second gets 412.
  json edit_a = spot, edit_b = spot;
  edit_a["title"] = "Left eye (restored)";
  edit_b["title"] = "Right eye";
  auto a = httpRequest(server_.port(), http::verb::put, url, edit_a.dump(),
                       as(staff_, {{"Content-Type", "application/json"}, {"If-Match", etag}}));
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_NE(a.header("etag"), etag);
  auto b = httpRequest(server_.port(), http::verb::put, url, edit_b.dump(),
                       as(staff_, {{"Content-Type", "application/json"}, {"If-Match", etag}}));
  EXPECT_EQ(b.status, 412);
  EXPECT_EQ(b.json()["error"]["message"], "hotspot " + std::to_string(h["id"].get<int>()) + " changed (revision 2)");
  EXPECT_EQ(get(url).json()["title"], "Left eye (restored)");
  auto blind = httpRequest(server_.port(), http::verb::put, url, edit_b.dump(), staffJson());
  EXPECT_EQ(blind.status, 428);
  EXPECT_EQ(httpRequest(server_.port(), http::verb::delete_, url, "", as(staff_, {{"If-Match", etag}})).status, 412);
  EXPECT_EQ(
      httpRequest(server_.port(), http::verb::delete_, url, "", as(staff_, {{"If-Match", a.header("etag")}})).status,
      204);
  EXPECT_EQ(get(url).status, 404);
}

TEST_F(ServerHttpTest, hotspotsAreValidatedAndOrdered) {
  startServer();
  std::string base = modelPath() + "/hotspots";
  auto post = [&](const json& body) {
    return httpRequest(server_.port(), http::verb::post, base, body.dump(), staffJson());
  };
  struct Case {
    json body;
    std::string message;
  };
  std::vector<Case> cases = {
      {{{"title", "x"}}, "hotspot.position: is required"},
      {{{"position", {1, 2}}, {"title", "x"}}, "hotspot.position: must be an array of 3 numbers"},
      {{{"position", {1, "2", 3}}, {"title", "x"}}, "hotspot.position[1]: must be a finite number"},
      {{{"position", {1, 2, 3}}, {"title", ""}}, "hotspot.title: must have 1 to 200 characters"},
      {{{"position", {1, 2, 3}}, {"title", std::string(201, 'a')}}, "hotspot.title: must have 1 to 200 characters"},
      {{{"position", {1, 2, 3}}, {"title", "x"}, {"kind", "video"}},
       "hotspot.kind: must be one of text, image, link, model"},
      {{{"position", {1, 2, 3}}, {"title", "x"}, {"kind", "link"}, {"target", "javascript:alert(1)"}},
       "hotspot.target: must be an http or https URL"},
      {{{"position", {1, 2, 3}}, {"title", "x"}, {"kind", "model"}, {"target", "../2"}},
       "hotspot.target: must be a model id"},
      {{{"position", {1, 2, 3}}, {"title", "x"}, {"normal", {0, 0, 0}}}, "hotspot.normal: must not be zero"},
      {{{"position", {1, 2, 3}}, {"title", "x"}, {"colour", "red"}}, "hotspot.colour: unknown field"},
  };
  for (const auto& c : cases) {
    auto r = post(c.body);
    EXPECT_EQ(r.status, 400) << c.body.dump();
    EXPECT_EQ(r.json()["error"]["message"], c.message) << c.body.dump();
  }
  // 1e400 is not finite.
  auto inf =
      httpRequest(server_.port(), http::verb::post, base, R"({"position":[1e400,0,0],"title":"x"})", staffJson());
  EXPECT_EQ(inf.status, 400);
  ASSERT_EQ(post({{"position", {0, 0, 0}}, {"title", "second"}, {"ordinal", 2}}).status, 201);
  ASSERT_EQ(post({{"position", {0, 0, 0}}, {"title", "first"}, {"ordinal", 1}}).status, 201);
  auto list = get(base).json()["hotspots"];
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0]["title"], "first");
  EXPECT_EQ(list[1]["title"], "second");
}

TEST_F(ServerHttpTest, layoutIsSchemaCheckedAndGuardedByItsEtag) {
  startServer();
  std::string url = modelPath() + "/layout";
  EXPECT_EQ(get(url).status, 404);
  json layout = {{"version", 1},
                 {"panels",
                  {{{"id", "main"}, {"kind", "viewer"}, {"x", 0}, {"y", 0}, {"w", 0.5}, {"h", 1}},
                   {{"id", "side"}, {"kind", "viewer"}, {"model", 1}}}},
                 {"sync", json::array({json::array({"main", "side"})})},
                 {"buttons", {{{"label", "Reset"}, {"action", "resetView"}}}}};
  auto first = httpRequest(server_.port(), http::verb::put, url, layout.dump(), staffJson());
  ASSERT_EQ(first.status, 200) << first.body;
  std::string etag = first.header("etag");
  EXPECT_EQ(get(url).json(), layout);
  EXPECT_EQ(httpRequest(server_.port(), http::verb::put, url, layout.dump(), staffJson()).status, 428);
  layout["buttons"][0]["label"] = "Home";
  EXPECT_EQ(httpRequest(server_.port(), http::verb::put, url, layout.dump(),
                        as(staff_, {{"Content-Type", "application/json"}, {"If-Match", etag}}))
                .status,
            200);
  auto stale = httpRequest(server_.port(), http::verb::put, url, layout.dump(),
                           as(staff_, {{"Content-Type", "application/json"}, {"If-Match", etag}}));
  EXPECT_EQ(stale.status, 412);
  EXPECT_EQ(stale.json()["error"]["message"], "layout of model 1 changed (revision 2)");
  json bad = {{"panels", {{{"id", "a"}, {"kind", "viewer"}}}}, {"sync", json::array({json::array({"a", "b"})})}};
  auto r = httpRequest(server_.port(), http::verb::put, url, bad.dump(), staffJson());
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.json()["error"]["message"], "layout.sync[0]: names a panel that does not exist");
  json bad_button = {{"buttons", {{{"label", "Go"}, {"action", "link"}, {"target", "file:///etc/passwd"}}}}};
  EXPECT_EQ(
      httpRequest(server_.port(), http::verb::put, url, bad_button.dump(), staffJson()).json()["error"]["message"],
      "layout.buttons[0].target: must be an http or https URL");
}

// The one-second bound of issue 4 is a latency (tests/bench/timing_checks.sh asserts it with
// PATINA_TIMING=1); ctest asserts that each heartbeat is pushed, in order, without a poll.
TEST_F(ServerHttpTest, webSocketPushesJobProgress) {
  const bool timing = std::getenv("PATINA_TIMING") && std::string(std::getenv("PATINA_TIMING")) == "1";
  const auto wait = timing ? std::chrono::milliseconds(1000) : std::chrono::milliseconds(30000);
  startServer();
  auto catalog = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite").value();
  auto job = catalog->enqueueJob(model_, "{}");
  WsClient ws(server_.port(), staff_);
  ws.send({{"type", "subscribe"}, {"job", job->id}});
  auto first = ws.read(std::chrono::milliseconds(2000));
  ASSERT_EQ(first.header["type"], "job");
  EXPECT_EQ(first.header["job"]["state"], "queued");
  ASSERT_TRUE(catalog->claimJob("w", 60000)->has_value());
  for (double progress : {0.25, 0.5, 0.75}) {
    auto written = std::chrono::steady_clock::now();
    ASSERT_TRUE(catalog->heartbeat(job->id, "w", 60000, "buildHierarchy", progress, "[]").isOk());
    json seen;
    do {
      seen = ws.read(wait).header;  // throws (fails) past `wait`
    } while (seen["job"]["progress"] != progress);
    if (timing) EXPECT_LT(std::chrono::steady_clock::now() - written, std::chrono::milliseconds(1000));
    EXPECT_EQ(seen["job"]["stage"], "buildHierarchy");
  }
  ws.close();
}

TEST_F(ServerHttpTest, webSocketServesChunkRequestsAndReportsBadOnes) {
  startServer();
  WsClient ws(server_.port());
  std::string base = modelPath() + "/versions/1/nodes/";
  ws.send({{"type", "request"}, {"id", 1}, {"url", base + "0"}, {"priority", 1}});
  ws.send({{"type", "request"}, {"id", 2}, {"url", base + "1"}, {"priority", 9}});
  ws.send({{"type", "request"}, {"id", 3}, {"url", base + "5"}, {"priority", 0}});
  ws.send({{"type", "request"}, {"id", 4}, {"url", "/etc/passwd"}});
  ws.send({{"type", "subscribe"}, {"job", 1}});
  ws.send({{"type", "bogus"}});
  std::map<int, WsClient::Message> got;
  std::vector<std::string> errors;
  for (int i = 0; i < 6; ++i) {
    auto m = ws.read(std::chrono::milliseconds(3000));
    if (m.header["type"] == "error") {
      if (m.header["id"].is_number()) got[m.header["id"].get<int>()] = m;
      errors.push_back(m.header["message"]);
      continue;
    }
    got[m.header["id"].get<int>()] = m;
  }
  EXPECT_EQ(got[1].payload, chunkBytes(0));
  EXPECT_EQ(got[2].payload, chunkBytes(1));
  EXPECT_EQ(got[2].header["etag"], "\"" + patina::catalog::sha256Hex(chunkBytes(1)) + "\"");
  EXPECT_EQ(got[3].header["status"], 404);
  EXPECT_EQ(got[3].header["message"], "node 5 not found");
  EXPECT_EQ(got[4].header["message"], "not a chunk URL");
  EXPECT_NE(std::find(errors.begin(), errors.end(), "subscribing to jobs needs a staff token"), errors.end());
  EXPECT_NE(std::find(errors.begin(), errors.end(), "unknown message type 'bogus'"), errors.end());
  ws.close();
}

TEST_F(ServerHttpTest, serverMemoryReturnsToBaselineAfterAThousandWebSocketClients) {
  rlimit lim{};
  getrlimit(RLIMIT_NOFILE, &lim);
  lim.rlim_cur = std::min<rlim_t>(lim.rlim_max, 8192);
  setrlimit(RLIMIT_NOFILE, &lim);  // inherited by the server
  ASSERT_GE(lim.rlim_cur, 2200u) << "needs ~2,100 file descriptors";
  startServer();
  auto catalog = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite").value();
  auto job = catalog->enqueueJob(model_, "{}");
  auto round = [&](int clients) {
    std::vector<std::unique_ptr<WsClient>> all;
    for (int i = 0; i < clients; ++i) {
      all.push_back(std::make_unique<WsClient>(server_.port(), staff_));
      all.back()->send({{"type", "subscribe"}, {"job", job->id}});
    }
    for (auto& c : all) EXPECT_EQ(c->read(std::chrono::milliseconds(10000)).header["type"], "job");
    long peak = rssKb(server_.pid());
    for (auto& c : all) c->close();
    return peak;
  };
  // A first round fills what is bounded by design (allocator arenas, SQLite's page cache, Asio's
  // handler memory); the second must give back everything it took.
  round(1000);
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  long baseline = rssKb(server_.pid());
  long peak = round(1000);
  long after = 0;
  for (int i = 0; i < 40; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    after = rssKb(server_.pid());
    if (after <= baseline + (peak - baseline) / 10 + 1024) break;
  }
  std::cout << "server RSS: baseline " << baseline << " kB, with 1,000 WebSocket subscribers " << peak
            << " kB, after they left " << after << " kB\n";
  RecordProperty("baseline_kb", std::to_string(baseline));
  RecordProperty("peak_kb", std::to_string(peak));
  RecordProperty("after_kb", std::to_string(after));
  EXPECT_GT(peak, baseline) << "1,000 sessions should be visible";
  EXPECT_LE(after, baseline + (peak - baseline) / 10 + 1024)
      << "baseline " << baseline << " kB, peak " << peak << " kB, after " << after << " kB";
}

TEST_F(ServerHttpTest, slowHeadersAreCutOffByTheHeaderTimeout) {
  startServer({"--header-timeout-ms", "400"});
  auto start = std::chrono::steady_clock::now();
  // Starts a request and never finishes its header.
  // The client waits up to 60 s: returning before that means the server closed the connection.
  std::string reply =
      rawExchange(server_.port(), "GET /api/health HTTP/1.1\r\nHost: x\r\nX-Slow: ", std::chrono::milliseconds(60000));
  auto took = std::chrono::steady_clock::now() - start;
  EXPECT_EQ(reply, "") << "the connection is closed, not answered";
  EXPECT_GE(took, std::chrono::milliseconds(350)) << "closed before the header timeout";
  EXPECT_LT(took, std::chrono::milliseconds(60000)) << "closed by the header timeout, not the client's";
  EXPECT_EQ(get("/api/health").status, 200);
}

TEST_F(ServerHttpTest, connectionsPastTheLimitGet503) {
  startServer({"--max-connections", "3"});
  std::vector<std::unique_ptr<net::io_context>> iocs;
  std::vector<std::unique_ptr<tcp::socket>> held;
  for (int i = 0; i < 3; ++i) {
    iocs.push_back(std::make_unique<net::io_context>());
    held.push_back(std::make_unique<tcp::socket>(*iocs.back()));
    held.back()->connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto r = rawExchange(server_.port(), "GET /api/health HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_NE(r.find("503 Service Unavailable"), std::string::npos) << r;
  EXPECT_NE(r.find("too many connections"), std::string::npos);
  held.clear();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(get("/api/health").status, 200);
}

TEST_F(ServerHttpTest, sigtermLetsAnInFlightUploadFinish) {
  startServer();
  std::string body(3u << 20, 'x');
  std::string head =
      "PUT " + modelPath() + "/mesh?filename=big.ply HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
      "\r\nContent-Type: application/octet-stream\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n";
  net::io_context ioc;
  tcp::socket socket(ioc);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
  net::write(socket, net::buffer(head + body.substr(0, 1u << 20)));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ::kill(server_.pid(), SIGTERM);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  net::write(socket, net::buffer(body.substr(1u << 20)));
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  beast::error_code ec;
  http::read(socket, buffer, res, ec);
  EXPECT_FALSE(ec) << ec.message();
  EXPECT_EQ(res.result_int(), 202) << res.body();
  EXPECT_FALSE(res.keep_alive()) << "a stopping server closes the connection";
  int status = server_.stop(0);  // reap; it exits by itself
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  EXPECT_TRUE(fs::exists(dir_.path() / "uploads" / patina::catalog::sha256Hex(body)));
}
