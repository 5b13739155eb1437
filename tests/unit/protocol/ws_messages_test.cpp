// The messages of GET /api/ws (protocol/ws_messages.h): what the client sends, read as the
// server reads it, and what the server sends back, byte for byte.
#include "patina/protocol/ws_messages.h"

#include <gtest/gtest.h>

namespace patina::protocol {
namespace {

using nlohmann::json;

WsClientMessage read(const json& document) {
  WsClientMessageResult result = wsClientMessageFromJson(document);
  EXPECT_TRUE(result.message.has_value()) << document.dump() << ": " << (result.refusal ? result.refusal->message : "");
  return result.message.value_or(WsClientMessage{});
}

WsRefusal refusal(const json& document) {
  WsClientMessageResult result = wsClientMessageFromJson(document);
  EXPECT_FALSE(result.message.has_value()) << document.dump();
  return result.refusal.value_or(WsRefusal{});
}

TEST(WsClientMessage, readsEveryTypeAndWritesItBack) {
  const json messages[] = {
      {{"type", "subscribe"}, {"job", 7}},
      {{"type", "unsubscribe"}, {"job", 7}},
      {{"type", "request"}, {"id", 3}, {"url", "/api/models/1/versions/1/nodes/0"}, {"priority", 2.5}},
      {{"type", "cancel"}, {"id", 3}},
      {{"type", "auth"}, {"token", "pt_secret"}}};
  for (const json& m : messages) EXPECT_EQ(read(m).toJson(), m);
  const WsClientMessage request = read(messages[2]);
  EXPECT_EQ(request.type, WsClientMessage::Type::kRequest);
  EXPECT_EQ(request.id, 3);
  EXPECT_EQ(request.url, "/api/models/1/versions/1/nodes/0");
  EXPECT_EQ(request.priority, 2.5);
}

TEST(WsClientMessage, aMissingOrNonNumericPriorityIsZeroAndOtherMembersAreIgnored) {
  EXPECT_EQ(read({{"type", "request"}, {"id", 1}, {"url", "/x"}}).priority, 0);
  EXPECT_EQ(read({{"type", "request"}, {"id", 1}, {"url", "/x"}, {"priority", "high"}}).priority, 0);
  EXPECT_EQ(read({{"type", "subscribe"}, {"job", 2}, {"extra", true}}).job, 2);
}

TEST(WsClientMessage, refusalsCarryTheServersMessagesAndTheIdToEcho) {
  EXPECT_EQ(refusal(json::array()).message, "message is not a JSON object with a type");
  EXPECT_EQ(refusal({{"type", 5}}).message, "message is not a JSON object with a type");
  EXPECT_EQ(refusal({{"job", 5}}).message, "message is not a JSON object with a type");
  EXPECT_EQ(refusal({{"type", "subscribe"}, {"job", "5"}}).message, "job: must be an integer");
  EXPECT_EQ(refusal({{"type", "unsubscribe"}}).message, "job: must be an integer");
  const WsRefusal no_url = refusal({{"type", "request"}, {"id", 9}});
  EXPECT_EQ(no_url.message, "request needs an integer id and a url");
  EXPECT_EQ(no_url.id, 9);
  EXPECT_EQ(refusal({{"type", "request"}, {"id", "nine"}, {"url", "/x"}}).id, "nine");
  EXPECT_TRUE(refusal({{"type", "request"}, {"url", "/x"}}).id.is_null());
  EXPECT_EQ(refusal({{"type", "cancel"}, {"id", 1.5}}).message, "cancel needs an integer id");
  EXPECT_EQ(refusal({{"type", "auth"}}).message, "auth needs a token string");
  EXPECT_EQ(refusal({{"type", "auth"}, {"token", ""}}).message, "auth needs a token string");
  EXPECT_EQ(refusal({{"type", "auth"}, {"token", 7}}).message, "auth needs a token string");
  EXPECT_EQ(refusal({{"type", "bogus"}}).message, "unknown message type 'bogus'");
  EXPECT_TRUE(refusal({{"type", "bogus"}}).id.is_null());
}

TEST(WsServerMessages, errorsJobUpdatesAndChunkFramesHaveTheirExactBytes) {
  EXPECT_EQ((WsError{4, 404, "not a chunk URL"}).toJson().dump(),
            R"({"id":4,"message":"not a chunk URL","status":404,"type":"error"})");
  EXPECT_EQ((WsError{nullptr, 400, "x"}).toJson().dump(), R"({"id":null,"message":"x","status":400,"type":"error"})");
  EXPECT_EQ(wsJobUpdateText(R"({"id":1})"), R"({"type":"job","job":{"id":1}})");
  EXPECT_EQ(wsAuthAcceptedText("staff", "Curator"), R"({"label":"Curator","role":"staff","type":"auth"})");
  const WsChunkHeader header{3, "/api/models/1/versions/1/nodes/0", "\"abc\"", 120};
  const std::string json_text =
      R"({"bytes":120,"etag":"\"abc\"","id":3,"type":"chunk","url":"/api/models/1/versions/1/nodes/0"})";
  EXPECT_EQ(header.toJson().dump(), json_text);
  const std::string prefix = header.framePrefix();
  ASSERT_EQ(prefix.size(), 4 + json_text.size());
  const auto length = static_cast<std::uint32_t>(static_cast<unsigned char>(prefix[0])) |
                      static_cast<std::uint32_t>(static_cast<unsigned char>(prefix[1])) << 8 |
                      static_cast<std::uint32_t>(static_cast<unsigned char>(prefix[2])) << 16 |
                      static_cast<std::uint32_t>(static_cast<unsigned char>(prefix[3])) << 24;
  EXPECT_EQ(length, json_text.size());
  EXPECT_EQ(prefix.substr(4), json_text);
}

}  // namespace
}  // namespace patina::protocol
