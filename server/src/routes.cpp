// API v1 routes (DESIGN.md "HTTP API v1"; protocol/openapi.yaml describes each one).
#include "routes.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>

#include <boost/beast/core/detail/base64.hpp>
#include <nlohmann/json.hpp>

#include "patina/protocol/scene.h"
#include "server_context.h"
#include "upload_store.h"

namespace patina::server {

namespace fs = std::filesystem;
using catalog::Role;
using nlohmann::json;
using protocol::Status;
using protocol::StatusOr;

// ---------------------------------------------------------------------------------------------
// Router

namespace {

// Splits "/a/b/c" into {"a","b","c"} (the raw, still percent-encoded segments).
std::vector<std::string_view> segmentsOf(std::string_view path) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') { ++i; continue; }
    std::size_t j = path.find('/', i);
    if (j == std::string_view::npos) j = path.size();
    out.push_back(path.substr(i, j - i));
    i = j;
  }
  return out;
}

}  // namespace

void Router::add(Route route) {
  for (std::string_view segment : segmentsOf(route.pattern)) route.segments.emplace_back(segment);
  routes_.push_back(std::move(route));
}

const Route* Router::match(http::verb method, const std::string& path, std::vector<std::string>& params,
                           bool& path_exists) const {
  path_exists = false;
  auto want = segmentsOf(path);
  for (const Route& r : routes_) {
    const auto& have = r.segments;
    if (have.size() != want.size()) continue;
    bool ok = true;
    for (std::size_t i = 0; i < have.size() && ok; ++i) {
      ok = have[i].starts_with("{") || have[i] == want[i];
    }
    if (!ok) continue;
    path_exists = true;
    if (r.method == method || (method == http::verb::head && r.method == http::verb::get)) {
      params.clear();
      for (std::size_t i = 0; i < have.size(); ++i) {
        if (have[i].starts_with("{")) params.emplace_back(want[i]);
      }
      return &r;
    }
  }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// Response finishing

void finalizeResponse(ServerContext& server, const http::request_header<>& request, Response& res) {
  res.set(http::field::server, "patina-server");
  const std::string& origin = server.options.cors_origin;
  if (!origin.empty()) {
    res.set(http::field::access_control_allow_origin, origin);
    res.set(http::field::access_control_expose_headers,
            "ETag, Content-Range, Content-Length, Location, Upload-Offset, Upload-Length, Tus-Resumable");
    if (origin != "*") res.set(http::field::vary, "Origin");
  }
  auto ct = res[http::field::content_type];
  if (res.body().size() > 256 && ct.starts_with("application/json") &&
      res[http::field::content_encoding].empty() && acceptsGzip(request[http::field::accept_encoding])) {
    std::string gz = gzipCompress(res.body());
    if (!gz.empty()) {
      res.body() = std::move(gz);
      res.set(http::field::content_encoding, "gzip");
      res.set(http::field::vary, "Accept-Encoding");
    }
  }
  if (res.result() != http::status::not_modified && res.result_int() >= 200) {
    res.content_length(res.body().size());
  }
  if (request.method() == http::verb::head) {
    auto length = res.body().size();
    res.body().clear();
    if (res.result() != http::status::not_modified) res.content_length(length);
  }
}

namespace {

// ---------------------------------------------------------------------------------------------
// Helpers

std::optional<Response> requireRole(const RequestContext& ctx, Role role) {
  if (!ctx.token) {
    return jsonError(http::status::unauthorized, "unauthorized",
                     std::string("this route needs a ") + catalog::roleName(role) + " token");
  }
  if (static_cast<int>(ctx.token->role) < static_cast<int>(role)) {
    return jsonError(http::status::forbidden, "forbidden",
                     std::string("this route needs a ") + catalog::roleName(role) + " token, not " +
                         catalog::roleName(ctx.token->role));
  }
  return std::nullopt;
}

std::optional<Response> requireViewable(const RequestContext& ctx, const catalog::Model& model) {
  if (model.is_public) return std::nullopt;
  return requireRole(ctx, Role::kViewer);
}

// The JSON body of a buffered route: Content-Type, UTF-8, syntax and "must be an object".
StatusOr<json> jsonBody(const RequestContext& ctx, std::optional<Response>& refusal) {
  auto ct = ctx.header[http::field::content_type];
  if (!ct.starts_with("application/json")) {
    refusal = jsonError(http::status::unsupported_media_type, "unsupported",
                        "expected Content-Type: application/json");
    return protocol::unsupported("content type");
  }
  if (!isValidUtf8(ctx.body)) return protocol::invalidArgument("body is not valid UTF-8");
  json doc = json::parse(ctx.body, nullptr, false);
  if (doc.is_discarded()) return protocol::invalidArgument("body is not valid JSON");
  if (!doc.is_object()) return protocol::invalidArgument("body must be a JSON object");
  return doc;
}

StatusOr<std::int64_t> idParam(const RequestContext& ctx, std::size_t i, const char* what) {
  auto id = parseId(ctx.params.at(i));
  if (!id) return protocol::notFound(std::string(what) + " '" + ctx.params.at(i) + "' not found");
  return *id;
}

std::string versionBase(std::int64_t model_id, int number) {
  return "/api/models/" + std::to_string(model_id) + "/versions/" + std::to_string(number) + "/";
}

std::string modelState(ServerContext& server, const catalog::Model& model, std::optional<std::int64_t>& job_id) {
  auto jobs = server.catalog->listJobs(model.id);
  if (jobs.isOk() && !jobs->empty()) {
    const catalog::Job& last = jobs->back();
    job_id = last.id;
    if (last.state == catalog::JobState::kQueued || last.state == catalog::JobState::kRunning) {
      return catalog::jobStateName(last.state);
    }
    if (last.state == catalog::JobState::kFailed && !model.current_version) return "failed";
  }
  return model.current_version ? "ready" : (jobs.isOk() && !jobs->empty() ? "failed" : "empty");
}

json modelJson(ServerContext& server, const catalog::Model& model) {
  json out = {{"id", model.id}, {"name", model.name}, {"public", model.is_public}};
  out["scene"] = json::parse(model.scene_json, nullptr, false);
  std::optional<std::int64_t> job_id;
  out["state"] = modelState(server, model, job_id);
  out["job"] = job_id ? json(*job_id) : json(nullptr);
  out["version"] = nullptr;
  out["index"] = nullptr;
  out["attributes"] = json::array();
  out["stats"] = json::object();
  if (model.current_version) {
    auto version = server.catalog->version(*model.current_version);
    if (version.isOk()) {
      out["version"] = version->number;
      out["index"] = versionBase(model.id, version->number) + "index.json";
      auto open = server.versions->get(*server.catalog, server.options.data_dir, model.id, version->number);
      if (open.isOk()) {
        json index = json::parse(open.value()->file->indexJson(), nullptr, false);
        if (index.is_object()) {
          if (index.contains("attributes")) out["attributes"] = index["attributes"];
          std::uint64_t bytes = 0, nodes = 0, finest = 0;
          if (index["nodes"].is_array()) {
            for (const auto& n : index["nodes"]) {
              ++nodes;
              bytes += n.value("bytes", 0ull);
              if (n["patches"].is_array()) {
                for (const auto& p : n["patches"]) {
                  if (p["child"].is_null()) finest += p.value("triangles", 0ull);
                }
              }
            }
          }
          out["stats"] = {{"nodes", nodes}, {"bytes", bytes}, {"triangles", finest}};
        }
      }
    }
  }
  return out;
}

StatusOr<catalog::Model> modelParam(RequestContext& ctx, std::size_t i = 0) {
  PATINA_ASSIGN_OR_RETURN(std::int64_t id, idParam(ctx, i, "model"));
  return ctx.server.catalog->model(id);
}

// Unwraps a StatusOr or returns its error response from the handler.
#define PATINA_TRY_HTTP(lhs, expr)                      \
  auto PATINA_CONCAT_(r_, __LINE__) = (expr);            \
  if (!PATINA_CONCAT_(r_, __LINE__).isOk()) return jsonError(PATINA_CONCAT_(r_, __LINE__).status()); \
  lhs = std::move(PATINA_CONCAT_(r_, __LINE__)).value()

#define PATINA_REFUSE(opt_response)       \
  do {                                    \
    if (auto refusal_ = (opt_response)) return std::move(*refusal_); \
  } while (false)

// The JSON body or its 4xx.
#define PATINA_JSON_BODY(lhs, ctx)                                        \
  std::optional<Response> PATINA_CONCAT_(refusal_, __LINE__);             \
  auto PATINA_CONCAT_(b_, __LINE__) = jsonBody(ctx, PATINA_CONCAT_(refusal_, __LINE__)); \
  if (PATINA_CONCAT_(refusal_, __LINE__)) return std::move(*PATINA_CONCAT_(refusal_, __LINE__)); \
  if (!PATINA_CONCAT_(b_, __LINE__).isOk()) return jsonError(PATINA_CONCAT_(b_, __LINE__).status()); \
  lhs = std::move(PATINA_CONCAT_(b_, __LINE__)).value()

std::string sanitizeName(const json& value, const char* field, Status& status, std::size_t max_chars) {
  if (!value.is_string()) {
    status = protocol::invalidArgument(std::string(field) + ": must be a string");
    return {};
  }
  std::string s = value.get<std::string>();
  std::size_t chars = 0;
  for (unsigned char c : s) chars += (c & 0xc0) != 0x80;
  if (chars == 0 || chars > max_chars) {
    status = protocol::invalidArgument(std::string(field) + ": must have 1 to " + std::to_string(max_chars) +
                                       " characters");
    return {};
  }
  for (unsigned char c : s) {
    if (c < 0x20 || c == 0x7f) {
      status = protocol::invalidArgument(std::string(field) + ": must not contain control characters");
      return {};
    }
  }
  return s;
}

// Enqueues a bake of the model's current inputs and scene.
StatusOr<catalog::Job> enqueueBake(ServerContext& server, const catalog::Model& model) {
  json inputs = json::parse(model.inputs_json, nullptr, false);
  if (!inputs.is_object() || !inputs.contains("mesh")) {
    return protocol::failedPrecondition("model " + std::to_string(model.id) + " has no mesh yet");
  }
  inputs["scene"] = json::parse(model.scene_json, nullptr, false);
  return server.catalog->enqueueJob(model.id, inputs.dump());
}

StatusOr<catalog::Job> attachMesh(ServerContext& server, const catalog::Model& model, const std::string& sha256,
                                  std::uint64_t size, const std::string& filename) {
  json inputs = json::parse(model.inputs_json, nullptr, false);
  if (!inputs.is_object()) inputs = json::object();
  inputs["mesh"] = {{"sha256", sha256}, {"size", size}, {"filename", filename}};
  PATINA_RETURN_IF_ERROR(server.catalog->setModelInputs(model.id, inputs.dump()));
  PATINA_ASSIGN_OR_RETURN(catalog::Model updated, server.catalog->model(model.id));
  return enqueueBake(server, updated);
}

bool isSafeName(std::string_view name) {
  if (name.empty() || name.size() > 100 || name[0] == '.') return false;
  for (char c : name) {
    bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '.' ||
              c == '-' || c == '_';
    if (!ok) return false;
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Streamed bodies

// PUT of a whole file: hashed while streamed, then attached to the model.
class PutUploadSink : public BodySink {
 public:
  enum class Kind { kMesh, kPhoto, kCameras };
  PutUploadSink(std::unique_ptr<StreamingUpload> upload, Kind kind, std::int64_t model_id, std::string name)
      : upload_(std::move(upload)), kind_(kind), model_id_(model_id), name_(std::move(name)) {}

  Status write(const char* data, std::size_t size) override { return upload_->write(data, size); }
  void abort() override { upload_->abort(); }

  Response finish(RequestContext& ctx) override {
    ServerContext& server = ctx.server;
    if (upload_->size() == 0) {
      upload_->abort();
      return jsonError(http::status::bad_request, "invalid_argument", "upload is empty");
    }
    Status committed = upload_->commit();
    if (!committed.isOk()) return jsonError(committed);
    auto recorded = server.catalog->recordCompleteUpload(upload_->sha256(), static_cast<std::int64_t>(upload_->size()), name_);
    if (!recorded.isOk()) return jsonError(recorded.status());
    auto model = server.catalog->model(model_id_);
    if (!model.isOk()) return jsonError(model.status());
    json upload = {{"id", recorded->id}, {"sha256", upload_->sha256()}, {"size", upload_->size()}};
    if (kind_ == Kind::kMesh) {
      auto job = attachMesh(server, *model, upload_->sha256(), upload_->size(), name_);
      if (!job.isOk()) return jsonError(job.status());
      return jsonResponse(http::status::accepted, {{"job", job->id}, {"upload", upload}});
    }
    json inputs = json::parse(model->inputs_json, nullptr, false);
    if (!inputs.is_object()) inputs = json::object();
    if (kind_ == Kind::kPhoto) {
      inputs["photos"][name_] = upload_->sha256();
    } else {
      inputs["cameras"] = {{"sha256", upload_->sha256()}, {"filename", name_}};
    }
    Status st = server.catalog->setModelInputs(model_id_, inputs.dump());
    if (!st.isOk()) return jsonError(st);
    return jsonResponse(http::status::created, {{"upload", upload}});
  }

 private:
  std::unique_ptr<StreamingUpload> upload_;
  Kind kind_;
  std::int64_t model_id_;
  std::string name_;
};

// A tus PATCH: appends at the stored offset; the catalog offset follows the bytes on disk
// (every 4 MiB, fsynced, and at the end or on abort), so a killed server resumes from there.
class TusPatchSink : public BodySink {
 public:
  TusPatchSink(ServerContext& server, catalog::Upload upload, int fd)
      : server_(server), upload_(std::move(upload)), fd_(fd), offset_(upload_.offset), recorded_(upload_.offset) {}
  ~TusPatchSink() override {
    if (fd_ >= 0) abort();
  }

  Status write(const char* data, std::size_t size) override {
    if (static_cast<std::int64_t>(offset_ + size) > upload_.length) {
      return protocol::invalidArgument("PATCH goes past Upload-Length " + std::to_string(upload_.length));
    }
    std::size_t done = 0;
    while (done < size) {
      ssize_t n = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(offset_ + done));
      if (n < 0) {
        if (errno == EINTR) continue;
        return protocol::ioError(std::string("cannot write upload: ") + std::strerror(errno));
      }
      done += static_cast<std::size_t>(n);
    }
    offset_ += size;
    if (offset_ - recorded_ >= (4u << 20)) return record();
    return Status::ok();
  }

  void abort() override {
    if (fd_ < 0) return;
    (void)record();
    ::close(fd_);
    fd_ = -1;
  }

  Response finish(RequestContext& ctx) override {
    Status st = record();
    ::close(fd_);
    fd_ = -1;
    if (!st.isOk()) return jsonError(st);
    Response res{http::status::no_content, 11};
    if (static_cast<std::int64_t>(offset_) == upload_.length) {
      fs::path partial = partialUploadPath(server_.options.data_dir, upload_.id);
      auto sha = sha256OfFile(partial);
      if (!sha.isOk()) return jsonError(sha.status());
      fs::path final_path = server_.options.data_dir / "uploads" / *sha;
      std::error_code ec;
      if (fs::exists(final_path, ec)) {
        fs::remove(partial, ec);
      } else {
        fs::rename(partial, final_path, ec);
        if (ec) return jsonError(protocol::ioError("cannot store upload: " + ec.message()));
      }
      Status done = server_.catalog->completeUpload(upload_.id, *sha);
      if (!done.isOk()) return jsonError(done);
    }
    res.set("Tus-Resumable", "1.0.0");
    res.set("Upload-Offset", std::to_string(offset_));
    (void)ctx;
    return res;
  }

 private:
  Status record() {
    if (offset_ == recorded_) return Status::ok();
    if (::fdatasync(fd_) != 0) return protocol::ioError(std::string("cannot flush upload: ") + std::strerror(errno));
    Status st = server_.catalog->advanceUpload(upload_.id, static_cast<std::int64_t>(recorded_),
                                               static_cast<std::int64_t>(offset_));
    if (st.isOk()) recorded_ = offset_;
    return st;
  }

  ServerContext& server_;
  catalog::Upload upload_;
  int fd_;
  std::uint64_t offset_;
  std::uint64_t recorded_;
};

Response tusHeaders(Response res) {
  res.set("Tus-Resumable", "1.0.0");
  return res;
}

std::optional<Response> requireTus(const RequestContext& ctx) {
  if (ctx.header["Tus-Resumable"] != "1.0.0") {
    Response res = jsonError(http::status::precondition_failed, "failed_precondition",
                             "Tus-Resumable: 1.0.0 is required");
    res.set("Tus-Version", "1.0.0");
    return res;
  }
  return std::nullopt;
}

// ---------------------------------------------------------------------------------------------
// Hot spots and layouts: validation

std::string stripHtmlTags(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (c == '<' && i + 1 < text.size() &&
        (std::isalpha(static_cast<unsigned char>(text[i + 1])) || text[i + 1] == '/' || text[i + 1] == '!')) {
      std::size_t close = text.find('>', i);
      if (close != std::string::npos) {
        i = close;
        continue;
      }
    }
    out += c;
  }
  return out;
}

bool isHttpUrl(const std::string& url) {
  if (url.size() > 2048) return false;
  if (!url.starts_with("http://") && !url.starts_with("https://")) return false;
  for (unsigned char c : url) {
    if (c <= 0x20 || c == 0x7f || c == '"' || c == '<' || c == '>' || c == '\\') return false;
  }
  return url.find("://") + 3 < url.size();
}

Status readVec3(const json& doc, const char* field, std::array<double, 3>& out) {
  const json& v = doc[field];
  if (!v.is_array() || v.size() != 3) {
    return protocol::invalidArgument(std::string("hotspot.") + field + ": must be an array of 3 numbers");
  }
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number() || !std::isfinite(v[i].get<double>())) {
      return protocol::invalidArgument(std::string("hotspot.") + field + "[" + std::to_string(i) +
                                       "]: must be a finite number");
    }
    out[i] = v[i].get<double>();
  }
  return Status::ok();
}

Status hotspotFromJson(const json& doc, catalog::Hotspot& h) {
  static const std::set<std::string> kKeys = {"position", "normal", "title", "body", "kind", "target", "ordinal", "id",
                                              "updated", "revision"};
  for (const auto& [key, value] : doc.items()) {
    if (!kKeys.count(key)) return protocol::invalidArgument("hotspot." + key + ": unknown field");
  }
  if (!doc.contains("position")) return protocol::invalidArgument("hotspot.position: is required");
  PATINA_RETURN_IF_ERROR(readVec3(doc, "position", h.position));
  if (doc.contains("normal")) {
    PATINA_RETURN_IF_ERROR(readVec3(doc, "normal", h.normal));
    double len = std::sqrt(h.normal[0] * h.normal[0] + h.normal[1] * h.normal[1] + h.normal[2] * h.normal[2]);
    if (!(len > 1e-12)) return protocol::invalidArgument("hotspot.normal: must not be zero");
    for (double& c : h.normal) c /= len;
  }
  Status st;
  h.title = sanitizeName(doc.contains("title") ? doc["title"] : json(), "hotspot.title", st, 200);
  if (!st.isOk()) return st;
  if (doc.contains("body")) {
    if (!doc["body"].is_string()) return protocol::invalidArgument("hotspot.body: must be a string");
    std::string body = doc["body"].get<std::string>();
    if (body.size() > 20000) return protocol::invalidArgument("hotspot.body: must have at most 20000 bytes");
    for (unsigned char c : body) {
      if ((c < 0x20 && c != '\n' && c != '\t' && c != '\r') || c == 0x7f) {
        return protocol::invalidArgument("hotspot.body: must not contain control characters");
      }
    }
    h.body = stripHtmlTags(body);
  } else {
    h.body.clear();
  }
  h.kind = doc.value("kind", std::string("text"));
  if (!doc.contains("kind")) h.kind = "text";
  else if (!doc["kind"].is_string()) return protocol::invalidArgument("hotspot.kind: must be a string");
  if (h.kind != "text" && h.kind != "image" && h.kind != "link" && h.kind != "model") {
    return protocol::invalidArgument("hotspot.kind: must be one of text, image, link, model");
  }
  h.target.clear();
  if (doc.contains("target") && !doc["target"].is_null()) {
    if (!doc["target"].is_string()) return protocol::invalidArgument("hotspot.target: must be a string");
    h.target = doc["target"].get<std::string>();
  }
  if (h.kind == "image" || h.kind == "link") {
    if (!isHttpUrl(h.target)) return protocol::invalidArgument("hotspot.target: must be an http or https URL");
  } else if (h.kind == "model") {
    if (!parseId(h.target)) return protocol::invalidArgument("hotspot.target: must be a model id");
  } else if (!h.target.empty()) {
    return protocol::invalidArgument("hotspot.target: must be empty for kind text");
  }
  if (doc.contains("ordinal")) {
    if (!doc["ordinal"].is_number_integer()) return protocol::invalidArgument("hotspot.ordinal: must be an integer");
    auto o = doc["ordinal"].get<std::int64_t>();
    if (o < -1000000 || o > 1000000) return protocol::invalidArgument("hotspot.ordinal: out of range");
    h.ordinal = static_cast<int>(o);
  }
  return Status::ok();
}

std::string hotspotEtag(const catalog::Hotspot& h) {
  return "\"h" + std::to_string(h.id) + "-r" + std::to_string(h.revision) + "\"";
}

json hotspotJson(const catalog::Hotspot& h) {
  return {{"id", h.id},       {"position", h.position}, {"normal", h.normal}, {"title", h.title},
          {"body", h.body},   {"kind", h.kind},         {"target", h.target.empty() ? json(nullptr) : json(h.target)},
          {"ordinal", h.ordinal}, {"revision", h.revision}, {"updated", h.updated_ms}};
}

// The revision an If-Match header names for `id` ("\"h<id>-r<rev>\""), or nullopt when absent.
StatusOr<std::optional<std::int64_t>> ifMatchRevision(const RequestContext& ctx, const std::string& prefix) {
  auto header = ctx.header[http::field::if_match];
  if (header.empty()) return std::optional<std::int64_t>();
  std::string value(header);
  if (value.size() < 2 || value.front() != '"' || value.back() != '"' || !value.substr(1).starts_with(prefix)) {
    return std::optional<std::int64_t>(-1);  // never matches
  }
  auto rev = parseId(value.substr(1 + prefix.size(), value.size() - 2 - prefix.size()));
  return std::optional<std::int64_t>(rev ? *rev : -1);
}

Status validateLayout(const json& doc) {
  static const std::set<std::string> kTop = {"version", "panels", "sync", "buttons", "title"};
  static const std::set<std::string> kPanelKinds = {"viewer", "text", "image", "hotspots", "models"};
  static const std::set<std::string> kPanelKeys = {"id", "kind", "title", "model", "x", "y", "w", "h", "text", "src"};
  static const std::set<std::string> kActions = {"resetView", "toggleHotspots", "toggleLight", "toggleAttribute", "link"};
  for (const auto& [key, value] : doc.items()) {
    if (!kTop.count(key)) return protocol::invalidArgument("layout." + key + ": unknown field");
  }
  if (doc.contains("version") && (!doc["version"].is_number_integer() || doc["version"].get<int>() != 1)) {
    return protocol::invalidArgument("layout.version: must be 1");
  }
  if (doc.contains("title") && (!doc["title"].is_string() || doc["title"].get<std::string>().size() > 200)) {
    return protocol::invalidArgument("layout.title: must be a string of at most 200 bytes");
  }
  std::set<std::string> ids;
  if (doc.contains("panels")) {
    if (!doc["panels"].is_array() || doc["panels"].size() > 64) {
      return protocol::invalidArgument("layout.panels: must be an array of at most 64 panels");
    }
    for (std::size_t i = 0; i < doc["panels"].size(); ++i) {
      const json& p = doc["panels"][i];
      std::string at = "layout.panels[" + std::to_string(i) + "]";
      if (!p.is_object()) return protocol::invalidArgument(at + ": must be an object");
      for (const auto& [key, value] : p.items()) {
        if (!kPanelKeys.count(key)) return protocol::invalidArgument(at + "." + key + ": unknown field");
      }
      if (!p.contains("id") || !p["id"].is_string() || !isSafeName(p["id"].get<std::string>())) {
        return protocol::invalidArgument(at + ".id: must be a name of letters, digits, '.', '-', '_'");
      }
      if (!ids.insert(p["id"].get<std::string>()).second) return protocol::invalidArgument(at + ".id: is not unique");
      if (!p.contains("kind") || !p["kind"].is_string() || !kPanelKinds.count(p["kind"].get<std::string>())) {
        return protocol::invalidArgument(at + ".kind: must be one of hotspots, image, models, text, viewer");
      }
      for (const char* k : {"x", "y", "w", "h"}) {
        if (p.contains(k) && (!p[k].is_number() || !(p[k].get<double>() >= 0 && p[k].get<double>() <= 1))) {
          return protocol::invalidArgument(at + "." + k + ": must be a number in [0, 1]");
        }
      }
      if (p.contains("model") && (!p["model"].is_number_integer() || p["model"].get<std::int64_t>() <= 0)) {
        return protocol::invalidArgument(at + ".model: must be a model id");
      }
      for (const char* k : {"title", "text"}) {
        if (p.contains(k) && (!p[k].is_string() || p[k].get<std::string>().size() > 20000)) {
          return protocol::invalidArgument(at + "." + k + ": must be a string of at most 20000 bytes");
        }
      }
      if (p.contains("src") && (!p["src"].is_string() || !isHttpUrl(p["src"].get<std::string>()))) {
        return protocol::invalidArgument(at + ".src: must be an http or https URL");
      }
    }
  }
  if (doc.contains("sync")) {
    if (!doc["sync"].is_array()) return protocol::invalidArgument("layout.sync: must be an array of panel id groups");
    for (std::size_t i = 0; i < doc["sync"].size(); ++i) {
      const json& g = doc["sync"][i];
      std::string at = "layout.sync[" + std::to_string(i) + "]";
      if (!g.is_array()) return protocol::invalidArgument(at + ": must be an array of panel ids");
      for (const auto& id : g) {
        if (!id.is_string() || !ids.count(id.get<std::string>())) {
          return protocol::invalidArgument(at + ": names a panel that does not exist");
        }
      }
    }
  }
  if (doc.contains("buttons")) {
    if (!doc["buttons"].is_array() || doc["buttons"].size() > 64) {
      return protocol::invalidArgument("layout.buttons: must be an array of at most 64 buttons");
    }
    for (std::size_t i = 0; i < doc["buttons"].size(); ++i) {
      const json& b = doc["buttons"][i];
      std::string at = "layout.buttons[" + std::to_string(i) + "]";
      if (!b.is_object()) return protocol::invalidArgument(at + ": must be an object");
      for (const auto& [key, value] : b.items()) {
        if (key != "label" && key != "action" && key != "target" && key != "panel") {
          return protocol::invalidArgument(at + "." + key + ": unknown field");
        }
      }
      if (!b.contains("label") || !b["label"].is_string() || b["label"].get<std::string>().empty() ||
          b["label"].get<std::string>().size() > 200) {
        return protocol::invalidArgument(at + ".label: must be a string of 1 to 200 bytes");
      }
      if (!b.contains("action") || !b["action"].is_string() || !kActions.count(b["action"].get<std::string>())) {
        return protocol::invalidArgument(at + ".action: must be one of link, resetView, toggleAttribute, toggleHotspots, toggleLight");
      }
      if (b["action"] == "link" && (!b.contains("target") || !b["target"].is_string() ||
                                    !isHttpUrl(b["target"].get<std::string>()))) {
        return protocol::invalidArgument(at + ".target: must be an http or https URL");
      }
      if (b.contains("target") && b["action"] != "link" && !b["target"].is_string()) {
        return protocol::invalidArgument(at + ".target: must be a string");
      }
    }
  }
  return Status::ok();
}

std::string layoutEtag(const catalog::Layout& l) {
  return "\"l" + std::to_string(l.model_id) + "-r" + std::to_string(l.revision) + "\"";
}

// ---------------------------------------------------------------------------------------------
// Handlers

Response health(RequestContext&) {
  return jsonResponse(http::status::ok, {{"status", "ok"}, {"version", PATINA_VERSION}, {"api", 1}});
}

Response listModels(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto models, ctx.server.catalog->listModels());
  json out = json::array();
  for (const auto& m : models) {
    if (!m.is_public && !ctx.token) continue;
    out.push_back(modelJson(ctx.server, m));
  }
  return jsonResponse(http::status::ok, {{"models", out}});
}

Response createModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_JSON_BODY(json doc, ctx);
  for (const auto& [key, value] : doc.items()) {
    if (key != "name" && key != "scene" && key != "public") {
      return jsonError(protocol::invalidArgument("model." + key + ": unknown field"));
    }
  }
  Status st;
  std::string name = sanitizeName(doc.contains("name") ? doc["name"] : json(), "model.name", st, 200);
  if (!st.isOk()) return jsonError(st);
  json scene_doc = doc.contains("scene") ? doc["scene"] : json{{"version", 1}, {"kind", "object"}};
  auto scene = protocol::sceneFromJson(scene_doc);
  if (!scene.isOk()) return jsonError(scene.status());
  bool is_public = true;
  if (doc.contains("public")) {
    if (!doc["public"].is_boolean()) return jsonError(protocol::invalidArgument("model.public: must be a boolean"));
    is_public = doc["public"].get<bool>();
  }
  PATINA_TRY_HTTP(auto model, ctx.server.catalog->createModel(name, protocol::sceneToJson(*scene).dump(), is_public));
  Response res = jsonResponse(http::status::created, modelJson(ctx.server, model));
  res.set(http::field::location, "/api/models/" + std::to_string(model.id));
  return res;
}

Response getModel(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  return jsonResponse(http::status::ok, modelJson(ctx.server, model));
}

Response bakeModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  if (!ctx.body.empty()) {
    PATINA_JSON_BODY(json doc, ctx);
    for (const auto& [key, value] : doc.items()) {
      if (key != "scene") return jsonError(protocol::invalidArgument("bake." + key + ": unknown field"));
    }
    if (doc.contains("scene")) {
      auto scene = protocol::sceneFromJson(doc["scene"]);
      if (!scene.isOk()) return jsonError(scene.status());
      Status st = ctx.server.catalog->setModelScene(model.id, protocol::sceneToJson(*scene).dump());
      if (!st.isOk()) return jsonError(st);
      PATINA_TRY_HTTP(model, ctx.server.catalog->model(model.id));
    }
  }
  PATINA_TRY_HTTP(auto job, enqueueBake(ctx.server, model));
  return jsonResponse(http::status::accepted, {{"job", job.id}});
}

Response attachUpload(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  if (!doc["upload"].is_string()) return jsonError(protocol::invalidArgument("attach.upload: must be an upload id"));
  std::string as = doc.value("as", std::string("mesh"));
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(doc["upload"].get<std::string>()));
  if (upload.state != "complete") {
    return jsonError(protocol::failedPrecondition("upload " + upload.id + " is not complete"));
  }
  json out = {{"upload", {{"id", upload.id}, {"sha256", upload.sha256}, {"size", upload.length}}}};
  if (as == "mesh") {
    std::string filename = doc.value("filename", upload.filename.empty() ? std::string("mesh") : upload.filename);
    PATINA_TRY_HTTP(auto job, attachMesh(ctx.server, model, upload.sha256, static_cast<std::uint64_t>(upload.length), filename));
    out["job"] = job.id;
    return jsonResponse(http::status::accepted, out);
  }
  json inputs = json::parse(model.inputs_json, nullptr, false);
  if (!inputs.is_object()) inputs = json::object();
  if (as == "photo") {
    std::string name = doc.value("name", upload.filename);
    if (!isSafeName(name)) return jsonError(protocol::invalidArgument("attach.name: must be a file name of letters, digits, '.', '-', '_'"));
    inputs["photos"][name] = upload.sha256;
  } else if (as == "cameras") {
    inputs["cameras"] = {{"sha256", upload.sha256}, {"filename", upload.filename}};
  } else {
    return jsonError(protocol::invalidArgument("attach.as: must be one of mesh, photo, cameras"));
  }
  Status st = ctx.server.catalog->setModelInputs(model.id, inputs.dump());
  if (!st.isOk()) return jsonError(st);
  return jsonResponse(http::status::ok, out);
}

std::variant<Response, std::unique_ptr<BodySink>> openPut(RequestContext& ctx, PutUploadSink::Kind kind) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  std::string ct(ctx.header[http::field::content_type]);
  std::string name;
  if (kind == PutUploadSink::Kind::kMesh) {
    if (!ct.empty() && ct != "application/octet-stream" && !ct.starts_with("model/") && !ct.starts_with("text/plain") &&
        ct != "application/sla") {
      return jsonError(http::status::unsupported_media_type, "unsupported",
                       "a mesh is sent as application/octet-stream, model/* or text/plain");
    }
    name = ctx.query.count("filename") ? ctx.query["filename"] : "mesh";
    if (!isSafeName(name)) {
      return jsonError(protocol::invalidArgument("filename: must be a file name of letters, digits, '.', '-', '_'"));
    }
  } else if (kind == PutUploadSink::Kind::kPhoto) {
    if (!ct.empty() && ct != "application/octet-stream" && !ct.starts_with("image/")) {
      return jsonError(http::status::unsupported_media_type, "unsupported", "a photo is sent as image/*");
    }
    name = ctx.params.at(1);
    if (!isSafeName(name)) {
      return jsonError(protocol::invalidArgument("photo name: must be a file name of letters, digits, '.', '-', '_'"));
    }
  } else {
    if (!ct.empty() && !ct.starts_with("application/json") && !ct.starts_with("text/plain") &&
        ct != "application/octet-stream") {
      return jsonError(http::status::unsupported_media_type, "unsupported",
                       "cameras are sent as application/json or text/plain");
    }
    name = ctx.query.count("filename") ? ctx.query["filename"] : "cameras";
    if (!isSafeName(name)) return jsonError(protocol::invalidArgument("filename: must be a file name of letters, digits, '.', '-', '_'"));
  }
  auto length = ctx.header[http::field::content_length];
  if (!length.empty()) {
    auto n = parseId(length);
    if (n && static_cast<std::uint64_t>(*n) > ctx.server.options.limits.upload_bytes) {
      return jsonError(http::status::payload_too_large, "resource_exhausted",
                       "upload exceeds the limit of " + std::to_string(ctx.server.options.limits.upload_bytes) + " bytes");
    }
  }
  PATINA_TRY_HTTP(auto upload, StreamingUpload::create(ctx.server.options.data_dir, ctx.server.options.limits.upload_bytes));
  return std::unique_ptr<BodySink>(new PutUploadSink(std::move(upload), kind, model.id, name));
}

Response getJob(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "job"));
  PATINA_TRY_HTTP(auto job, ctx.server.catalog->job(id));
  return jsonResponse(http::status::ok, jobJson(job));
}

Response cancelJob(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "job"));
  Status st = ctx.server.catalog->cancelJob(id);
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(auto job, ctx.server.catalog->job(id));
  return jsonResponse(http::status::ok, jobJson(job));
}

// The published version named by {id}/{v}, checked for visibility. Served from the version
// cache without a catalog query once the version was opened (chunk requests are the hot path).
StatusOr<std::shared_ptr<OpenVersion>> versionParam(RequestContext& ctx, std::optional<Response>& refusal) {
  PATINA_ASSIGN_OR_RETURN(std::int64_t model_id, idParam(ctx, 0, "model"));
  auto number = parseId(ctx.params.at(1));
  if (!number || *number > 1000000) return protocol::notFound("version '" + ctx.params.at(1) + "' not found");
  PATINA_ASSIGN_OR_RETURN(std::shared_ptr<OpenVersion> version,
                          ctx.server.versions->get(*ctx.server.catalog, ctx.server.options.data_dir, model_id,
                                                   static_cast<int>(*number)));
  if (!version->is_public) {
    refusal = requireRole(ctx, Role::kViewer);
    if (refusal) return protocol::notFound("hidden");
  }
  return version;
}

Response getIndex(RequestContext& ctx) {
  std::optional<Response> refusal;
  auto version = versionParam(ctx, refusal);
  if (refusal) return std::move(*refusal);
  if (!version.isOk()) return jsonError(version.status());
  OpenVersion& v = **version;
  if (etagMatches(ctx.header[http::field::if_none_match], v.index_etag)) {
    Response res{http::status::not_modified, 11};
    res.set(http::field::etag, v.index_etag);
    res.set(http::field::cache_control, "public, max-age=31536000, immutable");
    return res;
  }
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/json");
  res.set(http::field::etag, v.index_etag);
  res.set(http::field::cache_control, "public, max-age=31536000, immutable");
  res.set(http::field::vary, "Accept-Encoding");
  if (!v.index_gzip.empty() && acceptsGzip(ctx.header[http::field::accept_encoding])) {
    res.body() = v.index_gzip;
    res.set(http::field::content_encoding, "gzip");
  } else {
    res.body() = v.file->indexJson();
  }
  return res;
}

Response getChunk(RequestContext& ctx) {
  std::optional<Response> refusal;
  auto version = versionParam(ctx, refusal);
  if (refusal) return std::move(*refusal);
  if (!version.isOk()) return jsonError(version.status());
  auto node = ctx.params.at(2) == "0" ? std::optional<std::int64_t>(0) : parseId(ctx.params.at(2));
  if (!node) return jsonError(protocol::notFound("node '" + ctx.params.at(2) + "' not found"));
  PATINA_TRY_HTTP(auto chunk, ctx.server.versions->chunk(**version, *node));
  std::string etag = strongEtag(chunk.sha256);
  if (etagMatches(ctx.header[http::field::if_none_match], etag)) {
    Response res{http::status::not_modified, 11};
    res.set(http::field::etag, etag);
    res.set(http::field::cache_control, "public, max-age=31536000, immutable");
    return res;
  }
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/octet-stream");
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, "public, max-age=31536000, immutable");
  res.set(http::field::accept_ranges, "bytes");
  const std::string& bytes = *chunk.bytes;
  auto range_header = ctx.header[http::field::range];
  ByteRange range;
  auto if_range = ctx.header[http::field::if_range];
  RangeResult rr = range_header.empty() || (!if_range.empty() && if_range != etag)
                       ? RangeResult::kNone
                       : parseRange(range_header, bytes.size(), range);
  if (rr == RangeResult::kUnsatisfiable) {
    Response bad = jsonError(http::status::range_not_satisfiable, "invalid_argument", "range not satisfiable");
    bad.set(http::field::content_range, "bytes */" + std::to_string(bytes.size()));
    return bad;
  }
  if (rr == RangeResult::kSatisfiable) {
    res.result(http::status::partial_content);
    res.set(http::field::content_range, "bytes " + std::to_string(range.first) + "-" + std::to_string(range.last) +
                                            "/" + std::to_string(bytes.size()));
    res.body().assign(bytes, range.first, range.last - range.first + 1);
  } else {
    res.body() = bytes;
  }
  return res;
}

// --- tus 1.0 core (+ creation, termination) ---

Response tusOptions(RequestContext& ctx) {
  Response res{http::status::no_content, 11};
  res.set("Tus-Resumable", "1.0.0");
  res.set("Tus-Version", "1.0.0");
  res.set("Tus-Extension", "creation,termination");
  res.set("Tus-Max-Size", std::to_string(ctx.server.options.limits.upload_bytes));
  return res;
}

std::string decodeBase64(std::string_view in) {
  std::string out(boost::beast::detail::base64::decoded_size(in.size()), '\0');
  auto [written, read] = boost::beast::detail::base64::decode(out.data(), in.data(), in.size());
  out.resize(written);
  (void)read;
  return out;
}

Response tusCreate(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_REFUSE(requireTus(ctx));
  auto length_header = ctx.header["Upload-Length"];
  auto length = length_header == "0" ? std::optional<std::int64_t>(0) : parseId(length_header);
  if (!length) return tusHeaders(jsonError(protocol::invalidArgument("Upload-Length: must be a non-negative integer")));
  if (static_cast<std::uint64_t>(*length) > ctx.server.options.limits.upload_bytes) {
    return tusHeaders(jsonError(http::status::payload_too_large, "resource_exhausted",
                                "Upload-Length exceeds the limit of " +
                                    std::to_string(ctx.server.options.limits.upload_bytes) + " bytes"));
  }
  // Upload-Metadata: "key base64,key2 base64"
  json metadata = json::object();
  std::string_view meta = ctx.header["Upload-Metadata"];
  while (!meta.empty()) {
    std::size_t comma = meta.find(',');
    std::string_view pair = meta.substr(0, comma);
    meta = comma == std::string_view::npos ? std::string_view() : meta.substr(comma + 1);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    std::size_t space = pair.find(' ');
    std::string key(pair.substr(0, space));
    std::string value = space == std::string_view::npos ? "" : decodeBase64(pair.substr(space + 1));
    if (key.empty() || !isValidUtf8(key) || !isValidUtf8(value)) {
      return tusHeaders(jsonError(protocol::invalidArgument("Upload-Metadata: is malformed")));
    }
    metadata[key] = value;
  }
  std::string filename = metadata.value("filename", std::string("upload"));
  filename = fs::path(filename).filename().string();
  if (!isSafeName(filename)) filename = "upload";
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->createUpload(*length, filename, metadata.dump()));
  fs::path partial = partialUploadPath(ctx.server.options.data_dir, upload.id);
  std::error_code ec;
  fs::create_directories(partial.parent_path(), ec);
  int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return jsonError(protocol::ioError("cannot create upload file"));
  ::close(fd);
  Response res{http::status::created, 11};
  res.set(http::field::location, "/api/uploads/" + upload.id);
  res.set("Tus-Resumable", "1.0.0");
  res.set("Upload-Offset", "0");
  res.set(http::field::content_type, "application/json");
  res.body() = json{{"id", upload.id}, {"length", upload.length}, {"offset", 0}}.dump();
  return res;
}

Response tusHead(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(ctx.params.at(0)));
  Response res{http::status::ok, 11};
  res.set("Tus-Resumable", "1.0.0");
  res.set("Upload-Offset", std::to_string(upload.offset));
  res.set("Upload-Length", std::to_string(upload.length));
  res.set(http::field::cache_control, "no-store");
  res.set(http::field::content_type, "application/json");
  json body = {{"id", upload.id}, {"state", upload.state}, {"length", upload.length}, {"offset", upload.offset}};
  if (upload.state == "complete") body["sha256"] = upload.sha256;
  res.body() = body.dump();
  return res;
}

std::variant<Response, std::unique_ptr<BodySink>> tusPatch(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_REFUSE(requireTus(ctx));
  if (ctx.header[http::field::content_type] != "application/offset+octet-stream") {
    return tusHeaders(jsonError(http::status::unsupported_media_type, "unsupported",
                                "expected Content-Type: application/offset+octet-stream"));
  }
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(ctx.params.at(0)));
  auto offset_header = ctx.header["Upload-Offset"];
  auto offset = offset_header == "0" ? std::optional<std::int64_t>(0) : parseId(offset_header);
  if (!offset) return tusHeaders(jsonError(protocol::invalidArgument("Upload-Offset: must be a non-negative integer")));
  if (upload.state != "partial") {
    return tusHeaders(jsonError(http::status::conflict, "failed_precondition", "upload " + upload.id + " is complete"));
  }
  if (*offset != upload.offset) {
    Response res = jsonError(http::status::conflict, "failed_precondition",
                             "Upload-Offset " + std::to_string(*offset) + " does not match the stored offset " +
                                 std::to_string(upload.offset));
    res.set("Upload-Offset", std::to_string(upload.offset));
    return tusHeaders(std::move(res));
  }
  fs::path partial = partialUploadPath(ctx.server.options.data_dir, upload.id);
  int fd = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return jsonError(protocol::ioError("cannot open upload file"));
  // Bytes past the recorded offset (written before a crash, never recorded) are discarded.
  if (::ftruncate(fd, static_cast<off_t>(upload.offset)) != 0) {
    ::close(fd);
    return jsonError(protocol::ioError("cannot truncate upload file"));
  }
  return std::unique_ptr<BodySink>(new TusPatchSink(ctx.server, upload, fd));
}

Response tusDelete(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_REFUSE(requireTus(ctx));
  PATINA_TRY_HTTP(auto upload, ctx.server.catalog->upload(ctx.params.at(0)));
  if (upload.state != "partial") {
    return tusHeaders(jsonError(http::status::conflict, "failed_precondition", "upload " + upload.id + " is complete"));
  }
  Status st = ctx.server.catalog->deleteUpload(upload.id);
  if (!st.isOk()) return jsonError(st);
  std::error_code ec;
  fs::remove(partialUploadPath(ctx.server.options.data_dir, upload.id), ec);
  Response res{http::status::no_content, 11};
  res.set("Tus-Resumable", "1.0.0");
  return res;
}

// --- hot spots ---

Response listHotspots(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  PATINA_TRY_HTTP(auto hotspots, ctx.server.catalog->listHotspots(model.id));
  json out = json::array();
  std::string tag;
  for (const auto& h : hotspots) {
    out.push_back(hotspotJson(h));
    tag += std::to_string(h.id) + ":" + std::to_string(h.revision) + ",";
  }
  std::string etag = "\"hs-" + catalog::sha256Hex(tag).substr(0, 32) + "\"";
  if (etagMatches(ctx.header[http::field::if_none_match], etag)) {
    Response res{http::status::not_modified, 11};
    res.set(http::field::etag, etag);
    return res;
  }
  Response res = jsonResponse(http::status::ok, {{"hotspots", out}});
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, "no-cache");
  return res;
}

Response createHotspot(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  catalog::Hotspot h;
  h.model_id = model.id;
  Status st = hotspotFromJson(doc, h);
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(auto created, ctx.server.catalog->createHotspot(h));
  Response res = jsonResponse(http::status::created, hotspotJson(created));
  res.set(http::field::etag, hotspotEtag(created));
  res.set(http::field::location, "/api/models/" + std::to_string(model.id) + "/hotspots/" + std::to_string(created.id));
  return res;
}

Response getHotspot(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 1, "hotspot"));
  PATINA_TRY_HTTP(auto h, ctx.server.catalog->hotspot(model.id, id));
  std::string etag = hotspotEtag(h);
  if (etagMatches(ctx.header[http::field::if_none_match], etag)) {
    Response res{http::status::not_modified, 11};
    res.set(http::field::etag, etag);
    return res;
  }
  Response res = jsonResponse(http::status::ok, hotspotJson(h));
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, "no-cache");
  return res;
}

Response preconditionRequired(const std::string& what) {
  return jsonError(static_cast<http::status>(428), "failed_precondition",
                   "If-Match with the " + what + "'s ETag is required");
}

Response updateHotspot(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 1, "hotspot"));
  PATINA_TRY_HTTP(auto current, ctx.server.catalog->hotspot(model.id, id));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(auto expected, ifMatchRevision(ctx, "h" + std::to_string(id) + "-r"));
  if (!expected) return preconditionRequired("hotspot");
  catalog::Hotspot h = current;
  Status st = hotspotFromJson(doc, h);
  if (!st.isOk()) return jsonError(st);
  auto updated = ctx.server.catalog->updateHotspot(h, expected);
  if (!updated.isOk()) {
    if (updated.status().code() == protocol::StatusCode::kFailedPrecondition) {
      return jsonError(http::status::precondition_failed, "failed_precondition", updated.status().message());
    }
    return jsonError(updated.status());
  }
  Response res = jsonResponse(http::status::ok, hotspotJson(*updated));
  res.set(http::field::etag, hotspotEtag(*updated));
  return res;
}

Response deleteHotspot(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 1, "hotspot"));
  PATINA_TRY_HTTP(auto current, ctx.server.catalog->hotspot(model.id, id));
  PATINA_TRY_HTTP(auto expected, ifMatchRevision(ctx, "h" + std::to_string(id) + "-r"));
  if (!expected) return preconditionRequired("hotspot");
  Status st = ctx.server.catalog->deleteHotspot(model.id, id, expected);
  if (st.code() == protocol::StatusCode::kFailedPrecondition) {
    return jsonError(http::status::precondition_failed, "failed_precondition", st.message());
  }
  if (!st.isOk()) return jsonError(st);
  (void)current;
  return Response{http::status::no_content, 11};
}

// --- layout ---

Response getLayout(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  PATINA_TRY_HTTP(auto layout, ctx.server.catalog->layout(model.id));
  if (layout.revision == 0) return jsonError(protocol::notFound("model " + std::to_string(model.id) + " has no layout"));
  std::string etag = layoutEtag(layout);
  if (etagMatches(ctx.header[http::field::if_none_match], etag)) {
    Response res{http::status::not_modified, 11};
    res.set(http::field::etag, etag);
    return res;
  }
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/json");
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, "no-cache");
  res.body() = layout.document_json;
  return res;
}

Response putLayout(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  Status st = validateLayout(doc);
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(auto current, ctx.server.catalog->layout(model.id));
  PATINA_TRY_HTTP(auto expected, ifMatchRevision(ctx, "l" + std::to_string(model.id) + "-r"));
  if (!expected && current.revision > 0) return preconditionRequired("layout");
  if (!expected) expected = 0;
  auto stored = ctx.server.catalog->putLayout(model.id, doc.dump(), expected);
  if (!stored.isOk()) {
    if (stored.status().code() == protocol::StatusCode::kFailedPrecondition) {
      return jsonError(http::status::precondition_failed, "failed_precondition", stored.status().message());
    }
    return jsonError(stored.status());
  }
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "application/json");
  res.set(http::field::etag, layoutEtag(*stored));
  res.body() = stored->document_json;
  return res;
}

// --- colour report and staff adjustments (issue 6 item 4; thesis §3.6) ---

// The bakeColor metrics of the model's current version, from the job that baked it (the job
// record keeps every stage's metrics; see reportsJson in the worker). nullopt: no version yet,
// or one baked without photos.
std::optional<json> currentColorReport(ServerContext& server, const catalog::Model& model, int& version_number) {
  if (!model.current_version) return std::nullopt;
  auto version = server.catalog->version(*model.current_version);
  if (!version.isOk()) return std::nullopt;
  version_number = version->number;
  auto job = server.catalog->job(version->job_id);
  if (!job.isOk()) return std::nullopt;
  json stages = json::parse(job->stages_json, nullptr, false);
  if (!stages.is_array()) return std::nullopt;
  for (const json& stage : stages) {
    if (!stage.is_object() || stage.value("name", "") != "bakeColor") continue;
    const json& metrics = stage.contains("metrics") ? stage["metrics"] : json();
    if (metrics.is_object() && metrics.value("source", "") == "photos" && metrics.contains("images") &&
        metrics["images"].is_array()) {
      return metrics;
    }
  }
  return std::nullopt;
}

// effects.color.images of a canonical scene ({} when none).
json sceneColorImages(const json& scene) {
  if (scene.is_object() && scene.contains("effects") && scene["effects"].is_object() &&
      scene["effects"].contains("color") && scene["effects"]["color"].is_object() &&
      scene["effects"]["color"].contains("images")) {
    return scene["effects"]["color"]["images"];
  }
  return json::object();
}

Response getColorReport(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  int version_number = 0;
  std::optional<json> report = currentColorReport(ctx.server, model, version_number);
  json scene = json::parse(model.scene_json, nullptr, false);
  json out = {{"model", model.id},
              {"version", model.current_version ? json(version_number) : json(nullptr)},
              {"adjustments", sceneColorImages(scene)}};
  std::optional<std::int64_t> job_id;
  out["state"] = modelState(ctx.server, model, job_id);
  out["job"] = job_id ? json(*job_id) : json(nullptr);
  if (report) {
    out["images"] = (*report)["images"];
    report->erase("images");
    out["report"] = *report;
  } else {
    out["images"] = json::array();
    out["report"] = nullptr;
  }
  return jsonResponse(http::status::ok, out);
}

Response putColorImage(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  auto decoded = percentDecode(ctx.params.at(1), false);
  const std::string name = decoded ? *decoded : std::string();
  PATINA_JSON_BODY(json doc, ctx);
  const std::string at = "color.images." + name;
  if (doc.empty()) return jsonError(protocol::invalidArgument(at + ": give weight, excluded or correction"));
  for (const auto& [key, value] : doc.items()) {
    if (key != "weight" && key != "excluded" && key != "correction") {
      return jsonError(protocol::invalidArgument(at + "." + key + ": unknown field (expected one of weight, excluded, correction)"));
    }
  }
  json inputs = json::parse(model.inputs_json, nullptr, false);
  const bool known = protocol::isPhotoName(name) && inputs.is_object() && inputs.contains("photos") &&
                     inputs["photos"].is_object() && inputs["photos"].contains(name);
  if (!known) {
    return jsonError(protocol::notFound("photo '" + name + "' not found in model " + std::to_string(model.id)));
  }
  int version_number = 0;
  std::optional<json> report = currentColorReport(ctx.server, model, version_number);
  if (!report) {
    return jsonError(protocol::failedPrecondition("model " + std::to_string(model.id) +
                                                  " has no colour report yet (bake it with effects.color, photos and cameras)"));
  }
  json scene = json::parse(model.scene_json, nullptr, false);
  if (!scene.is_object() || !scene["effects"].is_object() || !scene["effects"].contains("color")) {
    return jsonError(protocol::failedPrecondition("model " + std::to_string(model.id) + "'s scene has no color effect"));
  }
  json entry = sceneColorImages(scene).value(name, json::object());
  if (doc.contains("weight")) entry["weight"] = doc["weight"];
  if (doc.contains("excluded")) entry["excluded"] = doc["excluded"];
  if (doc.contains("correction")) {
    const json& c = doc["correction"];
    if (c.is_string() && c.get<std::string>() == "proposed") {
      // The matrix the report proposed for this photo (never applied unless staff say so).
      const json* proposed = nullptr;
      for (const json& image : (*report)["images"]) {
        if (image.is_object() && image.value("photo", "") == name && image.contains("correction")) {
          proposed = &image["correction"];
        }
      }
      if (!proposed || !proposed->is_object() || proposed->value("status", "") == "refused" ||
          !proposed->contains("matrix") || !(*proposed)["matrix"].is_array()) {
        std::string why = proposed && proposed->is_object() && proposed->contains("reason") && (*proposed)["reason"].is_string()
                              ? ": " + (*proposed)["reason"].get<std::string>()
                              : "";
        return jsonError(protocol::failedPrecondition("the report proposes no correction for photo " + name + why));
      }
      json flat = json::array();
      for (const json& row : (*proposed)["matrix"]) {
        for (const json& v : row) flat.push_back(v);
      }
      entry["correction"] = flat;
    } else if (c.is_null() || c.is_array()) {
      entry["correction"] = c;
    } else {
      return jsonError(protocol::invalidArgument(at + ".correction: must be \"proposed\", null or an array of 16 numbers"));
    }
  }
  scene["effects"]["color"]["images"][name] = entry;
  auto updated = protocol::sceneFromJson(scene);
  if (!updated.isOk()) return jsonError(updated.status());
  const json canonical = protocol::sceneToJson(*updated);
  Status st = ctx.server.catalog->setModelScene(model.id, canonical.dump());
  if (!st.isOk()) return jsonError(st);
  PATINA_TRY_HTTP(model, ctx.server.catalog->model(model.id));
  PATINA_TRY_HTTP(auto job, enqueueBake(ctx.server, model));
  return jsonResponse(http::status::accepted,
                      {{"job", job.id}, {"photo", name}, {"adjustment", sceneColorImages(canonical).value(name, json::object())}});
}

Response websocketWithoutUpgrade(RequestContext&) {
  return jsonError(http::status::upgrade_required, "invalid_argument", "GET /api/ws needs a WebSocket upgrade");
}

Route buffered(http::verb method, std::string pattern, std::function<Response(RequestContext&)> handle) {
  Route r;
  r.method = method;
  r.pattern = std::move(pattern);
  r.body = BodyPolicy::kBuffered;
  r.handle = std::move(handle);
  return r;
}

Route bodiless(http::verb method, std::string pattern, std::function<Response(RequestContext&)> handle) {
  Route r;
  r.method = method;
  r.pattern = std::move(pattern);
  r.body = BodyPolicy::kNone;
  r.handle = std::move(handle);
  return r;
}

Route streamed(http::verb method, std::string pattern,
               std::function<std::variant<Response, std::unique_ptr<BodySink>>(RequestContext&)> open) {
  Route r;
  r.method = method;
  r.pattern = std::move(pattern);
  r.body = BodyPolicy::kStreamed;
  r.open = std::move(open);
  return r;
}

}  // namespace

json jobJson(const catalog::Job& job) {
  json stages = json::parse(job.stages_json, nullptr, false);
  if (!stages.is_array()) stages = json::array();
  return {{"id", job.id},
          {"model", job.model_id},
          {"state", catalog::jobStateName(job.state)},
          {"stage", job.stage},
          {"progress", job.progress},
          {"error", job.error.empty() ? json(nullptr) : json(job.error)},
          {"attempts", job.attempts},
          {"maxAttempts", job.max_attempts},
          {"stages", stages},
          {"version", job.version_id ? json(*job.version_id) : json(nullptr)},
          {"created", job.created_ms},
          {"updated", job.updated_ms}};
}

void registerApiRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/health", health));
  router.add(bodiless(verb::get, "/api/models", listModels));
  router.add(buffered(verb::post, "/api/models", createModel));
  router.add(bodiless(verb::get, "/api/models/{id}", getModel));
  router.add(streamed(verb::put, "/api/models/{id}/mesh",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kMesh); }));
  router.add(streamed(verb::put, "/api/models/{id}/photos/{name}",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kPhoto); }));
  router.add(streamed(verb::put, "/api/models/{id}/cameras",
                      [](RequestContext& c) { return openPut(c, PutUploadSink::Kind::kCameras); }));
  router.add(buffered(verb::post, "/api/models/{id}/attach", attachUpload));
  router.add(buffered(verb::post, "/api/models/{id}/bake", bakeModel));
  router.add(bodiless(verb::get, "/api/models/{id}/color", getColorReport));
  router.add(buffered(verb::put, "/api/models/{id}/color/images/{name}", putColorImage));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/index.json", getIndex));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/nodes/{node}", getChunk));
  router.add(bodiless(verb::get, "/api/models/{id}/hotspots", listHotspots));
  router.add(buffered(verb::post, "/api/models/{id}/hotspots", createHotspot));
  router.add(bodiless(verb::get, "/api/models/{id}/hotspots/{hid}", getHotspot));
  router.add(buffered(verb::put, "/api/models/{id}/hotspots/{hid}", updateHotspot));
  router.add(bodiless(verb::delete_, "/api/models/{id}/hotspots/{hid}", deleteHotspot));
  router.add(bodiless(verb::get, "/api/models/{id}/layout", getLayout));
  router.add(buffered(verb::put, "/api/models/{id}/layout", putLayout));
  router.add(bodiless(verb::get, "/api/jobs/{job}", getJob));
  router.add(bodiless(verb::delete_, "/api/jobs/{job}", cancelJob));
  router.add(bodiless(verb::options, "/api/uploads", tusOptions));
  router.add(bodiless(verb::post, "/api/uploads", tusCreate));
  router.add(bodiless(verb::head, "/api/uploads/{upload}", tusHead));
  router.add(streamed(verb::patch, "/api/uploads/{upload}", tusPatch));
  router.add(bodiless(verb::delete_, "/api/uploads/{upload}", tusDelete));
  router.add(bodiless(verb::get, "/api/ws", websocketWithoutUpgrade));
}

std::vector<std::pair<std::string, std::string>> registeredRoutes() {
  Router router;
  registerApiRoutes(router);
  std::vector<std::pair<std::string, std::string>> out;
  for (const Route& r : router.routes()) {
    std::string method(http::to_string(r.method));
    out.emplace_back(method, r.pattern);
  }
  // The web client (static files, served outside /api/).
  out.emplace_back("GET", "/");
  out.emplace_back("GET", "/view/{id}");
  out.emplace_back("GET", "/upload");
  return out;
}

}  // namespace patina::server
