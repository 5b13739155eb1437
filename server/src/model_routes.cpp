// Models: GET/POST /api/models, GET/PATCH/DELETE /api/models/{id}, POST /api/models/{id}/bake,
// and the thumbnails (GET /api/models/{id}/thumbnail.png, …/versions/{v}/thumbnail.png).
#include <algorithm>
#include <iostream>

#include <nlohmann/json.hpp>

#include "patina/protocol/model_file_format.h"
#include "patina/protocol/model_index.h"
#include "patina/protocol/model_requests.h"
#include "patina/protocol/scene.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

// The blob key of a version's thumbnail: next to its index in a patina-model/2 folder
// ("models/7/3/thumbnail.png"); a patina-model/1 version (one file) has none.
std::string thumbnailKey(const catalog::Version& version) {
  if (version.path.ends_with(".sqlite")) return {};
  return version.path + "/" + protocol::kModelPackThumbnailFile;
}

json modelJson(ServerContext& server, const catalog::Model& model) {
  json out = {{"id", model.id},
              {"name", model.name},
              {"public", model.is_public},
              {"visibility", model.is_public ? "public" : "private"}};
  // The stored scene read as a scene (protocol/scene.h) and written canonically; null if it does not read.
  auto scene = protocol::parseScene(model.scene_json);
  out["scene"] = scene.isOk() ? protocol::sceneToJson(*scene) : json(nullptr);
  std::optional<std::int64_t> job_id;
  out["state"] = modelState(server, model, job_id);
  out["job"] = job_id ? json(*job_id) : json(nullptr);
  out["version"] = nullptr;
  out["index"] = nullptr;
  out["attributes"] = json::array();
  out["stats"] = json::object();
  out["thumbnail"] = nullptr;
  if (model.current_version) {
    auto version = server.catalog->version(*model.current_version);
    if (version.isOk()) {
      out["version"] = version->number;
      out["index"] = versionBase(model.id, version->number) + "index.json";
      // The version's own (immutable) URL, when the worker rendered one.
      if (server.blobs->stat(thumbnailKey(*version)).isOk()) {
        out["thumbnail"] = versionBase(model.id, version->number) + protocol::kModelPackThumbnailFile;
      }
      auto open = server.versions->get(*server.catalog, server.options.data_dir, model.id, version->number);
      if (open.isOk()) {
        // protocol/model_index.h; an index that does not read leaves attributes and stats empty.
        auto index = protocol::ModelIndex::parse(open.value()->file->indexJson());
        if (index.isOk()) {
          out["attributes"] = index->attributesJson();
          out["stats"] = {
              {"nodes", index->nodes.size()}, {"bytes", index->totalBytes()}, {"triangles", index->finestTriangles()}};
        }
      }
    }
  }
  return out;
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
  PATINA_TRY_HTTP(protocol::ModelCreateRequest request, protocol::ModelCreateRequest::fromJson(doc));
  PATINA_TRY_HTTP(auto model, ctx.server.catalog->createModel(request.name, protocol::sceneToJson(request.scene).dump(),
                                                              request.is_public));
  Response res = jsonResponse(http::status::created, modelJson(ctx.server, model));
  res.set(http::field::location, "/api/models/" + std::to_string(model.id));
  return res;
}

Response getModel(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  // The one route that tells an anonymous client a private model is there (and nothing else
  // about it), so the viewer can show "private — sign in" rather than "not found".
  if (!model.is_public && !ctx.token) return privateModel(model.id);
  return jsonResponse(http::status::ok, modelJson(ctx.server, model));
}

Response patchModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(protocol::ModelPatchRequest request, protocol::ModelPatchRequest::fromJson(doc));
  PATINA_TRY_HTTP(model,
                  ctx.server.catalog->updateModel(model.id, catalog::ModelPatch{request.name, request.is_public}));
  // This server's caches take the change now (other servers: within kVisibilityRecheckMs).
  ctx.server.versions->setVisibility(model.id, model.is_public);
  if (!model.is_public) ctx.server.responses->eraseModel(model.id);
  return jsonResponse(http::status::ok, modelJson(ctx.server, model));
}

// Removes `key`'s blob; a failure is logged (the orphan sweep removes what is left).
void removeBlob(ServerContext& server, const std::string& key, int& failures) {
  Status removed = server.blobs->remove(key);
  if (!removed.isOk()) {
    ++failures;
    std::cerr << "patina-server: model delete: cannot remove " << key << ": " << removed.message()
              << " (the orphan sweep will)\n";
  }
}

void removeBlobsUnder(ServerContext& server, const std::string& prefix, int& failures) {
  auto blobs = server.blobs->list(prefix);
  if (!blobs.isOk()) {
    ++failures;
    std::cerr << "patina-server: model delete: cannot list " << prefix << ": " << blobs.status().message() << "\n";
    return;
  }
  for (const auto& blob : *blobs) removeBlob(server, blob.key, failures);
}

// DELETE /api/models/{id}: the catalog first, in one transaction (Catalog::deleteModel), then the
// files no row names any more. A delete cut off between the two leaves only files no row names,
// which the workers' orphan sweep removes (docs/blob_store.md "Sweeping"): no row ever names a
// missing file.
Response deleteModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 0, "model"));
  const std::int64_t started_ms = ctx.server.catalog->nowMs();
  PATINA_TRY_HTTP(catalog::DeletedModel deleted, ctx.server.catalog->deleteModel(id));
  ctx.server.versions->forgetModel(id);
  ctx.server.responses->eraseModel(id);
  ServerContext& server = ctx.server;
  int failures = 0;
  for (const std::string& path : deleted.version_paths) {
    if (path.ends_with(".sqlite")) {
      removeBlob(server, path, failures);
    } else {
      removeBlobsUnder(server, path + "/", failures);
    }
  }
  removeBlobsUnder(server, "cache/model" + std::to_string(id) + "/", failures);
  removeBlobsUnder(server, "images/" + std::to_string(id) + "/", failures);
  removeBlobsUnder(server, "exports/" + std::to_string(id) + "/", failures);  // GLB / 3D Tiles exports
  removeBlobsUnder(server, "models/" + std::to_string(id) + "/", failures);   // unpublished leftovers
  for (std::int64_t print : deleted.print_ids) {
    removeBlobsUnder(server, "prints/" + std::to_string(print) + "/", failures);
  }
  for (const std::string& sha : deleted.freed_uploads) {
    // Bytes stored again since the delete began (another PUT of the same file, whose row is on
    // its way) are kept: its commit made the blob fresh.
    const std::string key = "uploads/" + sha;
    auto info = server.blobs->stat(key);
    if (info.isOk() && info->modified_ms < started_ms) removeBlob(server, key, failures);
  }
  Response res{http::status::no_content, 11};
  return res;
}

// GET /api/models/{id}/thumbnail.png (the current version's) and
// /api/models/{id}/versions/{v}/thumbnail.png (immutable).
Response thumbnailOf(RequestContext& ctx, const catalog::Model& model, const catalog::Version& version,
                     bool immutable) {
  const std::string key = thumbnailKey(version);
  auto missing = [&] {
    return jsonError(protocol::notFound("model " + std::to_string(model.id) + " version " +
                                        std::to_string(version.number) + " has no thumbnail"));
  };
  if (key.empty()) return missing();
  auto reader = ctx.server.blobs->open(key);
  if (!reader.isOk()) {
    return reader.status().code() == protocol::StatusCode::kNotFound ? missing() : jsonError(reader.status());
  }
  PATINA_TRY_HTTP(std::string bytes, (*reader)->read(0, (*reader)->size()));
  const std::string etag = strongEtag(catalog::sha256Hex(bytes));
  // The current version's URL changes what it names at the next publish: cached, but asked again.
  const std::string cache_control = immutable ? std::string(immutableCacheControl(model.is_public))
                                              : std::string(model.is_public ? "public" : "private") + ", no-cache";
  if (auto not_modified = notModified(ctx, etag, cache_control)) return std::move(*not_modified);
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, "image/png");
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, cache_control);
  res.set("X-Content-Type-Options", "nosniff");
  res.body() = std::move(bytes);
  return res;
}

Response getThumbnail(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  if (!model.current_version) {
    return jsonError(protocol::notFound("model " + std::to_string(model.id) + " has no published version"));
  }
  PATINA_TRY_HTTP(auto version, ctx.server.catalog->version(*model.current_version));
  return thumbnailOf(ctx, model, version, false);
}

Response getVersionThumbnail(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  auto number = parseId(ctx.params.at(1));
  if (!number || *number > 1000000)
    return jsonError(protocol::notFound("version '" + ctx.params.at(1) + "' not found"));
  PATINA_TRY_HTTP(auto version, ctx.server.catalog->versionByNumber(model.id, static_cast<int>(*number)));
  return thumbnailOf(ctx, model, version, true);
}

Response bakeModel(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  if (!ctx.body.empty()) {
    PATINA_JSON_BODY(json doc, ctx);
    PATINA_TRY_HTTP(protocol::BakeRequest request, protocol::BakeRequest::fromJson(doc));
    if (request.scene) {
      const protocol::Scene& scene = *request.scene;
      // A reference that does not resolve leaves the stored scene as it was.
      if (scene.deviation) {
        protocol::DeviationEffect probe = *scene.deviation;
        auto reference = resolveDeviationReference(ctx.server, probe);
        if (!reference.isOk()) return jsonError(reference.status());
      }
      Status st = ctx.server.catalog->setModelScene(model.id, protocol::sceneToJson(scene).dump());
      if (!st.isOk()) return jsonError(st);
      PATINA_TRY_HTTP(model, ctx.server.catalog->model(model.id));
    }
  }
  PATINA_TRY_HTTP(auto job, enqueueBake(ctx.server, model));
  return jsonResponse(http::status::accepted, {{"job", job.id}});
}

}  // namespace

void registerModelRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models", listModels));
  router.add(buffered(verb::post, "/api/models", createModel));
  router.add(bodiless(verb::get, "/api/models/{id}", getModel));
  router.add(buffered(verb::patch, "/api/models/{id}", patchModel));
  router.add(bodiless(verb::delete_, "/api/models/{id}", deleteModel));
  router.add(bodiless(verb::get, "/api/models/{id}/thumbnail.png", getThumbnail));
  router.add(bodiless(verb::get, "/api/models/{id}/versions/{version}/thumbnail.png", getVersionThumbnail));
  router.add(buffered(verb::post, "/api/models/{id}/bake", bakeModel));
}

}  // namespace patina::server
