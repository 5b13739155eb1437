// Issue 12 items 1 and 5, against a real patina-server on 127.0.0.1: each request that used to
// kill the process (a wrong JSON type read with a throwing accessor, JSON nested deep enough to
// exhaust the stack) is a 4xx naming the field or the limit, and /api/health stays 200 after
// it; the auth scheme is case-insensitive; a malformed chunked body gets a 400, then close.
#include "server_fixture.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

// `levels` arrays nested around 0: "[[[0]]]" for 3.
std::string nestedArrays(std::size_t levels) { return std::string(levels, '[') + "0" + std::string(levels, ']'); }

}  // namespace

class RequestHardeningTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    startServer();
  }

  HttpResult postJson(const std::string& target, const std::string& body,
                      std::map<std::string, std::string> extra = {}) {
    auto headers = staffJson();
    headers.insert(extra.begin(), extra.end());
    return httpRequest(server_.port(), http::verb::post, target, body, headers);
  }

  void expectServing() {
    auto health = get("/api/health");
    EXPECT_EQ(health.status, 200) << "the server stopped serving";
  }

  static std::string message(const HttpResult& r) { return r.json()["error"].value("message", std::string()); }

  // A complete upload made through tus (POST, then one PATCH with every byte).
  std::string completeUpload(const std::string& bytes) {
    auto created =
        httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                    as(staff_, {{"Tus-Resumable", "1.0.0"}, {"Upload-Length", std::to_string(bytes.size())}}));
    EXPECT_EQ(created.status, 201) << created.body;
    std::string id = created.json().value("id", std::string());
    auto patched = httpRequest(
        server_.port(), http::verb::patch, "/api/uploads/" + id, bytes,
        as(staff_,
           {{"Tus-Resumable", "1.0.0"}, {"Upload-Offset", "0"}, {"Content-Type", "application/offset+octet-stream"}}));
    EXPECT_EQ(patched.status, 204) << patched.body;
    return id;
  }
};

TEST_F(RequestHardeningTest, createHotspotRejectsNumericOrNullKindAndTheServerKeepsServing) {
  for (const char* kind : {"5", "null", "[]"}) {
    auto r =
        postJson(modelPath() + "/hotspots", std::string(R"({"position":[0,0,0],"title":"x","kind":)") + kind + "}");
    EXPECT_EQ(r.status, 400) << kind << ": " << r.body;
    EXPECT_EQ(message(r), "hotspot.kind: must be a string") << kind;
    expectServing();
  }
  auto listed = get(modelPath() + "/hotspots");
  EXPECT_EQ(listed.json()["hotspots"].size(), 0u) << "a refused hot spot is not stored";
}

TEST_F(RequestHardeningTest, updateHotspotRejectsNumericKindAndKeepsTheStoredOne) {
  auto created = postJson(modelPath() + "/hotspots", R"({"position":[0,0,0],"title":"x","kind":"text"})");
  ASSERT_EQ(created.status, 201) << created.body;
  std::string target = modelPath() + "/hotspots/" + std::to_string(created.json()["id"].get<std::int64_t>());
  auto headers = staffJson();
  headers["If-Match"] = created.header("etag");
  auto r =
      httpRequest(server_.port(), http::verb::put, target, R"({"position":[0,0,0],"title":"x","kind":5})", headers);
  EXPECT_EQ(r.status, 400) << r.body;
  EXPECT_EQ(message(r), "hotspot.kind: must be a string");
  expectServing();
  auto stored = get(target);
  EXPECT_EQ(stored.json()["kind"], "text");
  EXPECT_EQ(stored.header("etag"), created.header("etag"));
}

TEST_F(RequestHardeningTest, attachRejectsNonStringAsFilenameAndNameAndTheServerKeepsServing) {
  std::string upload = completeUpload("ply\n");
  struct Case {
    json body;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{{"upload", upload}, {"as", 5}}, "attach.as: must be a string"},
      {{{"upload", upload}, {"as", nullptr}}, "attach.as: must be a string"},
      {{{"upload", upload}, {"filename", 5}}, "attach.filename: must be a string"},
      {{{"upload", upload}, {"as", "mesh"}, {"filename", json::array()}}, "attach.filename: must be a string"},
      {{{"upload", upload}, {"as", "photo"}, {"name", 5}}, "attach.name: must be a string"},
      {{{"upload", 7}}, "attach.upload: must be an upload id"},
  };
  for (const Case& c : cases) {
    auto r = postJson(modelPath() + "/attach", c.body.dump());
    EXPECT_EQ(r.status, 400) << c.body.dump() << ": " << r.body;
    EXPECT_EQ(message(r), c.message) << c.body.dump();
    expectServing();
  }
  auto m = get(modelPath()).json();
  EXPECT_EQ(m["state"], "ready") << "no refused attach enqueued a bake";
}

TEST_F(RequestHardeningTest, deeplyNestedBodiesAre400NamingTheLimitAndTheServerKeepsServing) {
  const std::string limit = "body: nests deeper than the limit of 64 levels";
  // The request of the issue: 85,000 levels (170 KB, under the 1 MiB body limit).
  auto deep_name = postJson("/api/models", R"({"name":)" + nestedArrays(85000) + "}");
  EXPECT_EQ(deep_name.status, 400) << deep_name.body.substr(0, 200);
  EXPECT_EQ(message(deep_name), limit);
  expectServing();
  auto deep_scene = postJson("/api/models", R"({"name":"x","scene":{"version":1,"kind":"object","effects":)" +
                                                std::string(200000, '[') + "}}");
  EXPECT_EQ(deep_scene.status, 400);
  EXPECT_EQ(message(deep_scene), limit);
  expectServing();
  auto deep_bake = postJson(modelPath() + "/bake", R"({"scene":)" + nestedArrays(100000) + "}");
  EXPECT_EQ(deep_bake.status, 400);
  EXPECT_EQ(message(deep_bake), limit);
  expectServing();
  // Brackets inside strings are text, not nesting.
  auto in_string = postJson("/api/models", R"({"name":")" + std::string(100, '[') + R"("})");
  EXPECT_EQ(in_string.status, 201) << in_string.body;
  // The limit itself: the body object plus 63 arrays is read (and refused for its type); one
  // more level is refused for its depth.
  auto at_limit = postJson("/api/models", R"({"name":)" + nestedArrays(63) + "}");
  EXPECT_EQ(at_limit.status, 400);
  EXPECT_EQ(message(at_limit), "model.name: must be a string");
  auto past_limit = postJson("/api/models", R"({"name":)" + nestedArrays(64) + "}");
  EXPECT_EQ(past_limit.status, 400);
  EXPECT_EQ(message(past_limit), limit);
}

TEST_F(RequestHardeningTest, deeplyNestedWebSocketMessageIsAnErrorAndTheConnectionGoesOn) {
  WsClient ws(server_.port());
  json deep = 0;
  for (int i = 0; i < 100; ++i) deep = json::array({deep});
  ws.send({{"type", "request"}, {"id", deep}});
  auto error = ws.read();
  EXPECT_EQ(error.header["type"], "error");
  EXPECT_EQ(error.header["status"], 400);
  EXPECT_EQ(error.header["message"], "message: nests deeper than the limit of 64 levels");
  ws.send({{"type", "request"}, {"id", 1}, {"url", modelPath() + "/versions/1/nodes/1"}, {"priority", 1}});
  auto chunk = ws.read();
  ASSERT_TRUE(chunk.binary) << chunk.header.dump();
  EXPECT_EQ(chunk.payload, chunkBytes(1));
  ws.close();
  expectServing();
}

TEST_F(RequestHardeningTest, bearerSchemeIsCaseInsensitive) {
  const std::string hidden = "/api/models/" + std::to_string(hidden_);
  for (const std::string& scheme : {"Bearer ", "bearer ", "BEARER ", "bEaReR ", "Bearer   "}) {
    auto r = get(hidden, {{"Authorization", scheme + viewer_}});
    EXPECT_EQ(r.status, 200) << "'" << scheme << "': " << r.body;
  }
  for (const std::string& header :
       std::vector<std::string>{"Basic " + viewer_, "Bearer", "Bearer ", "Bearer" + viewer_, "bearer:" + viewer_}) {
    auto r = get(hidden, {{"Authorization", header}});
    EXPECT_EQ(r.status, 401) << "'" << header << "'";
    EXPECT_EQ(message(r), "Authorization must be 'Bearer <token>'") << "'" << header << "'";
  }
  auto unknown = get(hidden, {{"Authorization", "bearer not-a-token"}});
  EXPECT_EQ(unknown.status, 401);
  EXPECT_EQ(message(unknown), "unknown token");
}

TEST_F(RequestHardeningTest, malformedChunkedBodyGets400ThenClose) {
  const std::string before = dumpCatalog(dir_.path() / "patina.sqlite");
  const std::string auth = "Authorization: Bearer " + staff_ + "\r\n";
  // A buffered JSON route and a streamed upload route, each with a chunk size that is not hex.
  for (const std::string& head :
       std::vector<std::string>{"POST /api/models HTTP/1.1\r\nContent-Type: application/json\r\n",
                                "PUT " + modelPath() +
                                    "/mesh?filename=a.ply HTTP/1.1\r\n"
                                    "Content-Type: application/octet-stream\r\n"}) {
    std::string request = head;
    request.append("Host: 127.0.0.1\r\n").append(auth).append("Transfer-Encoding: chunked\r\n\r\n");
    request.append("zz\r\n{\"name\":\"x\"}\r\n0\r\n\r\n");
    std::string answer = rawExchange(server_.port(), request);
    EXPECT_TRUE(answer.starts_with("HTTP/1.1 400 ")) << answer;
    EXPECT_NE(answer.find("Connection: close"), std::string::npos) << answer;
    EXPECT_NE(answer.find("malformed request body"), std::string::npos) << answer;
    expectServing();
  }
  // The connection ends after the answer: a request sent behind the bad body is not answered.
  std::string pipelined = rawExchange(server_.port(), "POST /api/models HTTP/1.1\r\nHost: 127.0.0.1\r\n" + auth +
                                                          "Content-Type: application/json\r\n"
                                                          "Transfer-Encoding: chunked\r\n\r\n"
                                                          "zz\r\n{}\r\n0\r\n\r\n"
                                                          "GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  EXPECT_TRUE(pipelined.starts_with("HTTP/1.1 400 ")) << pipelined;
  EXPECT_EQ(pipelined.find("HTTP/1.1 200"), std::string::npos) << pipelined;
  EXPECT_EQ(dumpCatalog(dir_.path() / "patina.sqlite"), before) << "nothing was stored";
}
