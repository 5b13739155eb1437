// The messages of GET /api/ws: see ws_messages.h.
#include "patina/protocol/ws_messages.h"

namespace patina::protocol {

using nlohmann::json;

namespace {

WsClientMessageResult refused(json id, std::string message) {
  WsClientMessageResult result;
  result.refusal = WsRefusal{std::move(id), std::move(message)};
  return result;
}

WsClientMessageResult accepted(WsClientMessage message) {
  WsClientMessageResult result;
  result.message = std::move(message);
  return result;
}

}  // namespace

json WsClientMessage::toJson() const {
  switch (type) {
    case Type::kSubscribe: return {{"type", "subscribe"}, {"job", job}};
    case Type::kUnsubscribe: return {{"type", "unsubscribe"}, {"job", job}};
    case Type::kRequest: return {{"type", "request"}, {"id", id}, {"url", url}, {"priority", priority}};
    case Type::kAuth: return {{"type", "auth"}, {"token", token}};
    case Type::kCancel: break;
  }
  return {{"type", "cancel"}, {"id", id}};
}

WsClientMessageResult wsClientMessageFromJson(const json& document) {
  if (!document.is_object() || !document.contains("type") || !document["type"].is_string()) {
    return refused(nullptr, "message is not a JSON object with a type");
  }
  const std::string type = document["type"].get<std::string>();
  auto integer = [&](const char* key) { return document.contains(key) && document[key].is_number_integer(); };
  WsClientMessage message;
  if (type == "subscribe" || type == "unsubscribe") {
    if (!integer("job")) return refused(nullptr, "job: must be an integer");
    message.type = type == "subscribe" ? WsClientMessage::Type::kSubscribe : WsClientMessage::Type::kUnsubscribe;
    message.job = document["job"].get<std::int64_t>();
    return accepted(std::move(message));
  }
  if (type == "request") {
    if (!integer("id") || !document.contains("url") || !document["url"].is_string()) {
      return refused(document.contains("id") ? document["id"] : json(nullptr), "request needs an integer id and a url");
    }
    message.type = WsClientMessage::Type::kRequest;
    message.id = document["id"].get<std::int64_t>();
    message.url = document["url"].get<std::string>();
    if (document.contains("priority") && document["priority"].is_number()) {
      message.priority = document["priority"].get<double>();
    }
    return accepted(std::move(message));
  }
  if (type == "cancel") {
    if (!integer("id")) return refused(nullptr, "cancel needs an integer id");
    message.type = WsClientMessage::Type::kCancel;
    message.id = document["id"].get<std::int64_t>();
    return accepted(std::move(message));
  }
  if (type == "auth") {
    if (!document.contains("token") || !document["token"].is_string() || document["token"].get<std::string>().empty()) {
      return refused(nullptr, "auth needs a token string");
    }
    message.type = WsClientMessage::Type::kAuth;
    message.token = document["token"].get<std::string>();
    return accepted(std::move(message));
  }
  return refused(nullptr, "unknown message type '" + type + "'");
}

json WsError::toJson() const { return {{"type", "error"}, {"id", id}, {"status", status}, {"message", message}}; }

std::string wsAuthAcceptedText(std::string_view role, std::string_view label) {
  return json{{"type", "auth"}, {"role", role}, {"label", label}}.dump();
}

std::string wsJobUpdateText(std::string_view job_json) {
  std::string text = R"({"type":"job","job":)";
  text.append(job_json).append("}");
  return text;
}

json WsChunkHeader::toJson() const {
  return {{"type", "chunk"}, {"id", id}, {"url", url}, {"etag", etag}, {"bytes", bytes}};
}

std::string WsChunkHeader::framePrefix() const {
  const std::string header = toJson().dump();
  const auto n = static_cast<std::uint32_t>(header.size());
  std::string out;
  out.reserve(4 + header.size());
  for (int k = 0; k < 4; ++k) out += static_cast<char>((n >> (8 * k)) & 0xff);
  out += header;
  return out;
}

}  // namespace patina::protocol
