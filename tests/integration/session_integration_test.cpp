// Issue 19 item 2 through a real patina-server (SQLite, and PostgreSQL as pg.*): sign-in for the
// web pages. A token is exchanged (POST /api/session) for a session cookie (HttpOnly,
// SameSite=Strict, Secure only when a trusted proxy says the request came over TLS) and a CSRF
// token; cookie-authenticated writes need X-CSRF-Token, requests from another origin are refused,
// logout ends the session; a revoked or expired token ends its cookie sessions and closes their
// WebSockets; API clients authenticate a WebSocket by a first message, and a token in the URL is
// refused with a reason.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <sstream>
#include <thread>

#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

// The Set-Cookie line of cookie `name` among the lines of a response's set-cookie header.
std::string setCookieLine(const HttpResult& r, const std::string& name) {
  std::istringstream lines(r.header("set-cookie"));
  for (std::string line; std::getline(lines, line);) {
    if (line.starts_with(name + "=")) return line;
  }
  return "";
}
// The cookie's value in its Set-Cookie line.
std::string cookieValueOf(const std::string& line) {
  std::size_t eq = line.find('='), semi = line.find(';');
  return eq == std::string::npos ? "" : line.substr(eq + 1, semi == std::string::npos ? semi : semi - eq - 1);
}
bool hasAttribute(const std::string& line, const std::string& attribute) {
  return line.find("; " + attribute + ";") != std::string::npos || line.ends_with("; " + attribute);
}

class SessionIntegrationTest : public ::testing::Test {
 protected:
  struct SignIn {
    std::string cookie;  // the Cookie header value: both cookies
    std::string csrf;
    HttpResult answer;
  };

  void start(const std::vector<std::string>& extra = {}) {
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk()) << catalog.status().toString();
    admin_ = catalog.value()->createToken(patina::catalog::Role::kAdmin, "root")->first;
    server_.start(dir_.path(), extra);
  }
  HttpResult request(http::verb method, const std::string& target, const std::map<std::string, std::string>& headers,
                     const std::string& body = "") {
    return httpRequest(server_.port(), method, target, body, headers);
  }
  std::pair<std::int64_t, std::string> makeToken(const std::string& role, const std::string& label,
                                                 std::optional<std::int64_t> expires = std::nullopt) {
    json body = {{"role", role}, {"label", label}};
    if (expires) body["expires"] = *expires;
    HttpResult r = request(http::verb::post, "/api/tokens",
                           {{"Authorization", "Bearer " + admin_}, {"Content-Type", "application/json"}}, body.dump());
    EXPECT_EQ(r.status, 201) << r.body;
    return {r.json().value("id", std::int64_t{0}), r.json().value("token", std::string())};
  }
  SignIn signIn(const std::string& token, std::map<std::string, std::string> headers = {}) {
    headers["Content-Type"] = "application/json";
    SignIn out;
    out.answer = request(http::verb::post, "/api/session", headers, json{{"token", token}}.dump());
    std::string session = cookieValueOf(setCookieLine(out.answer, "patina_session"));
    out.csrf = cookieValueOf(setCookieLine(out.answer, "patina_csrf"));
    out.cookie = "patina_session=" + session + "; patina_csrf=" + out.csrf;
    return out;
  }
  // Headers of a cookie-authenticated JSON write, with the CSRF token unless `csrf` is "".
  static std::map<std::string, std::string> cookieWrite(const SignIn& s, const std::string& csrf) {
    std::map<std::string, std::string> h = {{"Cookie", s.cookie}, {"Content-Type", "application/json"}};
    if (!csrf.empty()) h["X-CSRF-Token"] = csrf;
    return h;
  }
  static std::int64_t nowMs() {
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
  static websocket::close_reason awaitClose(WsClient& ws) {
    for (int i = 0; i < 100; ++i) {
      if (!ws.tryRead(std::chrono::milliseconds(5000))) break;
    }
    return ws.closeReason();
  }
  // Waits for the close and reports how long it took.
  static websocket::close_reason timedClose(WsClient& ws, const char* what) {
    auto start = std::chrono::steady_clock::now();
    websocket::close_reason reason = awaitClose(ws);
    auto waited = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - start);
    std::cout << what << ": WebSocket closed after " << waited.count() << " ms\n";
    return reason;
  }

  TempDir dir_{"session"};
  ServerProcess server_;
  std::string admin_;
};

TEST_F(SessionIntegrationTest, aCookieSessionReadsAndWritesWithCsrfAndLogoutEndsIt) {
  start();
  auto [id, staff] = makeToken("staff", "Curator");
  SignIn s = signIn(staff);
  ASSERT_EQ(s.answer.status, 204) << s.answer.body;
  EXPECT_EQ(s.answer.header("cache-control"), "no-store");
  // The cookies' flags: the session is HttpOnly, the CSRF token readable; both SameSite=Strict,
  // Path=/, and not Secure over plain HTTP.
  const std::string session_line = setCookieLine(s.answer, "patina_session");
  const std::string csrf_line = setCookieLine(s.answer, "patina_csrf");
  EXPECT_TRUE(hasAttribute(session_line, "HttpOnly")) << session_line;
  EXPECT_TRUE(hasAttribute(session_line, "SameSite=Strict")) << session_line;
  EXPECT_TRUE(hasAttribute(session_line, "Path=/")) << session_line;
  EXPECT_FALSE(hasAttribute(session_line, "Secure")) << session_line;
  EXPECT_FALSE(hasAttribute(csrf_line, "HttpOnly")) << csrf_line;
  EXPECT_TRUE(hasAttribute(csrf_line, "SameSite=Strict")) << csrf_line;
  EXPECT_EQ(session_line.find(staff), std::string::npos) << "the cookie is not the token";
  ASSERT_FALSE(s.csrf.empty());

  // Who am I, by the cookie.
  HttpResult me = request(http::verb::get, "/api/session", {{"Cookie", s.cookie}});
  ASSERT_EQ(me.status, 200) << me.body;
  EXPECT_EQ(me.json()["label"], "Curator");
  EXPECT_EQ(me.json()["role"], "staff");
  EXPECT_EQ(me.json()["id"], id);
  EXPECT_EQ(me.json()["via"], "cookie");
  EXPECT_GT(me.json()["expires"].get<std::int64_t>(), nowMs());
  EXPECT_EQ(request(http::verb::get, "/api/session", {}).status, 401);

  // A write with the CSRF token is served; without it, or with another one, 403 naming why.
  HttpResult created =
      request(http::verb::post, "/api/models", cookieWrite(s, s.csrf), json{{"name", "Cookie model"}}.dump());
  EXPECT_EQ(created.status, 201) << created.body;
  HttpResult no_csrf = request(http::verb::post, "/api/models", cookieWrite(s, ""), json{{"name", "x"}}.dump());
  EXPECT_EQ(no_csrf.status, 403);
  EXPECT_NE(no_csrf.body.find("needs the X-CSRF-Token header"), std::string::npos) << no_csrf.body;
  HttpResult wrong = request(http::verb::post, "/api/models", cookieWrite(s, "0123456789abcdef0123456789abcdef"),
                             json{{"name", "x"}}.dump());
  EXPECT_EQ(wrong.status, 403);
  EXPECT_NE(wrong.body.find("X-CSRF-Token does not match the session"), std::string::npos) << wrong.body;
  // The CSRF cookie alone is not a credential: without the session cookie the write is anonymous.
  HttpResult csrf_only =
      request(http::verb::post, "/api/models",
              {{"Cookie", "patina_csrf=" + s.csrf}, {"X-CSRF-Token", s.csrf}, {"Content-Type", "application/json"}},
              json{{"name", "x"}}.dump());
  EXPECT_EQ(csrf_only.status, 401) << csrf_only.body;

  // Another origin is refused, with the session cookie and for a sign-in; this one's is served.
  auto cross = cookieWrite(s, s.csrf);
  cross["Origin"] = "https://evil.example";
  HttpResult refused = request(http::verb::post, "/api/models", cross, json{{"name", "x"}}.dump());
  EXPECT_EQ(refused.status, 403);
  EXPECT_NE(refused.body.find("from another origin is refused (Origin: https://evil.example)"), std::string::npos)
      << refused.body;
  EXPECT_EQ(request(http::verb::get, "/api/session", {{"Cookie", s.cookie}, {"Origin", "null"}}).status, 403);
  EXPECT_EQ(signIn(staff, {{"Origin", "https://evil.example"}}).answer.status, 403);
  auto same = cookieWrite(s, s.csrf);
  same["Origin"] = "http://127.0.0.1";
  EXPECT_EQ(request(http::verb::post, "/api/models", same, json{{"name", "Same origin"}}.dump()).status, 201);

  // Bearer writes need no CSRF token, as before.
  EXPECT_EQ(request(http::verb::post, "/api/models",
                    {{"Authorization", "Bearer " + staff}, {"Content-Type", "application/json"}},
                    json{{"name", "Bearer model"}}.dump())
                .status,
            201);

  // A cookie WebSocket; logout ends the session, clears both cookies and closes the socket.
  WsClient ws(server_.port(), "", 0, {{"Cookie", s.cookie}, {"Origin", "http://127.0.0.1"}});
  ws.send({{"type", "subscribe"}, {"job", 424242}});  // staff may subscribe: a 404 for the job
  auto answer = ws.tryRead(std::chrono::milliseconds(5000));
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->header["status"], 404) << answer->header.dump();
  HttpResult logout = request(http::verb::delete_, "/api/session", {{"Cookie", s.cookie}, {"X-CSRF-Token", s.csrf}});
  EXPECT_EQ(logout.status, 204) << logout.body;
  EXPECT_TRUE(hasAttribute(setCookieLine(logout, "patina_session"), "Max-Age=0")) << logout.header("set-cookie");
  EXPECT_TRUE(hasAttribute(setCookieLine(logout, "patina_csrf"), "Max-Age=0")) << logout.header("set-cookie");
  websocket::close_reason reason = timedClose(ws, "signed out");
  EXPECT_EQ(reason.code, websocket::close_code::policy_error);
  EXPECT_EQ(std::string(reason.reason.c_str()), "signed out");
  HttpResult after = request(http::verb::get, "/api/session", {{"Cookie", s.cookie}});
  EXPECT_EQ(after.status, 401);
  EXPECT_EQ(request(http::verb::post, "/api/models", cookieWrite(s, s.csrf), json{{"name", "x"}}.dump()).status, 401);

  // The sign-in, the writes and the logout are audited under the token's label.
  HttpResult audit = request(http::verb::get, "/api/audit?limit=50", {{"Authorization", "Bearer " + admin_}});
  ASSERT_EQ(audit.status, 200);
  int sign_ins = 0, logouts = 0;
  for (const json& row : audit.json()) {
    if (row["route"] == "/api/session" && row["method"] == "POST" && row["status"] == 204) {
      ++sign_ins;
      EXPECT_EQ(row["token"], "Curator");
      EXPECT_EQ(row["client"], "127.0.0.1");
    }
    if (row["route"] == "/api/session" && row["method"] == "DELETE") ++logouts;
  }
  EXPECT_EQ(sign_ins, 1);
  EXPECT_EQ(logouts, 1);
}

TEST_F(SessionIntegrationTest, aBadSignInIsRefusedNamingWhy) {
  start();
  auto bad = [&](const std::string& body) {
    return request(http::verb::post, "/api/session", {{"Content-Type", "application/json"}}, body);
  };
  HttpResult unknown = bad(json{{"token", "pt_not_a_token_at_all_000000"}}.dump());
  EXPECT_EQ(unknown.status, 401);
  EXPECT_NE(unknown.body.find("unknown token"), std::string::npos) << unknown.body;
  HttpResult missing = bad("{}");
  EXPECT_EQ(missing.status, 400);
  EXPECT_NE(missing.body.find("session.token: must be a non-empty string"), std::string::npos) << missing.body;
  HttpResult extra = bad(json{{"token", "x"}, {"role", "admin"}}.dump());
  EXPECT_EQ(extra.status, 400);
  EXPECT_NE(extra.body.find("session.role: unknown field"), std::string::npos) << extra.body;
  auto [id, staff] = makeToken("staff", "Gone");
  ASSERT_EQ(
      request(http::verb::delete_, "/api/tokens/" + std::to_string(id), {{"Authorization", "Bearer " + admin_}}).status,
      204);
  HttpResult revoked = bad(json{{"token", staff}}.dump());
  EXPECT_EQ(revoked.status, 401);
  EXPECT_NE(revoked.body.find("token revoked"), std::string::npos) << revoked.body;
  // A stale or made-up session cookie is no credential, and no error on public routes.
  EXPECT_EQ(request(http::verb::get, "/api/models", {{"Cookie", "patina_session=0123abcd"}}).status, 200);
  EXPECT_EQ(request(http::verb::get, "/api/session", {{"Cookie", "patina_session=0123abcd"}}).status, 401);
}

TEST_F(SessionIntegrationTest, aRevokedTokensCookieSessionIs401AndItsCookieWebSocketClosed) {
  start();
  auto [id, staff] = makeToken("staff", "Revoked soon");
  SignIn s = signIn(staff);
  ASSERT_EQ(s.answer.status, 204) << s.answer.body;
  WsClient ws(server_.port(), "", 0, {{"Cookie", s.cookie}});
  ASSERT_EQ(
      request(http::verb::delete_, "/api/tokens/" + std::to_string(id), {{"Authorization", "Bearer " + admin_}}).status,
      204);
  HttpResult refused = request(http::verb::get, "/api/session", {{"Cookie", s.cookie}});
  EXPECT_EQ(refused.status, 401);
  EXPECT_NE(refused.body.find("token revoked"), std::string::npos) << refused.body;
  EXPECT_TRUE(hasAttribute(setCookieLine(refused, "patina_session"), "Max-Age=0")) << "the dead cookie is cleared";
  websocket::close_reason reason = timedClose(ws, "revoked token's cookie session");
  EXPECT_EQ(reason.code, websocket::close_code::policy_error);
  EXPECT_EQ(std::string(reason.reason.c_str()), "token revoked");
}

TEST_F(SessionIntegrationTest, anExpiredTokensCookieSessionEndsWithItAndItsCookieWebSocketClosed) {
  start();
  auto [id, viewer] = makeToken("viewer", "Short visit", nowMs() + 1500);
  SignIn s = signIn(viewer);
  ASSERT_EQ(s.answer.status, 204) << s.answer.body;
  HttpResult me = request(http::verb::get, "/api/session", {{"Cookie", s.cookie}});
  ASSERT_EQ(me.status, 200) << me.body;
  EXPECT_LE(me.json()["expires"].get<std::int64_t>(), me.json()["tokenExpires"].get<std::int64_t>())
      << "a session never outlives its token";
  WsClient ws(server_.port(), "", 0, {{"Cookie", s.cookie}});
  websocket::close_reason reason = timedClose(ws, "expired token's cookie session");
  EXPECT_EQ(reason.code, websocket::close_code::policy_error);
  EXPECT_EQ(std::string(reason.reason.c_str()), "token expired");
  EXPECT_EQ(request(http::verb::get, "/api/session", {{"Cookie", s.cookie}}).status, 401);
}

TEST_F(SessionIntegrationTest, aWebSocketAuthenticatesByAFirstMessageAndAWrongOneClosesWithAReason) {
  start();
  std::string staff = makeToken("staff", "Worker client").second;
  WsClient ok(server_.port(), staff);
  EXPECT_EQ(ok.role(), "staff");
  ok.send({{"type", "subscribe"}, {"job", 424242}});
  auto answer = ok.tryRead(std::chrono::milliseconds(5000));
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->header["status"], 404) << "authenticated: the job is looked up, " << answer->header.dump();

  WsClient wrong(server_.port());
  wrong.send({{"type", "auth"}, {"token", "pt_not_a_token_at_all_000000"}});
  websocket::close_reason reason = awaitClose(wrong);
  EXPECT_EQ(reason.code, websocket::close_code::policy_error);
  EXPECT_EQ(std::string(reason.reason.c_str()), "unknown token");

  WsClient late(server_.port());
  late.send({{"type", "cancel"}, {"id", 1}});
  late.send({{"type", "auth"}, {"token", staff}});
  reason = awaitClose(late);
  EXPECT_EQ(std::string(reason.reason.c_str()), "auth must be the first message");

  // Anonymous sockets still read public chunks; a staff subscription needs a token.
  WsClient anonymous(server_.port());
  anonymous.send({{"type", "subscribe"}, {"job", 424242}});
  answer = anonymous.tryRead(std::chrono::milliseconds(5000));
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->header["status"], 401) << answer->header.dump();
}

TEST_F(SessionIntegrationTest, aTokenInTheWebSocketUrlOrACrossSiteCookieUpgradeIsRefused) {
  start();
  std::string staff = makeToken("staff", "Old client").second;
  // A token in the URL: the socket opens and is closed at once, saying what to do instead.
  net::io_context ioc;
  websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), server_.port()));
  ws.handshake("127.0.0.1", "/api/ws?token=" + staff);
  beast::flat_buffer buffer;
  beast::error_code ec;
  ws.read(buffer, ec);
  EXPECT_EQ(ec, websocket::error::closed);
  EXPECT_EQ(ws.reason().code, websocket::close_code::policy_error);
  EXPECT_NE(std::string(ws.reason().reason.c_str()).find("a token in the URL is refused"), std::string::npos)
      << ws.reason().reason.c_str();

  // The session cookie on an upgrade from another origin (cross-site WebSocket hijacking): 403.
  SignIn s = signIn(staff);
  ASSERT_EQ(s.answer.status, 204);
  EXPECT_THROW(WsClient(server_.port(), "", 0, {{"Cookie", s.cookie}, {"Origin", "https://evil.example"}}),
               boost::system::system_error);
}

TEST_F(SessionIntegrationTest, cookiesAreSecureOnlyWhenATrustedProxySaysTls) {
  start();
  std::string staff = makeToken("staff", "Proxy").second;
  SignIn untrusted = signIn(staff, {{"X-Forwarded-Proto", "https"}});
  ASSERT_EQ(untrusted.answer.status, 204);
  EXPECT_FALSE(hasAttribute(setCookieLine(untrusted.answer, "patina_session"), "Secure"))
      << "without --trust-proxy the header is ignored";
  // X-Forwarded-For is ignored too: the audit row has the peer's address.
  HttpResult audit = request(http::verb::get, "/api/audit?limit=1", {{"Authorization", "Bearer " + admin_}});
  ASSERT_EQ(audit.status, 200);
  EXPECT_EQ(audit.json()[0]["client"], "127.0.0.1");
}

TEST_F(SessionIntegrationTest, behindATrustedProxyCookiesAreSecureOverTlsAndTheForwardedAddressIsTheClient) {
  start({"--trust-proxy"});
  std::string staff = makeToken("staff", "Proxy").second;
  SignIn tls = signIn(staff, {{"X-Forwarded-Proto", "https"}, {"X-Forwarded-For", "203.0.113.7, 198.51.100.2"}});
  ASSERT_EQ(tls.answer.status, 204) << tls.answer.body;
  EXPECT_TRUE(hasAttribute(setCookieLine(tls.answer, "patina_session"), "Secure"));
  EXPECT_TRUE(hasAttribute(setCookieLine(tls.answer, "patina_csrf"), "Secure"));
  SignIn plain = signIn(staff, {{"X-Forwarded-Proto", "http"}});
  ASSERT_EQ(plain.answer.status, 204);
  EXPECT_FALSE(hasAttribute(setCookieLine(plain.answer, "patina_session"), "Secure"));
  HttpResult audit = request(http::verb::get, "/api/audit?limit=2", {{"Authorization", "Bearer " + admin_}});
  ASSERT_EQ(audit.status, 200);
  EXPECT_EQ(audit.json()[0]["client"], "127.0.0.1") << "no X-Forwarded-For: the peer";
  EXPECT_EQ(audit.json()[1]["client"], "198.51.100.2") << "the address the proxy saw";
  // The proxy's Host decides the same-origin check: X-Forwarded-Host.
  auto headers = cookieWrite(tls, tls.csrf);
  headers["Origin"] = "https://archive.example";
  headers["X-Forwarded-Host"] = "archive.example";
  EXPECT_EQ(request(http::verb::post, "/api/models", headers, json{{"name", "Proxied"}}.dump()).status, 201);
}

// `patina-server token create ARGS...`: its exit status and what it printed (stdout, then stderr).
std::pair<int, std::string> tokenCreate(const fs::path& data_dir, const std::string& args) {
  std::string command = binaryPath("patina-server").string() + " token create --data " + data_dir.string() +
                        " --catalog '" + patina::testsupport::catalogUrlFor(data_dir) + "' " + args + " 2>&1";
  FILE* pipe = popen(command.c_str(), "r");
  std::string out;
  char buffer[256];
  while (pipe != nullptr && fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
  int status = pipe != nullptr ? pclose(pipe) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

TEST_F(SessionIntegrationTest, tokenCreateOnTheCommandLineTakesAnExpiryAsADurationOrAUtcDate) {
  start();
  auto [rc, secret] = tokenCreate(dir_.path(), "--role viewer --label Visit --expires 2h");
  ASSERT_EQ(rc, 0) << secret;
  while (!secret.empty() && secret.back() == '\n') secret.pop_back();
  auto [rc2, dated] = tokenCreate(dir_.path(), "--role staff --label Dated --expires 2099-01-31T18:00:00Z");
  ASSERT_EQ(rc2, 0) << dated;
  HttpResult list = request(http::verb::get, "/api/tokens", {{"Authorization", "Bearer " + admin_}});
  ASSERT_EQ(list.status, 200);
  std::map<std::string, json> by_label;
  for (const json& t : list.json()) by_label[t["label"]] = t;
  const std::int64_t in_two_hours = nowMs() + 2 * 3600 * 1000;
  EXPECT_NEAR(static_cast<double>(by_label["Visit"]["expires"].get<std::int64_t>()), static_cast<double>(in_two_hours),
              60'000.0);
  EXPECT_EQ(by_label["Dated"]["expires"], std::int64_t{4073565600000});  // 2099-01-31T18:00:00Z
  EXPECT_EQ(signIn(secret).answer.status, 204) << "the new token signs in";

  auto [bad_rc, bad] = tokenCreate(dir_.path(), "--role viewer --expires soon");
  EXPECT_EQ(bad_rc, 64);
  EXPECT_NE(bad.find("--expires soon: want a duration (30d, 12h, 90m, 3600s) or a UTC date"), std::string::npos) << bad;
  auto [past_rc, past] = tokenCreate(dir_.path(), "--role viewer --expires 2001-01-01");
  EXPECT_EQ(past_rc, 65);
  EXPECT_NE(past.find("--expires 2001-01-01: must lie in the future"), std::string::npos) << past;
}

}  // namespace
