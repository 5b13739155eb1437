// The error boundary (issue 12 item 1): whatever a route throws becomes a JSON 500 naming the
// request, and a route that does not throw is answered as it was.
#include "error_boundary.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include <nlohmann/json.hpp>

namespace patina::server {
namespace {

nlohmann::json bodyOf(const Response& res) { return nlohmann::json::parse(res.body(), nullptr, false); }

TEST(ErrorBoundaryTest, anExceptionBecomesAJson500NamingTheRequest) {
  Response res = guarded("POST", "/api/models/7/hotspots", []() -> Response { throw std::runtime_error("boom"); });
  EXPECT_EQ(res.result_int(), 500);
  EXPECT_EQ(res[http::field::content_type], "application/json");
  EXPECT_EQ(
      bodyOf(res),
      (nlohmann::json{
          {"error", {{"code", "internal"}, {"message", "internal error answering POST /api/models/7/hotspots"}}}}));
}

TEST(ErrorBoundaryTest, aJsonTypeErrorAndANonStandardExceptionAreCaughtToo) {
  Response typed = guarded("PUT", "/x", []() -> Response {
    nlohmann::json doc = {{"kind", 5}};
    return jsonResponse(http::status::ok, {{"kind", doc.value("kind", std::string("text"))}});
  });
  EXPECT_EQ(typed.result_int(), 500);
  Response odd = guarded("GET", "/y", []() -> Response { throw 42; });
  EXPECT_EQ(odd.result_int(), 500);
  EXPECT_EQ(bodyOf(odd)["error"]["message"], "internal error answering GET /y");
}

TEST(ErrorBoundaryTest, aStatusResultBecomesAnInternalStatus) {
  protocol::Status st = guarded("PATCH", "/api/uploads/1", []() -> protocol::Status { throw std::bad_alloc(); });
  EXPECT_EQ(st.code(), protocol::StatusCode::kInternal);
  EXPECT_EQ(st.message(), "internal error answering PATCH /api/uploads/1");
}

TEST(ErrorBoundaryTest, anAnswerWithoutExceptionPassesUnchanged) {
  Response res = guarded("GET", "/api/health", [] { return jsonError(http::status::not_found, "not_found", "no"); });
  EXPECT_EQ(res.result_int(), 404);
  EXPECT_EQ(bodyOf(res)["error"]["message"], "no");
}

}  // namespace
}  // namespace patina::server
