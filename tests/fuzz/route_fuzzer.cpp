// libFuzzer target for the API routes (issue 12 item 1): the input's first byte picks a route
// of the real route table, the second the caller's role; the rest is the request body (JSON for
// buffered routes, the streamed bytes for uploads). The request goes through the real router
// and the server's error boundary into a real catalog (a SQLite file in a temporary directory
// holding a model, a hot spot, a layout and uploads), as patina-server would run it. Any
// answer must be a 1xx-4xx: a 5xx (the boundary's included, which means a handler threw)
// aborts, and so does an error body that is not JSON.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "error_boundary.h"
#include "routes.h"
#include "server_context.h"

namespace {

namespace fs = std::filesystem;
using namespace patina;
using namespace patina::server;

struct Fixture {
  ServerContext context;
  std::int64_t model = 0;
  std::int64_t hotspot = 0;
  std::int64_t job = 0;
  std::string upload;          // a complete upload (attach)
  std::string partial_upload;  // a partial tus upload (PATCH)
  std::optional<catalog::Token> staff, viewer;
};

void require(bool ok, const char* what) {
  if (!ok) {
    std::cerr << "route_fuzzer: setup failed: " << what << "\n";
    std::abort();
  }
}

// The fuzzed model with its inputs, a hot spot, a layout and a job; made again when an input
// deleted it (DELETE /api/models/{id}), so every route keeps reaching its body handling.
void makeModel(Fixture& f) {
  ServerContext& ctx = f.context;
  auto model = ctx.catalog->createModel("fuzz", R"({"version":1,"kind":"object"})", true);
  require(model.isOk(), "model");
  f.model = model->id;
  require(
      ctx.catalog
          ->setModelInputs(f.model, R"({"mesh":{"sha256":"00","size":1,"filename":"m.ply"},"photos":{"p.jpg":"00"}})")
          .isOk(),
      "inputs");
  catalog::Hotspot h;
  h.model_id = f.model;
  h.title = "fuzz";
  auto hotspot = ctx.catalog->createHotspot(h);
  require(hotspot.isOk(), "hotspot");
  f.hotspot = hotspot->id;
  require(ctx.catalog->putLayout(f.model, R"({"version":1})", 0).isOk(), "layout");
  auto job = ctx.catalog->enqueueJob(f.model, "{}");
  require(job.isOk(), "job");
  f.job = job->id;
}

// Built once and never destroyed (still reachable at exit, so LeakSanitizer is quiet).
Fixture& fixture() {
  static Fixture* f = [] {
    auto* fx = new Fixture;
    fs::path dir = fs::temp_directory_path() / ("patina-route-fuzzer-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    for (const char* sub : {"uploads", "uploads/tmp", "uploads/partial", "models", "staging"}) {
      fs::create_directories(dir / sub);
    }
    ServerContext& ctx = fx->context;
    ctx.options.data_dir = dir;
    ctx.options.limits.upload_bytes = 1 << 20;
    auto opened = catalog::Catalog::open(dir / "patina.sqlite");
    require(opened.isOk(), "catalog");
    ctx.catalog = std::move(opened).value();
    ctx.blobs = std::make_unique<blobstore::LocalBlobStore>(dir);
    ctx.versions = std::make_unique<VersionCache>(16u << 20);
    ctx.responses = std::make_unique<ImmutableResponseCache>(16u << 20);
    ctx.jobs = std::make_unique<JobWatcher>(*ctx.catalog);
    registerApiRoutes(ctx.router);
    auto staff = ctx.catalog->createToken(catalog::Role::kStaff, "fuzz");
    auto viewer = ctx.catalog->createToken(catalog::Role::kViewer, "fuzz");
    require(staff.isOk() && viewer.isOk(), "tokens");
    fx->staff = staff->second;
    fx->viewer = viewer->second;
    makeModel(*fx);
    auto upload = ctx.catalog->recordCompleteUpload(std::string(64, 'a'), 1, "mesh.ply");
    require(upload.isOk(), "upload");
    fx->upload = upload->id;
    auto partial = ctx.catalog->createUpload(1 << 20, "part.ply", "{}");
    require(partial.isOk(), "partial upload");
    fx->partial_upload = partial->id;
    return fx;
  }();
  return *f;
}

// The value of a {param} of a route pattern.
std::string paramValue(const Fixture& f, const std::string& segment) {
  if (segment == "{id}") return std::to_string(f.model);
  if (segment == "{hid}") return std::to_string(f.hotspot);
  if (segment == "{job}") return std::to_string(f.job);
  if (segment == "{version}") return "1";
  if (segment == "{node}") return "0";
  if (segment == "{name}") return "p.jpg";
  if (segment == "{upload}") return f.partial_upload;
  return "1";
}

void check(const Response& res, const std::string& what) {
  if (res.result_int() >= 500) {
    std::cerr << "route_fuzzer: " << what << " answered " << res.result_int() << ": " << res.body() << "\n";
    std::abort();
  }
  if (res.result_int() >= 400 && nlohmann::json::parse(res.body(), nullptr, false).is_discarded()) {
    std::cerr << "route_fuzzer: " << what << " answered " << res.result_int() << " without a JSON body\n";
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  Fixture& f = fixture();
  ServerContext& server = f.context;
  // What an earlier input deleted or finished is made again, so every route keeps reaching
  // its body handling: the hot spot (DELETE), the partial tus upload (DELETE, or a PATCH that
  // completed it).
  if (!server.catalog->model(f.model).isOk()) makeModel(f);
  if (!server.catalog->hotspot(f.model, f.hotspot).isOk()) {
    catalog::Hotspot h;
    h.model_id = f.model;
    h.title = "fuzz";
    auto hotspot = server.catalog->createHotspot(h);
    require(hotspot.isOk(), "hotspot");
    f.hotspot = hotspot->id;
  }
  auto partial = server.catalog->upload(f.partial_upload);
  if (!partial.isOk() || partial->state != "partial") {
    auto created = server.catalog->createUpload(1 << 20, "part.ply", "{}");
    require(created.isOk(), "partial upload");
    f.partial_upload = created->id;
  }
  const auto& routes = server.router.routes();
  const Route& picked = routes[data[0] % routes.size()];
  std::string path;
  for (const std::string& segment : picked.segments) {
    path += "/" + (segment.starts_with("{") ? paramValue(f, segment) : segment);
  }
  std::vector<std::string> params;
  bool path_exists = false;
  const Route* route = server.router.match(picked.method, path, params, path_exists);
  if (route == nullptr) std::abort();  // every registered route is reachable through the router

  RequestContext ctx{server, {}, path, {}, params, {}, {}};
  ctx.header.method(route->method);
  ctx.header.target(path);
  ctx.header.set(http::field::content_type, "application/json");
  ctx.header.set("Tus-Resumable", "1.0.0");
  ctx.header.set("Upload-Length", "16");
  if (route->body == BodyPolicy::kStreamed) ctx.header.set(http::field::content_type, "application/octet-stream");
  if (route->body == BodyPolicy::kStreamed && route->pattern == "/api/uploads/{upload}") {
    ctx.header.set(http::field::content_type, "application/offset+octet-stream");
    auto upload = server.catalog->upload(f.partial_upload);
    if (upload.isOk()) ctx.header.set("Upload-Offset", std::to_string(upload->offset));
  }
  // A hot spot's current revision, so PUT and DELETE get past If-Match to the body.
  auto hotspot = server.catalog->hotspot(f.model, f.hotspot);
  if (hotspot.isOk() && route->pattern.find("{hid}") != std::string::npos) {
    ctx.header.set(http::field::if_match,
                   "\"h" + std::to_string(f.hotspot) + "-r" + std::to_string(hotspot->revision) + "\"");
  }
  auto layout = server.catalog->layout(f.model);
  if (layout.isOk() && route->pattern.ends_with("/layout")) {
    ctx.header.set(http::field::if_match,
                   "\"l" + std::to_string(f.model) + "-r" + std::to_string(layout->revision) + "\"");
  }
  switch (data[1] % 4) {
    case 0: break;
    case 1: ctx.token = f.viewer; break;
    default: ctx.token = f.staff; break;
  }
  const std::string what = std::string(http::to_string(route->method)) + " " + path;
  const char* body = reinterpret_cast<const char*>(data + 2);
  const std::size_t body_size = size - 2;

  if (route->body != BodyPolicy::kStreamed) {
    if (route->body == BodyPolicy::kBuffered) ctx.body.assign(body, body_size);
    check(answerRoute(*route, ctx), what);
    return 0;
  }
  auto opened = openRouteSink(*route, ctx);
  if (auto* refusal = std::get_if<Response>(&opened)) {
    check(*refusal, what);
    return 0;
  }
  std::unique_ptr<BodySink> sink = std::move(std::get<std::unique_ptr<BodySink>>(opened));
  // The body arrives in two pieces, as a socket would deliver it.
  std::size_t half = body_size / 2;
  protocol::Status st = writeSink(*sink, ctx, body, half);
  if (st.isOk()) st = writeSink(*sink, ctx, body + half, body_size - half);
  if (!st.isOk()) {
    sink->abort();
    check(jsonError(st), what);
    return 0;
  }
  check(finishSink(*sink, ctx), what);
  return 0;
}
