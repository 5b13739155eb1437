// The model routes' request bodies (protocol/model_requests.h): POST /api/models and
// POST /api/models/{id}/bake, with the exact messages the server answers.
#include "patina/protocol/model_requests.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace patina::protocol {
namespace {

using nlohmann::json;

std::string refusal(const json& body) {
  auto request = ModelCreateRequest::fromJson(body);
  EXPECT_FALSE(request.isOk()) << body.dump();
  return request.isOk() ? std::string() : request.status().message();
}

TEST(ModelCreateRequest, readsNameSceneAndVisibility) {
  auto request = ModelCreateRequest::fromJson(
      {{"name", "Minerva d'Arezzo"}, {"scene", {{"version", 1}, {"kind", "print"}}}, {"public", false}});
  ASSERT_TRUE(request.isOk()) << request.status().message();
  EXPECT_EQ(request->name, "Minerva d'Arezzo");
  EXPECT_EQ(request->scene.kind, SceneKind::kPrint);
  EXPECT_FALSE(request->is_public);
}

// PATCH /api/models/{id} (issue 19 item 3).
TEST(ModelPatchRequest, readsNameAndVisibilityAndKeepsWhatIsAbsent) {
  auto both = ModelPatchRequest::fromJson({{"name", "Minerva (Arezzo)"}, {"visibility", "private"}});
  ASSERT_TRUE(both.isOk()) << both.status().message();
  EXPECT_EQ(both->name, "Minerva (Arezzo)");
  EXPECT_EQ(both->is_public, false);
  auto name = ModelPatchRequest::fromJson({{"name", "igea"}});
  ASSERT_TRUE(name.isOk());
  EXPECT_FALSE(name->is_public.has_value());
  auto visibility = ModelPatchRequest::fromJson({{"visibility", "public"}});
  ASSERT_TRUE(visibility.isOk());
  EXPECT_FALSE(visibility->name.has_value());
  EXPECT_EQ(visibility->is_public, true);
}

TEST(ModelPatchRequest, rejectsEachBadMemberNamingItsPath) {
  auto refused = [](const json& body) {
    auto request = ModelPatchRequest::fromJson(body);
    EXPECT_FALSE(request.isOk()) << body.dump();
    return request.isOk() ? std::string() : request.status().message();
  };
  EXPECT_EQ(refused(json::object()), R"(model: needs "name" or "visibility")");
  EXPECT_EQ(refused({{"public", false}}), "model.public: unknown field");
  EXPECT_EQ(refused({{"name", ""}}), "model.name: must have 1 to 200 characters");
  EXPECT_EQ(refused({{"name", "a\tb"}}), "model.name: must not contain control characters");
  EXPECT_EQ(refused({{"name", 7}}), "model.name: must be a string");
  EXPECT_EQ(refused({{"visibility", "hidden"}}), R"(model.visibility: must be "public" or "private")");
  EXPECT_EQ(refused({{"visibility", true}}), R"(model.visibility: must be "public" or "private")");
  EXPECT_EQ(refused(json::array()).rfind("model: must be an object", 0), 0u);
}

TEST(ModelCreateRequest, withoutASceneTakesTheObjectPresetAndIsPublic) {
  auto request = ModelCreateRequest::fromJson({{"name", "igea"}});
  ASSERT_TRUE(request.isOk()) << request.status().message();
  EXPECT_EQ(sceneToJson(request->scene), sceneToJson(scenePreset(SceneKind::kObject)));
  EXPECT_TRUE(request->is_public);
}

TEST(ModelCreateRequest, rejectsEachBadMemberNamingItsPath) {
  EXPECT_EQ(refusal({{"name", "a"}, {"owner", "x"}}), "model.owner: unknown field");
  EXPECT_EQ(refusal({{"name", "a"}, {"a b", 1}}), R"(model["a b"]: unknown field)");
  EXPECT_EQ(refusal(json::object()), "model.name: must be a string");
  EXPECT_EQ(refusal({{"name", 5}}), "model.name: must be a string");
  EXPECT_EQ(refusal({{"name", ""}}), "model.name: must have 1 to 200 characters");
  EXPECT_EQ(refusal({{"name", std::string(201, 'x')}}), "model.name: must have 1 to 200 characters");
  EXPECT_EQ(refusal({{"name", "a\x01"}}), "model.name: must not contain control characters");
  EXPECT_EQ(refusal({{"name", "a"}, {"public", "yes"}}), "model.public: must be a boolean");
  EXPECT_EQ(refusal({{"name", "a"}, {"scene", {{"effects", {{"ambientOcclusion", {{"rays", 0}}}}}}}}),
            "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got 0");
  // Unknown members are refused before the name is read.
  EXPECT_EQ(refusal({{"owner", "x"}}), "model.owner: unknown field");
  EXPECT_EQ(refusal(json::array()), "model: must be an object, got []");
}

TEST(ModelCreateRequest, aNameIsCountedInCharactersNotBytes) {
  std::string name;
  for (int i = 0; i < 200; ++i) name += "\xc3\xa9";  // é, 2 bytes
  auto request = ModelCreateRequest::fromJson({{"name", name}});
  ASSERT_TRUE(request.isOk()) << request.status().message();
  EXPECT_EQ(request->name, name);
  EXPECT_EQ(displayNameFromJson(json(name + "e"), "n", 200).status().message(), "n: must have 1 to 200 characters");
}

TEST(BakeRequest, readsAnOptionalSceneAndRejectsAnythingElse) {
  auto none = BakeRequest::fromJson(json::object());
  ASSERT_TRUE(none.isOk());
  EXPECT_FALSE(none->scene.has_value());
  auto scene = BakeRequest::fromJson({{"scene", {{"kind", "site"}}}});
  ASSERT_TRUE(scene.isOk()) << scene.status().message();
  EXPECT_EQ(scene->scene->kind, SceneKind::kSite);
  EXPECT_EQ(BakeRequest::fromJson({{"scene", json::object()}, {"rays", 3}}).status().message(),
            "bake.rays: unknown field");
  EXPECT_EQ(BakeRequest::fromJson({{"scene", {{"kind", "sculpture"}}}}).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace patina::protocol
