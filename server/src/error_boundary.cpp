#include "error_boundary.h"

#include <iostream>
#include <string>

namespace patina::server {

namespace {

std::string requestName(std::string_view method, std::string_view path) {
  std::string out(method);
  out += ' ';
  out += path;
  return out;
}

void logFailure(const std::string& request, std::string_view what) {
  std::cerr << "patina-server: internal error answering " << request << ": " << what << "\n";
}

}  // namespace

Response internalErrorAnswer(std::string_view method, std::string_view path, std::string_view what) {
  std::string request = requestName(method, path);
  logFailure(request, what);
  return jsonError(http::status::internal_server_error, "internal", "internal error answering " + request);
}

protocol::Status internalErrorStatus(std::string_view method, std::string_view path, std::string_view what) {
  std::string request = requestName(method, path);
  logFailure(request, what);
  return protocol::internalError("internal error answering " + request);
}

Response answerRoute(const Route& route, RequestContext& ctx) {
  return guarded(ctx.header.method_string(), ctx.path, [&] { return route.handle(ctx); });
}

std::variant<Response, std::unique_ptr<BodySink>> openRouteSink(const Route& route, RequestContext& ctx) {
  return guarded(ctx.header.method_string(), ctx.path, [&] { return route.open(ctx); });
}

protocol::Status writeSink(BodySink& sink, const RequestContext& ctx, const char* data, std::size_t size) {
  return guarded(ctx.header.method_string(), ctx.path, [&] { return sink.write(data, size); });
}

Response finishSink(BodySink& sink, RequestContext& ctx) {
  return guarded(ctx.header.method_string(), ctx.path, [&] { return sink.finish(ctx); });
}

}  // namespace patina::server
