// The messages of GET /api/ws (server/src/websocket_session.h; the web client's
// web-client/src/core/WebSocketChunkTransport.js and ui/UploadPage.js speak them).
//
// Client -> server, text frames of JSON:
//   {"type": "auth", "token": T}           authenticate (API clients; only as the first message;
//                                          browsers use the session cookie of the upgrade)
//   {"type": "subscribe",   "job": N}      push the job on every change (staff)
//   {"type": "unsubscribe", "job": N}
//   {"type": "request", "id": R, "url": "/api/models/1/versions/1/nodes/7", "priority"?: P}
//   {"type": "cancel",  "id": R}           drop a request that has not been sent yet
// Server -> client:
//   text   {"type": "auth", "role": "viewer"|"staff"|"admin", "label": L}   the auth message's answer
//   text   {"type": "job", "job": { GET /api/jobs/{job} }}
//   text   {"type": "error", "id": R | null, "status": S, "message": M}
//   binary uint32 little-endian L, L bytes of JSON {"type": "chunk", "id": R, "url", "etag",
//          "bytes": N}, then the N chunk bytes
//
// The reader is safe for untrusted input. Messages are open: members other than the ones above
// are ignored, and a `priority` that is not a number is 0 (the forms the server has always
// accepted). Refusals carry the status the server answers with (400) and, for a request, the id
// to echo: `message is not a JSON object with a type`, `job: must be an integer`, `request needs
// an integer id and a url`, `cancel needs an integer id`, `auth needs a token string`, `unknown
// message type 'x'`.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace patina::protocol {

// A message from the client.
struct WsClientMessage {
  enum class Type { kSubscribe, kUnsubscribe, kRequest, kCancel, kAuth };

  Type type = Type::kRequest;
  std::int64_t job = 0;  // subscribe, unsubscribe
  std::int64_t id = 0;   // request, cancel: the client's request id
  std::string url;       // request: a chunk URL (the server checks it)
  double priority = 0;   // request: higher first
  std::string token;     // auth: the token's secret

  nlohmann::json toJson() const;
};

// Why a client message was refused: its text, and the id to echo (null when none).
struct WsRefusal {
  nlohmann::json id;
  std::string message;
};

// Reads one client message (already parsed as JSON). Either the message or the refusal is set.
struct WsClientMessageResult {
  std::optional<WsClientMessage> message;
  std::optional<WsRefusal> refusal;
};
WsClientMessageResult wsClientMessageFromJson(const nlohmann::json& document);

// {"type": "error", "id": id, "status": status, "message": message}.
struct WsError {
  nlohmann::json id;  // the request id it answers, or null
  int status = 400;   // an HTTP status code
  std::string message;

  nlohmann::json toJson() const;
};

// {"type": "auth", "role": role, "label": label}: the answer to an accepted auth message.
std::string wsAuthAcceptedText(std::string_view role, std::string_view label);

// {"type": "job", "job": <job_json>} where `job_json` is the GET /api/jobs/{job} document's text.
std::string wsJobUpdateText(std::string_view job_json);

// The header of a chunk message, and the binary frame's prefix (length + header JSON) that goes
// before the chunk's bytes.
struct WsChunkHeader {
  std::int64_t id = 0;
  std::string url;
  std::string etag;  // the chunk's strong ETag, quoted
  std::uint64_t bytes = 0;

  nlohmann::json toJson() const;
  std::string framePrefix() const;
};

}  // namespace patina::protocol
