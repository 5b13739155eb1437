// Issue 19 items 1, 4, 5 through a real patina-server (SQLite, and PostgreSQL as pg.*): the token
// lifecycle (an admin creates, lists and revokes tokens; a revoked or expired token gets 401 on
// HTTP and its open WebSocket is closed with the reason), admin-only routes (403 for staff), the
// audit log (exactly one row per write, none per read), and the heavy routes' rate limit (429
// with Retry-After past the burst, then served again after waiting that long).
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

class StaffIntegrationTest : public ::testing::Test {
 protected:
  void start(const std::vector<std::string>& extra = {}) {
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk()) << catalog.status().toString();
    admin_ = catalog.value()->createToken(patina::catalog::Role::kAdmin, "root")->first;
    server_.start(dir_.path(), extra);
  }
  std::map<std::string, std::string> auth(const std::string& token, bool json_body = false) const {
    std::map<std::string, std::string> h = {{"Authorization", "Bearer " + token}};
    if (json_body) h["Content-Type"] = "application/json";
    return h;
  }
  HttpResult request(http::verb method, const std::string& target, const std::string& token = "",
                     const std::string& body = "") {
    return httpRequest(server_.port(), method, target, body,
                       token.empty() ? std::map<std::string, std::string>{} : auth(token, !body.empty()));
  }
  // A token made through the API; returns (id, secret).
  std::pair<std::int64_t, std::string> makeToken(const std::string& role, const std::string& label,
                                                 std::optional<std::int64_t> expires = std::nullopt) {
    json body = {{"role", role}, {"label", label}};
    if (expires) body["expires"] = *expires;
    HttpResult r = request(http::verb::post, "/api/tokens", admin_, body.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return {r.json().value("id", std::int64_t{0}), r.json().value("token", std::string())};
  }
  static std::int64_t nowMs() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
  // Reads until the server closes the WebSocket; its close frame.
  static websocket::close_reason awaitClose(WsClient& ws) {
    for (int i = 0; i < 100; ++i) {
      if (!ws.tryRead(std::chrono::milliseconds(5000))) break;
    }
    return ws.closeReason();
  }

  TempDir dir_{"staff"};
  ServerProcess server_;
  std::string admin_;
};

TEST_F(StaffIntegrationTest, adminCreatesListsAndRevokesTokensAndARevokedTokenIsRefusedAndItsWebSocketClosed) {
  start();
  auto [id, secret] = makeToken("staff", "Reading room");
  ASSERT_FALSE(secret.empty());
  HttpResult list = request(http::verb::get, "/api/tokens", admin_);
  ASSERT_EQ(list.status, 200) << list.body;
  bool found = false;
  for (const json& t : list.json()) {
    EXPECT_FALSE(t.contains("token")) << "a listing never shows a secret";
    EXPECT_EQ(list.body.find(secret), std::string::npos);
    if (t["id"] == id) {
      found = true;
      EXPECT_EQ(t["label"], "Reading room");
      EXPECT_EQ(t["role"], "staff");
      EXPECT_TRUE(t["revoked"].is_null());
      EXPECT_TRUE(t["expires"].is_null());
    }
  }
  EXPECT_TRUE(found);

  EXPECT_EQ(request(http::verb::get, "/api/jobs/424242", secret).status, 404);  // authenticated, no such job
  WsClient ws(server_.port(), secret);
  ASSERT_EQ(request(http::verb::delete_, "/api/tokens/" + std::to_string(id), admin_).status, 204);
  HttpResult refused = request(http::verb::get, "/api/jobs/424242", secret);
  EXPECT_EQ(refused.status, 401);
  EXPECT_NE(refused.body.find("token revoked"), std::string::npos) << refused.body;
  auto start = std::chrono::steady_clock::now();
  websocket::close_reason reason = awaitClose(ws);
  auto waited = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start);
  EXPECT_EQ(reason.code, websocket::close_code::policy_error);
  EXPECT_EQ(std::string(reason.reason.c_str()), "token revoked");
  std::cout << "revoked token's WebSocket closed after " << waited.count() << " ms\n";

  list = request(http::verb::get, "/api/tokens", admin_);
  for (const json& t : list.json()) {
    if (t["id"] == id) EXPECT_TRUE(t["revoked"].is_number_integer());
  }
  EXPECT_EQ(request(http::verb::delete_, "/api/tokens/999999", admin_).status, 404);
}

TEST_F(StaffIntegrationTest, anExpiredTokenIsRefusedAndItsWebSocketClosed) {
  start();
  auto [id, secret] = makeToken("viewer", "Short visit", nowMs() + 1500);
  EXPECT_EQ(request(http::verb::get, "/api/models", secret).status, 200);
  WsClient ws(server_.port(), secret);
  websocket::close_reason reason = awaitClose(ws);
  EXPECT_EQ(reason.code, websocket::close_code::policy_error);
  EXPECT_EQ(std::string(reason.reason.c_str()), "token expired");
  HttpResult refused = request(http::verb::get, "/api/models", secret);
  EXPECT_EQ(refused.status, 401);
  EXPECT_NE(refused.body.find("token expired"), std::string::npos) << refused.body;
  // An expiry in the past and a bad role are refused, naming the member.
  HttpResult past = request(http::verb::post, "/api/tokens", admin_,
                            json{{"role", "staff"}, {"label", "x"}, {"expires", nowMs() - 1000}}.dump());
  EXPECT_EQ(past.status, 400);
  EXPECT_NE(past.body.find("token.expires"), std::string::npos) << past.body;
  HttpResult role = request(http::verb::post, "/api/tokens", admin_, json{{"role", "owner"}, {"label", "x"}}.dump());
  EXPECT_EQ(role.status, 400);
  EXPECT_NE(role.body.find("token.role"), std::string::npos) << role.body;
}

TEST_F(StaffIntegrationTest, adminRoutesAnswer403ToStaffAndViewers) {
  start();
  std::string staff = makeToken("staff", "staff").second;
  std::string viewer = makeToken("viewer", "viewer").second;
  for (const std::string& token : {staff, viewer}) {
    EXPECT_EQ(request(http::verb::get, "/api/tokens", token).status, 403);
    EXPECT_EQ(request(http::verb::get, "/api/audit", token).status, 403);
    EXPECT_EQ(request(http::verb::post, "/api/tokens", token, json{{"role", "admin"}, {"label", "me"}}.dump()).status,
              403);
    EXPECT_EQ(request(http::verb::delete_, "/api/tokens/1", token).status, 403);
  }
  EXPECT_EQ(request(http::verb::get, "/api/tokens").status, 401);
}

TEST_F(StaffIntegrationTest, everyWriteLeavesExactlyOneAuditRowAndReadsNone) {
  start();
  auto [staff_id, staff] = makeToken("staff", "Curator");                                                // write 1
  HttpResult model = request(http::verb::post, "/api/models", staff, json{{"name", "Minerva"}}.dump());  // 2
  ASSERT_EQ(model.status, 201) << model.body;
  std::string id = std::to_string(model.json()["id"].get<std::int64_t>());
  EXPECT_EQ(request(http::verb::post, "/api/models/" + id + "/bake", staff, "{}").status, 409);     // 3: no mesh yet
  EXPECT_EQ(request(http::verb::delete_, "/api/jobs/424242", staff).status, 404);                   // 4
  EXPECT_EQ(request(http::verb::post, "/api/models", "", json{{"name", "x"}}.dump()).status, 401);  // 5
  EXPECT_EQ(request(http::verb::post, "/api/models", "pt_not_a_token_at_all_000000", "{}").status, 401);   // 6
  EXPECT_EQ(request(http::verb::delete_, "/api/tokens/" + std::to_string(staff_id), admin_).status, 204);  // 7
  // Reads leave none.
  EXPECT_EQ(request(http::verb::get, "/api/models", staff).status, 401);  // revoked by now: a read all the same
  EXPECT_EQ(request(http::verb::get, "/api/tokens", admin_).status, 200);
  EXPECT_EQ(request(http::verb::get, "/api/models/" + id).status, 200);

  HttpResult audit = request(http::verb::get, "/api/audit?limit=1000", admin_);
  ASSERT_EQ(audit.status, 200) << audit.body;
  json rows = audit.json();
  ASSERT_EQ(rows.size(), 7u) << rows.dump(1);
  struct Want {
    std::string token, method, route, target;
    int status;
  };
  std::vector<Want> want = {// newest first
                            {"root", "DELETE", "/api/tokens/{tid}", std::to_string(staff_id), 204},
                            {"anonymous", "POST", "/api/models", "", 401},
                            {"anonymous", "POST", "/api/models", "", 401},
                            {"Curator", "DELETE", "/api/jobs/{job}", "424242", 404},
                            {"Curator", "POST", "/api/models/{id}/bake", id, 409},
                            {"Curator", "POST", "/api/models", "", 201},
                            {"root", "POST", "/api/tokens", "", 201}};
  for (std::size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(rows[i]["token"], want[i].token) << i;
    EXPECT_EQ(rows[i]["method"], want[i].method) << i;
    EXPECT_EQ(rows[i]["route"], want[i].route) << i;
    EXPECT_EQ(rows[i]["target"], want[i].target) << i;
    EXPECT_EQ(rows[i]["status"], want[i].status) << i;
    EXPECT_TRUE(rows[i]["at"].is_number_integer());
  }
  // Paging: before the third row's id come the four older ones.
  HttpResult page =
      request(http::verb::get, "/api/audit?limit=2&before=" + std::to_string(rows[2]["id"].get<int>()), admin_);
  ASSERT_EQ(page.status, 200);
  ASSERT_EQ(page.json().size(), 2u);
  EXPECT_EQ(page.json()[0]["id"], rows[3]["id"]);
  EXPECT_EQ(request(http::verb::get, "/api/audit?limit=0", admin_).status, 400);
}

TEST_F(StaffIntegrationTest, aBurstOverTheRateLimitGets429WithRetryAfterAndIsServedAfterWaiting) {
  start({"--rate-per-minute", "60", "--rate-burst", "3"});
  std::string staff = makeToken("staff", "Uploader").second;
  HttpResult model = request(http::verb::post, "/api/models", staff, json{{"name", "Limits"}}.dump());
  ASSERT_EQ(model.status, 201);
  std::string bake = "/api/models/" + std::to_string(model.json()["id"].get<std::int64_t>()) + "/bake";
  for (int i = 0; i < 3; ++i) EXPECT_EQ(request(http::verb::post, bake, staff, "{}").status, 409) << i;
  HttpResult limited = request(http::verb::post, bake, staff, "{}");
  ASSERT_EQ(limited.status, 429) << limited.body;
  int retry_after = std::stoi(limited.header("retry-after"));
  EXPECT_GE(retry_after, 1);
  // Light routes are not limited.
  EXPECT_EQ(request(http::verb::get, "/api/models", staff).status, 200);
  std::this_thread::sleep_for(std::chrono::seconds(retry_after));
  EXPECT_EQ(request(http::verb::post, bake, staff, "{}").status, 409);
}

}  // namespace
