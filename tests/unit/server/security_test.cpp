// Issue 4 "Security": every write route needs a token of the right role; traversal never leaves
// the web root; hostile requests are 4xx and leave the catalog exactly as it was.
#include "server_fixture.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

struct WriteRoute {
  http::verb method;
  std::string target;
  std::string content_type;
  std::string body;
};

}  // namespace

class SecurityTest : public ServerFixture {
 protected:
  std::vector<WriteRoute> writeRoutes() const {
    std::string m = modelPath();
    std::string j = "application/json";
    return {
        {http::verb::post, "/api/models", j, R"({"name":"x"})"},
        {http::verb::put, m + "/mesh?filename=a.ply", "application/octet-stream", "ply"},
        {http::verb::put, m + "/photos/a.jpg", "image/jpeg", "jpg"},
        {http::verb::put, m + "/cameras", j, "{}"},
        {http::verb::post, m + "/attach", j, R"({"upload":"x"})"},
        {http::verb::post, m + "/bake", j, "{}"},
        {http::verb::post, m + "/hotspots", j, R"({"position":[0,0,0],"title":"x"})"},
        {http::verb::put, m + "/hotspots/1", j, R"({"position":[0,0,0],"title":"x"})"},
        {http::verb::delete_, m + "/hotspots/1", "", ""},
        {http::verb::put, m + "/layout", j, "{}"},
        {http::verb::delete_, "/api/jobs/1", "", ""},
        {http::verb::post, "/api/uploads", "", ""},
        {http::verb::patch, "/api/uploads/0123456789abcdef0123456789abcdef", "application/offset+octet-stream", "x"},
        {http::verb::delete_, "/api/uploads/0123456789abcdef0123456789abcdef", "", ""},
        {http::verb::head, "/api/uploads/0123456789abcdef0123456789abcdef", "", ""},
        {http::verb::get, "/api/jobs/1", "", ""},
    };
  }
};

TEST_F(SecurityTest, everyWriteRouteIs401WithoutATokenAnd403WithAViewerToken) {
  startServer();
  std::string before = dumpCatalog(dir_.path() / "patina.sqlite");
  for (const auto& r : writeRoutes()) {
    std::map<std::string, std::string> h;
    if (!r.content_type.empty()) h["Content-Type"] = r.content_type;
    h["Tus-Resumable"] = "1.0.0";
    h["Upload-Length"] = "10";
    h["Upload-Offset"] = "0";
    auto none = httpRequest(server_.port(), r.method, r.target, r.body, h);
    EXPECT_EQ(none.status, 401) << r.target;
    if (r.method != http::verb::head) {
      EXPECT_EQ(none.json()["error"]["code"], "unauthorized") << r.target;
      EXPECT_EQ(none.json()["error"]["message"], "this route needs a staff token") << r.target;
    }
    auto viewer = httpRequest(server_.port(), r.method, r.target, r.body, as(viewer_, h));
    EXPECT_EQ(viewer.status, 403) << r.target;
    if (r.method != http::verb::head) {
      EXPECT_EQ(viewer.json()["error"]["message"], "this route needs a staff token, not viewer") << r.target;
    }
    auto forged = httpRequest(server_.port(), r.method, r.target, r.body, as("pt_forged-token-0000000000000000", h));
    EXPECT_EQ(forged.status, 401) << r.target;
  }
  EXPECT_EQ(dumpCatalog(dir_.path() / "patina.sqlite"), before);
  EXPECT_EQ(httpRequest(server_.port(), http::verb::post, "/api/models", R"({"name":"x"})",
                        as(admin_, {{"Content-Type", "application/json"}}))
                .status,
            201)
      << "admin outranks staff";
}

TEST_F(SecurityTest, traversalNeverLeavesTheWebRoot) {
  startServer();
  std::string before = dumpCatalog(dir_.path() / "patina.sqlite");
  const std::vector<std::string> targets = {"/../secret.txt",
                                            "/%2e%2e/secret.txt",
                                            "/%2E%2E%2Fsecret.txt",
                                            "/assets/../../secret.txt",
                                            "/assets/%2e%2e/%2e%2e/secret.txt",
                                            "/..%5csecret.txt",
                                            "/%00",
                                            "/index.html%00.js",
                                            "//etc/passwd",
                                            "/%2fetc%2fpasswd",
                                            "/assets/%2e%2e%2f%2e%2e%2fsecret.txt",
                                            "/./secret.txt",
                                            "/api/models/1/versions/1/nodes/..%2f..%2f..%2fsecret.txt",
                                            "/api/models/..%2f..%2fsecret.txt",
                                            "/api/models/1/versions/%2e%2e/index.json",
                                            "/api/models/1%00/hotspots",
                                            "/api/../secret.txt",
                                            "/view/../../secret.txt"};
  for (const auto& t : targets) {
    auto r = rawExchange(server_.port(), "GET " + t + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
    ASSERT_GE(r.size(), 12u) << t;
    int status = std::stoi(r.substr(9, 3));
    EXPECT_GE(status, 400) << t;
    EXPECT_LT(status, 500) << t;
    EXPECT_EQ(r.find("outside the web root"), std::string::npos) << t << " leaked the file";
    EXPECT_EQ(r.find("root:"), std::string::npos) << t;
  }
  // An absolute-form target is not a path either.
  auto abs = rawExchange(server_.port(), "GET http://x/../secret.txt HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(abs.find("outside the web root"), std::string::npos);
  // A symlink inside the web root that points out is refused too.
  fs::create_symlink(dir_.path() / "secret.txt", dir_.path() / "web" / "link.txt");
  auto link = get("/link.txt");
  EXPECT_EQ(link.status, 400);
  EXPECT_EQ(link.body.find("outside the web root"), std::string::npos);
  EXPECT_EQ(dumpCatalog(dir_.path() / "patina.sqlite"), before);
}

TEST_F(SecurityTest, hostileRequestsAre4xxAndLeaveTheCatalogUnchanged) {
  startServer({"--max-upload-bytes", "1000000"});
  std::string before = dumpCatalog(dir_.path() / "patina.sqlite");
  std::string m = modelPath();
  auto json_headers = staffJson();
  struct Case {
    std::string what;
    http::verb method;
    std::string target;
    std::string body;
    std::map<std::string, std::string> headers;
    int status;
    std::string message;
  };
  std::string sql = "x'); DROP TABLE models; --";
  std::vector<Case> cases = {
      {"malformed JSON", http::verb::post, "/api/models", R"({"name": "a",)", json_headers, 400,
       "body is not valid JSON"},
      {"JSON array", http::verb::post, "/api/models", "[1,2]", json_headers, 400, "body must be a JSON object"},
      {"oversized JSON", http::verb::post, "/api/models", "{\"name\":\"" + std::string(2u << 20, 'a') + "\"}",
       json_headers, 413, "request body exceeds 1048576 bytes"},
      {"invalid UTF-8", http::verb::post, "/api/models", "{\"name\":\"caf\xc3\x28\"}", json_headers, 400,
       "body is not valid UTF-8"},
      {"SQL in a name with a bad scene", http::verb::post, "/api/models",
       json{{"name", sql},
            {"scene", {{"version", 1}, {"kind", "object"}, {"effects", {{"ambientOcclusion", {{"rays", 0}}}}}}}}
           .dump(),
       json_headers, 400, "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got 0"},
      {"control characters in a name", http::verb::post, "/api/models", json{{"name", "a\x01"}}.dump(), json_headers,
       400, "model.name: must not contain control characters"},
      {"unknown field", http::verb::post, "/api/models", json{{"name", "a"}, {"owner", sql}}.dump(), json_headers, 400,
       "model."
       "owner: unknown field"},
      {"SQL in a model id", http::verb::get, "/api/models/1%20OR%201=1", "", {}, 404, "model '1 OR 1=1' not found"},
      {"SQL in a job id", http::verb::get, "/api/jobs/1;DROP%20TABLE%20jobs", "", as(staff_), 404,
       "job '1;DROP TABLE jobs' not found"},
      {"SQL in an upload id", http::verb::head, "/api/uploads/x'%20OR%20'1'='1", "",
       as(staff_, {{"Tus-Resumable", "1.0.0"}}), 404, ""},
      {"SQL in a hotspot id", http::verb::put, m + "/hotspots/1'--", R"({"position":[0,0,0],"title":"x"})",
       as(staff_, {{"Content-Type", "application/json"}, {"If-Match", "\"h1-r1\""}}), 404, "hotspot '1'--' not found"},
      {"text/plain JSON", http::verb::post, "/api/models", R"({"name":"a"})",
       as(staff_, {{"Content-Type", "text/plain"}}), 415, "expected Content-Type: application/json"},
      {"JSON as a mesh", http::verb::put, m + "/mesh?filename=a.ply", "{}",
       as(staff_, {{"Content-Type", "application/json"}}), 415,
       "a mesh is sent as application/octet-stream, model/*, text/plain or (a scan of several files) application/zip"},
      {"traversal in a mesh file name", http::verb::put, m + "/mesh?filename=../../x.ply", "ply",
       as(staff_, {{"Content-Type", "application/octet-stream"}}), 400,
       "filename: must be a file name of letters, digits, '.', '-', '_'"},
      {"traversal in a photo name", http::verb::put, m + "/photos/..%2f..%2fx.jpg", "jpg",
       as(staff_, {{"Content-Type", "image/jpeg"}}), 400, "path is not allowed"},
      {"odd photo name", http::verb::put, m + "/photos/a%20b;c.jpg", "jpg",
       as(staff_, {{"Content-Type", "image/jpeg"}}), 400,
       "photo name: must be a file name of letters, digits, '.', '-', '_'"},
      {"oversized upload", http::verb::put, m + "/mesh?filename=a.ply", std::string(1000001, 'p'),
       as(staff_, {{"Content-Type", "application/octet-stream"}}), 413, "upload exceeds the limit of 1000000 bytes"},
      {"empty upload", http::verb::put, m + "/mesh?filename=a.ply", "",
       as(staff_, {{"Content-Type", "application/octet-stream"}}), 400, "upload is empty"},
      {"tus without its header", http::verb::post, "/api/uploads", "", as(staff_, {{"Upload-Length", "10"}}), 412,
       "Tus-Resumable: 1.0.0 is required"},
      {"tus upload too large", http::verb::post, "/api/uploads", "",
       as(staff_, {{"Tus-Resumable", "1.0.0"}, {"Upload-Length", "1000001"}}), 413,
       "Upload-Length exceeds the limit of 1000000 bytes"},
      {"tus negative length", http::verb::post, "/api/uploads", "",
       as(staff_, {{"Tus-Resumable", "1.0.0"}, {"Upload-Length", "-5"}}), 400,
       "Upload-Length: must be a non-negative integer"},
      {"no route", http::verb::get, "/api/nothing", "", {}, 404, "no route for /api/nothing"},
      {"wrong method", http::verb::delete_, "/api/models", "", as(staff_), 405, "DELETE is not allowed on /api/models"},
      {"bad bearer form",
       http::verb::get,
       "/api/jobs/1",
       "",
       {{"Authorization", "Basic YTpi"}},
       401,
       "Authorization must be 'Bearer <token>'"},
      {"bake without a mesh", http::verb::post, "/api/models/" + std::to_string(hidden_) + "/bake", "", as(staff_), 409,
       "model " + std::to_string(hidden_) + " has no mesh yet"},
      {"websocket without upgrade", http::verb::get, "/api/ws", "", {}, 426, "GET /api/ws needs a WebSocket upgrade"},
  };
  for (const auto& c : cases) {
    auto r = httpRequest(server_.port(), c.method, c.target, c.body, c.headers);
    EXPECT_EQ(r.status, c.status) << c.what << ": " << r.body;
    if (!c.message.empty()) EXPECT_EQ(r.json()["error"]["message"], c.message) << c.what;
  }
  // 1 MB of headers.
  auto big = rawExchange(server_.port(),
                         "GET /api/health HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(1u << 20, 'a') + "\r\n\r\n");
  EXPECT_NE(big.find("431 Request Header Fields Too Large"), std::string::npos) << big.substr(0, 200);
  // Garbage instead of HTTP.
  auto garbage = rawExchange(server_.port(), std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03\r\n\r\n", 15));
  EXPECT_NE(garbage.find("400 Bad Request"), std::string::npos);
  // Content-Length larger than what arrives: no upload row, no file.
  rawExchange(server_.port(),
              "PUT " + m + "/mesh?filename=a.ply HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
                  "\r\nContent-Type: application/octet-stream\r\nContent-Length: 5000\r\n\r\nonly a few bytes",
              std::chrono::milliseconds(300));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(dumpCatalog(dir_.path() / "patina.sqlite"), before);
  // The cut-off PUT's pending blob goes with its request (uploads/ exists only once the blob
  // store has written there).
  int files = 0;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir_.path() / "uploads", ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    files += it->is_regular_file() ? 1 : 0;
  }
  EXPECT_EQ(files, 0) << "no upload file is left behind";
}
