// Hot spots (protocol/hotspot.h): the body of POST/PUT …/hotspots and the items the server lists.
#include "patina/protocol/hotspot.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace patina::protocol {
namespace {

using nlohmann::json;

std::string messageOf(const json& doc) {
  auto h = Hotspot::fromJson(doc);
  return h.isOk() ? "ok" : h.status().message();
}

TEST(Hotspot, readsEveryMemberAndWritesTheServersForm) {
  auto h = Hotspot::fromJson({{"position", {1, 2, 3}},
                              {"normal", {0, 3, 4}},
                              {"title", "Crack"},
                              {"body", "a <b>deep</b> crack"},
                              {"kind", "link"},
                              {"target", "https://example.org/crack"},
                              {"ordinal", -5},
                              {"id", 99},
                              {"revision", 7},
                              {"updated", 123}});
  ASSERT_TRUE(h.isOk()) << h.status().toString();
  EXPECT_EQ(h->normal, (std::array<double, 3>{0, 0.6, 0.8}));
  EXPECT_EQ(h->body, "a deep crack");
  EXPECT_EQ(h->kind, HotspotKind::kLink);
  EXPECT_EQ(h->ordinal, -5);
  EXPECT_EQ(h->id, 0) << "server-assigned members are not read from a client";
  h->id = 4;
  h->revision = 2;
  h->updated_ms = 1000;
  EXPECT_EQ(h->toJson(), json({{"id", 4},
                               {"position", {1, 2, 3}},
                               {"normal", {0, 0.6, 0.8}},
                               {"title", "Crack"},
                               {"body", "a deep crack"},
                               {"kind", "link"},
                               {"target", "https://example.org/crack"},
                               {"ordinal", -5},
                               {"revision", 2},
                               {"updated", 1000}}));
}

TEST(Hotspot, aTextHotspotWritesANullTarget) {
  auto h = Hotspot::fromJson({{"position", {0, 0, 0}}, {"title", "x"}, {"target", nullptr}});
  ASSERT_TRUE(h.isOk()) << h.status().toString();
  EXPECT_EQ(h->kind, HotspotKind::kText);
  EXPECT_TRUE(h->toJson()["target"].is_null());
}

TEST(Hotspot, anEditKeepsTheBasesNormalAndOrdinalButNotItsBodyOrKind) {
  Hotspot base;
  base.normal = {1, 0, 0};
  base.ordinal = 8;
  base.body = "old";
  base.kind = HotspotKind::kModel;
  base.target = "3";
  auto h = Hotspot::fromJson({{"position", {0, 0, 0}}, {"title", "x"}}, base);
  ASSERT_TRUE(h.isOk()) << h.status().toString();
  EXPECT_EQ(h->normal, (std::array<double, 3>{1, 0, 0}));
  EXPECT_EQ(h->ordinal, 8);
  EXPECT_EQ(h->body, "");
  EXPECT_EQ(h->kind, HotspotKind::kText);
  EXPECT_EQ(h->target, "");
}

TEST(Hotspot, rejectionsNameTheMemberAndWhy) {
  const json p = {1, 2, 3};
  EXPECT_EQ(messageOf(json::array()), "hotspot: must be an object");
  EXPECT_EQ(messageOf({{"title", "x"}}), "hotspot.position: is required");
  EXPECT_EQ(messageOf({{"position", {1, 2}}, {"title", "x"}}), "hotspot.position: must be an array of 3 numbers");
  EXPECT_EQ(messageOf({{"position", {1, "2", 3}}, {"title", "x"}}), "hotspot.position[1]: must be a finite number");
  EXPECT_EQ(messageOf({{"position", p}}), "hotspot.title: must be a string");
  EXPECT_EQ(messageOf({{"position", p}, {"title", ""}}), "hotspot.title: must have 1 to 200 characters");
  EXPECT_EQ(messageOf({{"position", p}, {"title", std::string(200, 'a')}}), "ok");
  EXPECT_EQ(messageOf({{"position", p}, {"title", std::string(201, 'a')}}),
            "hotspot.title: must have 1 to 200 characters");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "a\tb"}}), "hotspot.title: must not contain control characters");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"body", 5}}), "hotspot.body: must be a string");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"body", std::string(20001, 'a')}}),
            "hotspot.body: must have at most 20000 bytes");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"body", "a\x01"}}),
            "hotspot.body: must not contain control characters");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", 5}}), "hotspot.kind: must be a string");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", nullptr}}), "hotspot.kind: must be a string");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", "video"}}),
            "hotspot.kind: must be one of text, image, link, model");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", "image"}, {"target", "javascript:alert(1)"}}),
            "hotspot.target: must be an http or https URL or an uploaded image "
            "(/api/models/{id}/images/{sha256}.png|jpg|webp)");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", "link"}, {"target", "javascript:alert(1)"}}),
            "hotspot.target: must be an http or https URL");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", "model"}, {"target", "../2"}}),
            "hotspot.target: must be a model id");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"kind", "model"}, {"target", "0"}}),
            "hotspot.target: must be a model id");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"target", "https://a.b/"}}),
            "hotspot.target: must be empty for kind text");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"target", 3}}), "hotspot.target: must be a string");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"normal", {0, 0, 0}}}), "hotspot.normal: must not be zero");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"ordinal", 1.5}}), "hotspot.ordinal: must be an integer");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"ordinal", 1000001}}), "hotspot.ordinal: out of range");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"ordinal", 18446744073709551615u}}),
            "hotspot.ordinal: out of range");
  EXPECT_EQ(messageOf({{"position", p}, {"title", "x"}, {"colour", "red"}}), "hotspot.colour: unknown field");
}

TEST(Hotspot, htmlTagsAreStrippedButAComparisonIsKept) {
  EXPECT_EQ(stripHtmlTags("<p>a < b</p><!-- c -->"), "a < b");
  EXPECT_EQ(stripHtmlTags("x <3 y"), "x <3 y");
  EXPECT_EQ(stripHtmlTags("unclosed <b"), "unclosed <b");
}

TEST(Hotspot, urlsIdsAndNamesFollowTheServersRules) {
  EXPECT_TRUE(isHttpUrl("http://a"));
  EXPECT_FALSE(isHttpUrl("http://"));
  EXPECT_FALSE(isHttpUrl("https://a b"));
  EXPECT_FALSE(isHttpUrl("file:///etc/passwd"));
  EXPECT_FALSE(isHttpUrl("https://" + std::string(2041, 'a')));
  EXPECT_TRUE(isDecimalId("42"));
  EXPECT_TRUE(isDecimalId("042"));
  EXPECT_FALSE(isDecimalId("0"));
  EXPECT_FALSE(isDecimalId("-1"));
  EXPECT_FALSE(isDecimalId("1234567890123456789"));
  EXPECT_TRUE(isSafeName("main-view_2.a"));
  EXPECT_FALSE(isSafeName(".hidden"));
  EXPECT_FALSE(isSafeName("a/b"));
  EXPECT_FALSE(isSafeName(std::string(101, 'a')));
}

// Issue 15 item 5: an image hot spot may show an image uploaded to the server.
TEST(Hotspot, anImageTargetIsAnHttpUrlOrAnUploadedImagesPath) {
  const std::string sha(64, 'a');
  EXPECT_TRUE(isHotspotImagePath("/api/models/3/images/" + sha + ".png"));
  EXPECT_TRUE(isHotspotImagePath("/api/models/3/images/" + sha + ".jpg"));
  EXPECT_TRUE(isHotspotImagePath("/api/models/3/images/" + sha + ".webp"));
  EXPECT_FALSE(isHotspotImagePath("/api/models/3/images/" + sha + ".gif"));
  EXPECT_FALSE(isHotspotImagePath("/api/models/3/images/" + std::string(64, 'A') + ".png"));
  EXPECT_FALSE(isHotspotImagePath("/api/models/3/images/" + sha.substr(1) + ".png"));
  EXPECT_FALSE(isHotspotImagePath("/api/models/0/images/" + sha + ".png"));
  EXPECT_FALSE(isHotspotImagePath("/api/models/3/../images/" + sha + ".png"));
  EXPECT_FALSE(isHotspotImagePath("/api/models/3/hotspots/" + sha + ".png"));
  const json p = json::array({0, 0, 0});
  auto h = Hotspot::fromJson(
      {{"position", p}, {"title", "x"}, {"kind", "image"}, {"target", "/api/models/3/images/" + sha + ".png"}});
  ASSERT_TRUE(h.isOk()) << h.status().message();
  EXPECT_EQ(h->target, "/api/models/3/images/" + sha + ".png");
  EXPECT_EQ(
      messageOf(
          {{"position", p}, {"title", "x"}, {"kind", "link"}, {"target", "/api/models/3/images/" + sha + ".png"}}),
      "hotspot.target: must be an http or https URL");
}

}  // namespace
}  // namespace patina::protocol
