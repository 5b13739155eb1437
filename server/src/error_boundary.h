// The error boundary: the one place where an exception thrown while answering a request (a
// route handler, a streamed body's sink, a static file) or a WebSocket message becomes an
// answer. The exception is logged to stderr with the request it broke and the client gets a
// JSON 500 ({"error":{"code":"internal","message":"internal error answering METHOD PATH"}});
// the connection and the server go on serving. A handler is expected never to throw (bodies
// are read with type-checked accessors); the boundary keeps a missed case from killing the
// process.
#pragma once

#include <exception>
#include <string_view>
#include <type_traits>
#include <utility>

#include "http_util.h"
#include "router.h"

namespace patina::server {

// Logs "patina-server: internal error answering METHOD PATH: WHAT" to stderr and returns the
// 500 the client gets.
Response internalErrorAnswer(std::string_view method, std::string_view path, std::string_view what);
// The same, as a Status (for BodySink::write).
protocol::Status internalErrorStatus(std::string_view method, std::string_view path, std::string_view what);

// Runs `answer` (returning a Response, a Status, or anything a Response converts to) inside
// the boundary.
template <class Answer>
std::invoke_result_t<Answer> guarded(std::string_view method, std::string_view path, Answer&& answer) {
  using Result = std::invoke_result_t<Answer>;
  auto failed = [&](std::string_view what) -> Result {
    if constexpr (std::is_same_v<Result, protocol::Status>) {
      return internalErrorStatus(method, path, what);
    } else {
      return Result(internalErrorAnswer(method, path, what));
    }
  };
  try {
    return std::forward<Answer>(answer)();
  } catch (const std::exception& e) {
    return failed(e.what());
  } catch (...) {
    return failed("a non-standard exception");
  }
}

// The boundary at each place the session calls into a route (method and path name the
// request in the log and the 500).
Response answerRoute(const Route& route, RequestContext& ctx);
std::variant<Response, std::unique_ptr<BodySink>> openRouteSink(const Route& route, RequestContext& ctx);
protocol::Status writeSink(BodySink& sink, const RequestContext& ctx, const char* data, std::size_t size);
Response finishSink(BodySink& sink, RequestContext& ctx);

}  // namespace patina::server
