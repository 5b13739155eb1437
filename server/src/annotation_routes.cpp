// Annotations: a model's hot spots (GET/POST /api/models/{id}/hotspots, GET/PUT/DELETE
// …/{hid}, If-Match revisions), the images image hot spots show (POST /api/models/{id}/images,
// GET …/images/{name}: PNG, JPEG or WebP by content, through the blob store) and its layout
// document (GET/PUT /api/models/{id}/layout).
#include <nlohmann/json.hpp>

#include "patina/protocol/hotspot.h"
#include "patina/protocol/layout.h"
#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

namespace {

// The catalog row <-> the protocol document (protocol/hotspot.h validates and sanitises).

protocol::Hotspot hotspotDocument(const catalog::Hotspot& row) {
  protocol::Hotspot h;
  h.position = row.position;
  h.normal = row.normal;
  h.title = row.title;
  h.body = row.body;
  for (auto kind : {protocol::HotspotKind::kText, protocol::HotspotKind::kImage, protocol::HotspotKind::kLink,
                    protocol::HotspotKind::kModel}) {
    if (row.kind == protocol::hotspotKindName(kind)) h.kind = kind;
  }
  h.target = row.target;
  h.ordinal = row.ordinal;
  h.id = row.id;
  h.revision = row.revision;
  h.updated_ms = row.updated_ms;
  return h;
}

// `row` with the document's members; its id, model, revision and time are kept.
catalog::Hotspot hotspotRow(catalog::Hotspot row, const protocol::Hotspot& h) {
  row.position = h.position;
  row.normal = h.normal;
  row.title = h.title;
  row.body = h.body;
  row.kind = protocol::hotspotKindName(h.kind);
  row.target = h.target;
  row.ordinal = h.ordinal;
  return row;
}

json hotspotJson(const catalog::Hotspot& row) { return hotspotDocument(row).toJson(); }

std::string hotspotEtag(const catalog::Hotspot& h) {
  return "\"h" + std::to_string(h.id) + "-r" + std::to_string(h.revision) + "\"";
}

std::string layoutEtag(const catalog::Layout& l) {
  return "\"l" + std::to_string(l.model_id) + "-r" + std::to_string(l.revision) + "\"";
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
  if (auto not_modified = notModified(ctx, etag, "no-cache")) return std::move(*not_modified);
  Response res = jsonResponse(http::status::ok, {{"hotspots", out}});
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, "no-cache");
  return res;
}

Response createHotspot(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(protocol::Hotspot h, protocol::Hotspot::fromJson(doc));
  catalog::Hotspot row;
  row.model_id = model.id;
  PATINA_TRY_HTTP(auto created, ctx.server.catalog->createHotspot(hotspotRow(row, h)));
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
  if (auto not_modified = notModified(ctx, etag, "no-cache")) return std::move(*not_modified);
  Response res = jsonResponse(http::status::ok, hotspotJson(h));
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, "no-cache");
  return res;
}

Response updateHotspot(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_TRY_HTTP(std::int64_t id, idParam(ctx, 1, "hotspot"));
  PATINA_TRY_HTTP(auto current, ctx.server.catalog->hotspot(model.id, id));
  PATINA_JSON_BODY(json doc, ctx);
  PATINA_TRY_HTTP(auto expected, ifMatchRevision(ctx, "h" + std::to_string(id) + "-r"));
  if (!expected) return preconditionRequired("hotspot");
  PATINA_TRY_HTTP(protocol::Hotspot h, protocol::Hotspot::fromJson(doc, hotspotDocument(current)));
  auto updated = ctx.server.catalog->updateHotspot(hotspotRow(current, h), expected);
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

// --- hot-spot images ---

// The largest image an upload may have (a hot-spot panel shows it; a photo of a detail, not a
// print master); more is refused with 413 before the body is read.
constexpr std::uint64_t kMaxHotspotImageBytes = 8u << 20;
// Content-addressed (the name is the SHA-256 of the bytes): an image URL never changes meaning.
constexpr std::string_view kImmutable = "public, max-age=31536000, immutable";

// The type of an image by its first bytes (PNG signature, JPEG SOI + marker, RIFF....WEBP):
// "png", "jpg", "webp", or "" for anything else.
std::string imageExtension(std::string_view bytes) {
  if (bytes.starts_with(std::string_view("\x89PNG\r\n\x1a\n", 8))) return "png";
  if (bytes.size() >= 4 && bytes.starts_with("\xff\xd8\xff")) return "jpg";
  if (bytes.size() >= 16 && bytes.starts_with("RIFF") && bytes.substr(8, 4) == "WEBP") return "webp";
  return "";
}

std::string imageKey(std::int64_t model_id, const std::string& name) {
  return "images/" + std::to_string(model_id) + "/" + name;
}

Response uploadImage(RequestContext& ctx) {
  PATINA_REFUSE(requireRole(ctx, Role::kStaff));
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  std::string ext = imageExtension(ctx.body);
  if (ext.empty())
    return jsonError(protocol::invalidArgument("image: not a PNG, JPEG or WebP file (by its first bytes)"));
  std::string sha256 = catalog::sha256Hex(ctx.body);
  std::string name = sha256 + "." + ext;
  Status stored = ctx.server.blobs->putBytes(imageKey(model.id, name), ctx.body);
  if (!stored.isOk()) return jsonError(stored);
  std::string url = "/api/models/" + std::to_string(model.id) + "/images/" + name;
  Response res = jsonResponse(
      http::status::created,
      {{"image",
        {{"url", url}, {"sha256", sha256}, {"size", ctx.body.size()}, {"type", std::string(mimeTypeFor(name))}}}});
  res.set(http::field::location, url);
  return res;
}

Response getImage(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  const std::string& name = ctx.params.at(1);
  auto missing = [&] { return jsonError(protocol::notFound("image '" + name + "' not found")); };
  if (!protocol::isHotspotImageName(name)) return missing();
  std::string etag = strongEtag(name.substr(0, 64));
  if (auto not_modified = notModified(ctx, etag, kImmutable)) return std::move(*not_modified);
  auto reader = ctx.server.blobs->open(imageKey(model.id, name));
  if (!reader.isOk())
    return reader.status().code() == protocol::StatusCode::kNotFound ? missing() : jsonError(reader.status());
  PATINA_TRY_HTTP(std::string bytes, (*reader)->read(0, (*reader)->size()));
  Response res{http::status::ok, 11};
  res.set(http::field::content_type, mimeTypeFor(name));
  res.set(http::field::etag, etag);
  res.set(http::field::cache_control, kImmutable);
  res.set("X-Content-Type-Options", "nosniff");
  res.body() = std::move(bytes);
  return res;
}

// --- layout ---

Response getLayout(RequestContext& ctx) {
  PATINA_TRY_HTTP(auto model, modelParam(ctx));
  PATINA_REFUSE(requireViewable(ctx, model));
  PATINA_TRY_HTTP(auto layout, ctx.server.catalog->layout(model.id));
  if (layout.revision == 0) {
    // ?default=1 (the viewer, the staff page): the default layout with the ETag of revision 0
    // (a PUT with it succeeds only while none is stored), instead of a 404 that a browser
    // reports as an error for every model that has no layout.
    auto fallback = ctx.query.find("default");
    if (fallback != ctx.query.end() && fallback->second == "1") {
      std::string etag = layoutEtag(layout);
      if (auto not_modified = notModified(ctx, etag, "no-cache")) return std::move(*not_modified);
      Response res = jsonResponse(http::status::ok, protocol::Layout{}.toJson());
      res.set(http::field::etag, etag);
      res.set(http::field::cache_control, "no-cache");
      return res;
    }
    return jsonError(protocol::notFound("model " + std::to_string(model.id) + " has no layout"));
  }
  std::string etag = layoutEtag(layout);
  if (auto not_modified = notModified(ctx, etag, "no-cache")) return std::move(*not_modified);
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
  PATINA_TRY_HTTP(protocol::Layout layout, protocol::Layout::fromJson(doc));
  PATINA_TRY_HTTP(auto current, ctx.server.catalog->layout(model.id));
  PATINA_TRY_HTTP(auto expected, ifMatchRevision(ctx, "l" + std::to_string(model.id) + "-r"));
  // The ETag of revision 0 (GET …/layout?default=1 while none is stored): only while none is.
  if (ctx.header[http::field::if_match] == layoutEtag(catalog::Layout{model.id, "", 0, 0})) expected = 0;
  if (!expected && current.revision > 0) return preconditionRequired("layout");
  if (!expected) expected = 0;
  auto stored = ctx.server.catalog->putLayout(model.id, layout.toJsonText(), expected);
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

}  // namespace

void registerAnnotationRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/hotspots", listHotspots));
  router.add(buffered(verb::post, "/api/models/{id}/hotspots", createHotspot));
  router.add(bodiless(verb::get, "/api/models/{id}/hotspots/{hid}", getHotspot));
  router.add(buffered(verb::put, "/api/models/{id}/hotspots/{hid}", updateHotspot));
  router.add(bodiless(verb::delete_, "/api/models/{id}/hotspots/{hid}", deleteHotspot));
  Route upload_image = buffered(verb::post, "/api/models/{id}/images", uploadImage);
  upload_image.body_limit = kMaxHotspotImageBytes;
  router.add(std::move(upload_image));
  router.add(bodiless(verb::get, "/api/models/{id}/images/{name}", getImage));
  router.add(bodiless(verb::get, "/api/models/{id}/layout", getLayout));
  router.add(buffered(verb::put, "/api/models/{id}/layout", putLayout));
}

}  // namespace patina::server
