// Technical prints (issue 14; DESIGN.md "Inspection tools"): POST /api/models/{id}/prints queues
// a print job of a published version (default: the current one) rendered by a worker;
// GET /api/prints/{pid} is the print with its job's state and, once done, its files' URLs;
// GET /api/prints/{pid}/files/{name} serves one of them (staff only, sent with sendfile).
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "patina/protocol/model_index.h"
#include "patina/protocol/print_request.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

std::string printBase(std::int64_t print_id) { return "/api/prints/" + std::to_string(print_id) + "/files/"; }

// The published version a print request names, or the model's current one.
StatusOr<catalog::Version> printVersion(ServerContext& server, const catalog::Model& model,
                                        const protocol::PrintRequest& request) {
  if (request.version) {
    auto version = server.catalog->versionByNumber(model.id, *request.version);
    if (!version.isOk()) {
      return protocol::notFound("print.version: model " + std::to_string(model.id) + " has no version " +
                                std::to_string(*request.version));
    }
    return version;
  }
  if (!model.current_version) {
    return protocol::failedPrecondition("model " + std::to_string(model.id) +
                                        " has no published version to print (bake it first)");
  }
  return server.catalog->version(*model.current_version);
}

Response createPrint(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(protocol::PrintRequest request, protocol::PrintRequest::fromJson(doc, "print"));
  PATINA_TRY_HTTP(catalog::Version version, printVersion(ctx.server, model, request));
  PATINA_TRY_HTTP(auto open,
                  ctx.server.versions->get(*ctx.server.catalog, ctx.server.options.data_dir, model.id, version.number));
  PATINA_TRY_HTTP(protocol::ModelIndex index, protocol::ModelIndex::parse(open->file->indexJson()));
  // Style and attribute economy: a style shades only with what the version has.
  for (const std::string& attribute : protocol::printStyleAttributes(request.style)) {
    if (index.attribute(attribute) == nullptr) {
      std::string message = "print.style: ";
      message.append(protocol::printStyleName(request.style))
          .append(" needs the model's ")
          .append(attribute)
          .append(" attribute, which version ")
          .append(std::to_string(version.number))
          .append(" does not have");
      return jsonError(protocol::failedPrecondition(message));
    }
  }
  // The size limits, when the window is given (otherwise the worker checks the default one).
  const std::optional<double> mm_per_unit = protocol::millimetresPerUnit(index.units);
  if (!mm_per_unit) return jsonError(protocol::failedPrecondition("print: units '" + index.units + "' are not known"));
  if (request.extent) {
    auto size = request.imageSize(*request.extent, *mm_per_unit);
    if (!size.isOk()) return jsonError(size.status());
  }
  protocol::PrintJobInputs inputs;
  inputs.request = request;
  inputs.model = model.id;
  inputs.version = version.number;
  inputs.file = version.path;
  PATINA_TRY_HTTP(catalog::Print print, ctx.server.catalog->createPrint(model.id, version.id, request.toJson().dump(),
                                                                        inputs.toJson().dump()));
  return jsonResponse(http::status::accepted, {{"print", {{"id", print.id}, {"job", print.job_id}}}});
}

Response getPrint(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "print"));
  PATINA_TRY_HTTP(catalog::Print print, ctx.server.catalog->print(id));
  PATINA_TRY_HTTP(catalog::Job job, ctx.server.catalog->job(print.job_id));
  PATINA_TRY_HTTP(catalog::Version version, ctx.server.catalog->version(print.version_id));
  json files = {{"tiff", nullptr}, {"preview", nullptr}, {"json", nullptr}, {"sections", json::array()}};
  if (job.state == catalog::JobState::kDone) {
    PATINA_TRY_HTTP(protocol::PrintFiles stored, protocol::PrintFiles::parse(print.files_json, print.id));
    // A key's last segment is the file name under /api/prints/{pid}/files/.
    const std::string prefix = protocol::PrintFiles::prefix(print.id);
    auto url = [&](const std::string& key) -> json {
      return key.empty() ? json(nullptr) : json(printBase(print.id) + key.substr(prefix.size()));
    };
    files["tiff"] = url(stored.tiff);
    files["preview"] = url(stored.preview);
    files["json"] = url(stored.sidecar);
    for (const std::string& key : stored.sections) files["sections"].push_back(url(key));
  }
  json request = json::parse(print.request_json, nullptr, false);
  return jsonResponse(http::status::ok, {{"id", print.id},
                                         {"model", print.model_id},
                                         {"version", version.number},
                                         {"state", catalog::jobStateName(job.state)},
                                         {"job", print.job_id},
                                         {"progress", job.progress},
                                         {"error", job.error},
                                         {"request", request.is_discarded() ? json(nullptr) : request},
                                         {"files", files}});
}

Response getPrintFile(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "print"));
  PATINA_TRY_HTTP(catalog::Print print, ctx.server.catalog->print(id));
  const std::string& name = ctx.params.at(1);
  // Only a file the print's row names (never a path the request makes up).
  PATINA_TRY_HTTP(protocol::PrintFiles stored, protocol::PrintFiles::parse(print.files_json, print.id));
  const std::string wanted = protocol::PrintFiles::prefix(id) + name;
  const std::vector<std::string> keys = stored.keys();
  if (std::find(keys.begin(), keys.end(), wanted) == keys.end()) {
    return jsonError(protocol::notFound("print " + std::to_string(id) + " has no file '" + name + "'"));
  }
  const std::filesystem::path file = ctx.server.options.data_dir / wanted;
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat info {};
  if (fd < 0 || ::fstat(fd, &info) != 0) {
    if (fd >= 0) ::close(fd);
    return jsonError(protocol::notFound("print " + std::to_string(id) + " file '" + name + "' is missing"));
  }
  auto owner = std::shared_ptr<const void>(nullptr, [fd](const void*) { ::close(fd); });
  // A print's files never change once its job is done: the key, size and write time name them.
  const std::string etag = "\"print-" + std::to_string(id) + "-" + name + "-" + std::to_string(info.st_size) + "-" +
                           std::to_string(info.st_mtim.tv_sec) + "\"";
  const FileBody body{owner, fd, 0, std::uint64_t(info.st_size)};
  return immutableBody(ctx, etag, "private, max-age=31536000, immutable", std::uint64_t(info.st_size), nullptr, &body,
                       name.ends_with(".tif") ? std::string_view("image/tiff") : mimeTypeFor(name));
}

}  // namespace

void registerPrintRoutes(Router& router) {
  using http::verb;
  router.add(buffered(verb::post, "/api/models/{id}/prints", createPrint));
  router.add(bodiless(verb::get, "/api/prints/{pid}", getPrint));
  router.add(bodiless(verb::get, "/api/prints/{pid}/files/{name}", getPrintFile));
}

}  // namespace patina::server
