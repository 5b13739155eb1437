// Layouts (protocol/layout.h): the document a viewer applies, GET/PUT /api/models/{id}/layout.
#include "patina/protocol/layout.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace patina::protocol {
namespace {

using nlohmann::json;

const json kFull = {
    {"version", 1},
    {"title", "Minerva"},
    {"credit", "Scan: ISTI-CNR"},
    {"background", "#20a0Ff"},
    {"controls",
     {{"miniView", false},
      {"light", true},
      {"stats", false},
      {"displayMenu", true},
      {"timeSlider", false},
      {"tools", true},
      {"hotspotList", true}}},
    {"camera", {{"target", {1, 2, 3}}, {"distance", 2.5}, {"orientation", {0, 0, 0, 1}}, {"fov", 40}}},
    {"light", {{"direction", {0, 0, 1}}, {"exposure", 1.5}}},
    {"compare",
     {{"left", {{"model", 1}, {"version", 2}}},
      {"right", {{"model", 1}}},
      {"mode", "swipe"},
      {"link", {{"camera", true}, {"light", false}, {"section", true}, {"time", true}, {"display", false}}}}},
    {"kiosk", {{"enabled", true}, {"idleResetSeconds", 90}}},
    {"panels",
     {{{"id", "main"}, {"kind", "viewer"}, {"model", 1}, {"x", 0}, {"y", 0}, {"w", 0.5}, {"h", 1}},
      {{"id", "notes"}, {"kind", "text"}, {"title", "About"}, {"text", "Bronze"}},
      {{"id", "pic"}, {"kind", "image"}, {"src", "https://example.org/a.jpg"}},
      {{"id", "list"}, {"kind", "hotspots"}},
      {{"id", "others"}, {"kind", "models"}}}},
    {"sync", json::array({json::array({"main", "pic"})})},
    {"buttons",
     {{{"label", "Reset"}, {"action", "resetView"}, {"panel", "main"}},
      {{"label", "Site"}, {"action", "link"}, {"target", "https://example.org/"}},
      {{"label", "Colour"}, {"action", "toggleAttribute"}, {"target", "color"}}}}};

std::string messageOf(const json& doc) {
  auto layout = Layout::fromJson(doc);
  return layout.isOk() ? "ok" : layout.status().message();
}

TEST(Layout, everyMemberReadsAndWritesBackEqual) {
  auto layout = Layout::fromJson(kFull);
  ASSERT_TRUE(layout.isOk()) << layout.status().toString();
  EXPECT_EQ(layout->toJson(), kFull);
  EXPECT_EQ(*layout->controls->mini_view, false);
  EXPECT_EQ(layout->camera->distance, 2.5);
  EXPECT_EQ(*layout->camera->fov_degrees, 40);
  EXPECT_EQ(*layout->compare->mode, CompareMode::kSwipe);
  EXPECT_EQ(*layout->compare->left.version, 2);
  EXPECT_FALSE(layout->compare->right.version.has_value());
  EXPECT_EQ(*layout->kiosk->idle_reset_seconds, 90);
  EXPECT_EQ((*layout->panels)[2].kind, PanelKind::kImage);
  EXPECT_EQ((*layout->buttons)[1].action, ButtonAction::kLink);
  EXPECT_EQ(Layout::fromJson(json::parse(layout->toJsonText()))->toJson(), kFull);
}

TEST(Layout, anEmptyDocumentIsVersionOneWithNothingElse) {
  auto layout = Layout::fromJson(json::object());
  ASSERT_TRUE(layout.isOk()) << layout.status().toString();
  EXPECT_EQ(layout->toJson(), json({{"version", 1}}));
}

TEST(Layout, directionsAndOrientationsAreNormalised) {
  auto layout = Layout::fromJson({{"light", {{"direction", {0, 3, 4}}}},
                                  {"camera", {{"target", {0, 0, 0}}, {"distance", 1}, {"orientation", {0, 0, 0, 1}}}}});
  ASSERT_TRUE(layout.isOk()) << layout.status().toString();
  EXPECT_EQ(layout->light->direction, (std::array<double, 3>{0, 0.6, 0.8}));
  EXPECT_FALSE(layout->light->exposure.has_value());
  EXPECT_EQ(layout->toJson()["camera"], json({{"target", {0, 0, 0}}, {"distance", 1}, {"orientation", {0, 0, 0, 1}}}));
}

// The members the server accepted before the schema moved here answer as they always did.
TEST(Layout, panelsSyncAndButtonsRejectionsNameTheJsonPath) {
  const json viewer = {{"id", "a"}, {"kind", "viewer"}};
  EXPECT_EQ(messageOf(json::array()), "layout: must be an object");
  EXPECT_EQ(messageOf({{"theme", "dark"}}), "layout.theme: unknown field");
  EXPECT_EQ(messageOf({{"version", 2}}), "layout.version: must be 1");
  EXPECT_EQ(messageOf({{"version", "1"}}), "layout.version: must be 1");
  EXPECT_EQ(messageOf({{"title", std::string(201, 'a')}}), "layout.title: must be a string of at most 200 bytes");
  EXPECT_EQ(messageOf({{"panels", json::array({viewer, viewer, 3})}}), "layout.panels[1].id: is not unique");
  EXPECT_EQ(messageOf({{"panels", json::array({3})}}), "layout.panels[0]: must be an object");
  EXPECT_EQ(messageOf({{"panels", json(65, viewer)}}), "layout.panels: must be an array of at most 64 panels");
  EXPECT_EQ(messageOf({{"panels", {{{"id", "a"}, {"kind", "viewer"}, {"z", 1}}}}}),
            "layout.panels[0].z: unknown field");
  EXPECT_EQ(messageOf({{"panels", {{{"id", "a/b"}, {"kind", "viewer"}}}}}),
            "layout.panels[0].id: must be a name of letters, digits, '.', '-', '_'");
  EXPECT_EQ(messageOf({{"panels", {viewer, {{"id", "b"}, {"kind", "video"}}}}}),
            "layout.panels[1].kind: must be one of hotspots, image, models, text, viewer");
  EXPECT_EQ(messageOf({{"panels", {{{"id", "a"}, {"kind", "viewer"}, {"w", 1.5}}}}}),
            "layout.panels[0].w: must be a number in [0, 1]");
  EXPECT_EQ(messageOf({{"panels", {{{"id", "a"}, {"kind", "viewer"}, {"model", 0}}}}}),
            "layout.panels[0].model: must be a model id");
  EXPECT_EQ(messageOf({{"panels", {{{"id", "a"}, {"kind", "text"}, {"text", 5}}}}}),
            "layout.panels[0].text: must be a string of at most 20000 bytes");
  EXPECT_EQ(messageOf({{"panels", {{{"id", "a"}, {"kind", "image"}, {"src", "data:x"}}}}}),
            "layout.panels[0].src: must be an http or https URL");
  EXPECT_EQ(messageOf({{"sync", "a"}}), "layout.sync: must be an array of panel id groups");
  EXPECT_EQ(messageOf({{"panels", {viewer}}, {"sync", {"a"}}}), "layout.sync[0]: must be an array of panel ids");
  EXPECT_EQ(messageOf({{"panels", {viewer}}, {"sync", json::array({json::array({"a", "b"})})}}),
            "layout.sync[0]: names a panel that does not exist");
  EXPECT_EQ(messageOf({{"buttons", {{{"label", ""}, {"action", "resetView"}}}}}),
            "layout.buttons[0].label: must be a string of 1 to 200 bytes");
  EXPECT_EQ(messageOf({{"buttons", {{{"label", "x"}, {"action", "fly"}}}}}),
            "layout.buttons[0].action: must be one of link, resetView, toggleAttribute, toggleHotspots, toggleLight");
  EXPECT_EQ(messageOf({{"buttons", {{{"label", "Go"}, {"action", "link"}, {"target", "file:///etc/passwd"}}}}}),
            "layout.buttons[0].target: must be an http or https URL");
  EXPECT_EQ(messageOf({{"buttons", {{{"label", "x"}, {"action", "toggleAttribute"}, {"target", 3}}}}}),
            "layout.buttons[0].target: must be a string");
  EXPECT_EQ(messageOf({{"buttons", {{{"label", "x"}, {"action", "resetView"}, {"panel", "nope"}}}}}),
            "layout.buttons[0].panel: names a panel that does not exist");
  EXPECT_EQ(messageOf({{"buttons", {{{"label", "x"}, {"action", "resetView"}, {"colour", 1}}}}}),
            "layout.buttons[0].colour: unknown field");
}

TEST(Layout, viewerSettingsRejectionsNameTheJsonPath) {
  const json camera = {{"target", {0, 0, 0}}, {"distance", 1}, {"orientation", {0, 0, 0, 1}}};
  EXPECT_EQ(messageOf({{"credit", std::string(2001, 'c')}}), "layout.credit: must be a string of at most 2000 bytes");
  EXPECT_EQ(messageOf({{"background", "red"}}), "layout.background: must be a colour \"#rrggbb\"");
  EXPECT_EQ(messageOf({{"controls", {{"stats", 1}}}}), "layout.controls.stats: must be a boolean");
  EXPECT_EQ(messageOf({{"controls", {{"chrome", true}}}}), "layout.controls.chrome: unknown field");
  EXPECT_EQ(messageOf({{"controls", true}}), "layout.controls: must be an object");
  EXPECT_EQ(messageOf({{"camera", {{"distance", 1}, {"orientation", {0, 0, 0, 1}}}}}),
            "layout.camera.target: is required");
  EXPECT_EQ(messageOf({{"camera", {{"target", {0, 0}}, {"distance", 1}, {"orientation", {0, 0, 0, 1}}}}}),
            "layout.camera.target: must be an array of 3 numbers");
  EXPECT_EQ(messageOf({{"camera", {{"target", {0, 0, 0}}, {"distance", 0}, {"orientation", {0, 0, 0, 1}}}}}),
            "layout.camera.distance: must be a positive number");
  EXPECT_EQ(messageOf({{"camera", {{"target", {0, 0, 0}}, {"distance", 1}, {"orientation", {0, 0, 0, 2}}}}}),
            "layout.camera.orientation: must be a unit quaternion");
  json wide = camera;
  wide["fov"] = 180;
  EXPECT_EQ(messageOf({{"camera", wide}}), "layout.camera.fov: must be a number in [1, 179]");
  EXPECT_EQ(messageOf({{"light", {{"direction", {0, 0, 0}}}}}), "layout.light.direction: must not be zero");
  EXPECT_EQ(messageOf({{"light", {{"direction", {0, 0, 1}}, {"exposure", 0}}}}),
            "layout.light.exposure: must be a number in [0.05, 20]");
  EXPECT_EQ(messageOf({{"compare", {{"left", {{"model", 1}}}}}}), "layout.compare.right: is required");
  EXPECT_EQ(messageOf({{"compare", {{"left", {{"model", "1"}}}, {"right", {{"model", 2}}}}}}),
            "layout.compare.left.model: must be a model id");
  EXPECT_EQ(messageOf({{"compare", {{"left", {{"model", 1}}}, {"right", {{"model", 2}, {"version", 0}}}}}}),
            "layout.compare.right.version: must be a version number");
  EXPECT_EQ(messageOf({{"compare", {{"left", {{"model", 1}}}, {"right", {{"model", 2}}}, {"mode", "overlay"}}}}),
            "layout.compare.mode: must be one of sideBySide, swipe");
  EXPECT_EQ(messageOf({{"compare", {{"left", {{"model", 1}}}, {"right", {{"model", 2}}}, {"link", {{"zoom", true}}}}}}),
            "layout.compare.link.zoom: unknown field");
  EXPECT_EQ(messageOf({{"kiosk", {{"idleResetSeconds", 60}}}}), "layout.kiosk.enabled: must be a boolean");
  EXPECT_EQ(messageOf({{"kiosk", {{"enabled", true}, {"idleResetSeconds", 4}}}}),
            "layout.kiosk.idleResetSeconds: must be an integer in [5, 86400]");
  EXPECT_EQ(messageOf({{"kiosk", {{"enabled", true}, {"idleResetSeconds", 18446744073709551615u}}}}),
            "layout.kiosk.idleResetSeconds: must be an integer in [5, 86400]");
}

}  // namespace
}  // namespace patina::protocol
