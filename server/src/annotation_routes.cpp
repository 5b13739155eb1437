// Annotations: a model's hot spots (GET/POST /api/models/{id}/hotspots, GET/PUT/DELETE
// …/{hid}, If-Match revisions) and its layout document (GET/PUT /api/models/{id}/layout).
#include <array>
#include <cctype>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "route_helpers.h"
#include "routes.h"
#include "server_context.h"

namespace patina::server {

using catalog::Role;
using nlohmann::json;
using protocol::Status;
using protocol::StatusOr;

namespace {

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
  static const std::set<std::string> kKeys = {"position", "normal",  "title", "body",    "kind",
                                              "target",   "ordinal", "id",    "updated", "revision"};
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
  PATINA_ASSIGN_OR_RETURN(h.kind, optionalString(doc, "kind", "hotspot.kind", "text"));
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
  return {{"id", h.id},
          {"position", h.position},
          {"normal", h.normal},
          {"title", h.title},
          {"body", h.body},
          {"kind", h.kind},
          {"target", h.target.empty() ? json(nullptr) : json(h.target)},
          {"ordinal", h.ordinal},
          {"revision", h.revision},
          {"updated", h.updated_ms}};
}

Status validateLayout(const json& doc) {
  static const std::set<std::string> kTop = {"version", "panels", "sync", "buttons", "title"};
  static const std::set<std::string> kPanelKinds = {"viewer", "text", "image", "hotspots", "models"};
  static const std::set<std::string> kPanelKeys = {"id", "kind", "title", "model", "x", "y", "w", "h", "text", "src"};
  static const std::set<std::string> kActions = {"resetView", "toggleHotspots", "toggleLight", "toggleAttribute",
                                                 "link"};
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
        if (!kPanelKeys.count(key)) {
          return protocol::invalidArgument(std::string(at).append(".").append(key).append(": unknown field"));
        }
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
          return protocol::invalidArgument(std::string(at).append(".").append(key).append(": unknown field"));
        }
      }
      if (!b.contains("label") || !b["label"].is_string() || b["label"].get<std::string>().empty() ||
          b["label"].get<std::string>().size() > 200) {
        return protocol::invalidArgument(at + ".label: must be a string of 1 to 200 bytes");
      }
      if (!b.contains("action") || !b["action"].is_string() || !kActions.count(b["action"].get<std::string>())) {
        return protocol::invalidArgument(
            at + ".action: must be one of link, resetView, toggleAttribute, toggleHotspots, toggleLight");
      }
      if (b["action"] == "link" &&
          (!b.contains("target") || !b["target"].is_string() || !isHttpUrl(b["target"].get<std::string>()))) {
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
  if (layout.revision == 0)
    return jsonError(protocol::notFound("model " + std::to_string(model.id) + " has no layout"));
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

}  // namespace

void registerAnnotationRoutes(Router& router) {
  using http::verb;
  router.add(bodiless(verb::get, "/api/models/{id}/hotspots", listHotspots));
  router.add(buffered(verb::post, "/api/models/{id}/hotspots", createHotspot));
  router.add(bodiless(verb::get, "/api/models/{id}/hotspots/{hid}", getHotspot));
  router.add(buffered(verb::put, "/api/models/{id}/hotspots/{hid}", updateHotspot));
  router.add(bodiless(verb::delete_, "/api/models/{id}/hotspots/{hid}", deleteHotspot));
  router.add(bodiless(verb::get, "/api/models/{id}/layout", getLayout));
  router.add(buffered(verb::put, "/api/models/{id}/layout", putLayout));
}

}  // namespace patina::server
