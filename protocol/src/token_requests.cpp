// The request body of the token route: see token_requests.h.
#include "patina/protocol/token_requests.h"

#include <nlohmann/json.hpp>

#include "json_fields.h"
#include "patina/protocol/model_requests.h"

namespace patina::protocol {

using nlohmann::json;
namespace jf = json_fields;

StatusOr<TokenCreateRequest> TokenCreateRequest::fromJson(const json& body, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(body, path));
  for (const auto& [key, value] : body.items()) {
    if (key != "role" && key != "label" && key != "expires") {
      return invalidArgument(jf::member(path, key) + ": unknown field");
    }
  }
  TokenCreateRequest request;
  const json role = body.contains("role") ? body["role"] : json();
  if (!role.is_string() || (role != "viewer" && role != "staff" && role != "admin")) {
    return invalidArgument(jf::member(path, "role") + ": must be one of viewer, staff, admin");
  }
  request.role = role.get<std::string>();
  PATINA_ASSIGN_OR_RETURN(request.label, displayNameFromJson(body.contains("label") ? body["label"] : json(),
                                                             jf::member(path, "label"), kTokenLabelMaxChars));
  if (body.contains("expires") && !body["expires"].is_null()) {
    const json& expires = body["expires"];
    if (!expires.is_number_integer() || expires.get<std::int64_t>() <= 0) {
      return invalidArgument(jf::member(path, "expires") + ": must be a positive integer (ms since the epoch)");
    }
    request.expires_ms = expires.get<std::int64_t>();
  }
  return request;
}

StatusOr<SessionCreateRequest> SessionCreateRequest::fromJson(const json& body, const std::string& path) {
  PATINA_RETURN_IF_ERROR(jf::requireObject(body, path));
  for (const auto& [key, value] : body.items()) {
    if (key != "token") return invalidArgument(jf::member(path, key) + ": unknown field");
  }
  const json token = body.contains("token") ? body["token"] : json();
  if (!token.is_string() || token.get<std::string>().empty() || token.get<std::string>().size() > 1024) {
    return invalidArgument(jf::member(path, "token") + ": must be a non-empty string of at most 1024 characters");
  }
  return SessionCreateRequest{token.get<std::string>()};
}

}  // namespace patina::protocol
