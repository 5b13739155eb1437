#include "patina/protocol/scene.h"

#include <gtest/gtest.h>

#include <limits>
#include <nlohmann/json.hpp>
#include <string>

namespace patina::protocol {
namespace {

using nlohmann::json;

// The message of a document that must be rejected (fails the test if it parses).
std::string rejection(std::string_view text) {
  StatusOr<Scene> scene = parseScene(text);
  EXPECT_FALSE(scene.isOk()) << text;
  return scene.isOk() ? std::string("<parsed>") : scene.status().message();
}

Scene parsed(std::string_view text) {
  StatusOr<Scene> scene = parseScene(text);
  EXPECT_TRUE(scene.isOk()) << scene.status().toString();
  return scene.isOk() ? *scene : Scene{};
}

std::string withEffect(std::string_view effect) {
  return std::string(R"({"version":1,"kind":"object","effects":{)") + std::string(effect) + "}}";
}

TEST(Scene, parsesTheDesignDocumentExample) {
  Scene s = parsed(R"({ "version": 1, "kind": "site", "units": "mm",
    "effects": {
      "color":            { "masks": ["angle","depth","border","stencil","focus"] },
      "ambientOcclusion": { "rays": 128, "maxDistance": null, "obscurance": false, "bounces": 0 },
      "shOcclusion":      { "order": 1, "rays": 256, "bounces": 2 },
      "sun":              { "latitude": 37.9715, "longitude": 23.7267, "date": "2004-08-01",
                            "timeZone": "+03:00", "steps": 92, "northAzimuthDeg": 0 },
      "sky":              { "probes": "upload", "or": { "model": "analytic", "turbidity": 3 } } } })");
  EXPECT_EQ(s.kind, SceneKind::kSite);
  ASSERT_TRUE(s.color);
  EXPECT_EQ(s.color->masks.size(), 5u);
  ASSERT_TRUE(s.ambient_occlusion);
  EXPECT_EQ(s.ambient_occlusion->rays, 128);
  EXPECT_FALSE(s.ambient_occlusion->max_distance);
  ASSERT_TRUE(s.sh_occlusion);
  EXPECT_EQ(s.sh_occlusion->bounces, 2);
  ASSERT_TRUE(s.sun);
  EXPECT_DOUBLE_EQ(s.sun->latitude, 37.9715);
  EXPECT_DOUBLE_EQ(s.sun->longitude, 23.7267);
  EXPECT_EQ(s.sun->date, "2004-08-01");
  EXPECT_EQ(s.sun->time_zone, "+03:00");
  ASSERT_TRUE(s.sky);
  EXPECT_EQ(s.sky->probes, "upload");
  EXPECT_DOUBLE_EQ(s.sky->turbidity, 3);
}

TEST(Scene, objectPresetIsColorPlusAmbientOcclusion) {
  Scene s = parsed(R"({"version":1,"kind":"object"})");
  EXPECT_TRUE(s.color);
  EXPECT_TRUE(s.ambient_occlusion);
  EXPECT_FALSE(s.sh_occlusion);
  EXPECT_FALSE(s.sun);
  EXPECT_FALSE(s.sky);
  EXPECT_EQ(s, scenePreset(SceneKind::kObject));
}

TEST(Scene, sitePresetIsSunSkyAndShOcclusion) {
  Scene s = parsed(R"({"version":1,"kind":"site"})");
  EXPECT_FALSE(s.color);
  EXPECT_FALSE(s.ambient_occlusion);
  EXPECT_TRUE(s.sh_occlusion);
  EXPECT_TRUE(s.sun);
  EXPECT_TRUE(s.sky);
}

TEST(Scene, printPresetIsAmbientOcclusionOnly) {
  Scene s = parsed(R"({"version":1,"kind":"print"})");
  EXPECT_FALSE(s.color);
  EXPECT_TRUE(s.ambient_occlusion);
  EXPECT_FALSE(s.sh_occlusion);
  EXPECT_FALSE(s.sun);
  EXPECT_FALSE(s.sky);
}

TEST(Scene, missingKindAndVersionMeanObjectVersionOne) { EXPECT_EQ(parsed("{}"), scenePreset(SceneKind::kObject)); }

TEST(Scene, presentEffectsAreTheCompleteList) {
  Scene s = parsed(R"({"version":1,"kind":"object","effects":{"ambientOcclusion":{}}})");
  EXPECT_FALSE(s.color);  // not filled from the preset
  ASSERT_TRUE(s.ambient_occlusion);
  EXPECT_EQ(*s.ambient_occlusion, AmbientOcclusionEffect{});
  Scene none = parsed(R"({"version":1,"kind":"site","effects":{}})");
  EXPECT_FALSE(none.sun || none.sky || none.sh_occlusion || none.color || none.ambient_occlusion);
}

TEST(Scene, omittedKnobsTakeTheirDefaults) {
  Scene s = parsed(withEffect(R"("sun":{"latitude":45.5})"));
  ASSERT_TRUE(s.sun);
  EXPECT_DOUBLE_EQ(s.sun->latitude, 45.5);
  EXPECT_EQ(s.sun->date, "2000-03-20");
  EXPECT_EQ(s.sun->time_zone, "+00:00");
  EXPECT_EQ(s.sun->steps, 92);
}

TEST(Scene, masksAreCanonicalisedToEnumOrder) {
  Scene s = parsed(withEffect(R"("color":{"masks":["focus","angle"]})"));
  ASSERT_TRUE(s.color);
  EXPECT_EQ(s.color->masks, (std::vector<ColorMask>{ColorMask::kAngle, ColorMask::kFocus}));
  Scene none = parsed(withEffect(R"("color":{"masks":[]})"));
  EXPECT_TRUE(none.color->masks.empty());
}

// Issue 17: the colour blend's accuracy knobs, absent from the canonical JSON at their defaults.
TEST(Scene, colorAccuracyKnobsParseAndStayOutOfTheCanonicalJsonAtTheirDefaults) {
  const Scene defaults = parsed(withEffect(R"("color":{})"));
  EXPECT_EQ(defaults.color->blend, "robust");
  EXPECT_TRUE(defaults.color->harmonize);
  EXPECT_EQ(defaults.color->depth_normalization, "set");
  EXPECT_EQ(defaults.color->outlier_delta_e, 10.0);
  EXPECT_EQ(defaults.color->flag_delta_e, 10.0);
  EXPECT_EQ(sceneToJson(defaults)["effects"]["color"].dump(), R"({"masks":["angle","depth","border"]})");
  const Scene s = parsed(withEffect(
      R"("color":{"blend":"mean","outlierDeltaE":20,"harmonize":false,"depthNormalization":"capped","flagDeltaE":15})"));
  EXPECT_EQ(s.color->blend, "mean");
  EXPECT_FALSE(s.color->harmonize);
  EXPECT_EQ(s.color->depth_normalization, "capped");
  EXPECT_EQ(s.color->outlier_delta_e, 20.0);
  EXPECT_EQ(s.color->flag_delta_e, 15.0);
  EXPECT_EQ(
      sceneToJson(s)["effects"]["color"].dump(),
      R"({"blend":"mean","depthNormalization":"capped","flagDeltaE":15.0,"harmonize":false,"masks":["angle","depth","border"],"outlierDeltaE":20.0})");
  EXPECT_EQ(*sceneFromJson(sceneToJson(s)), s);
  EXPECT_EQ(rejection(withEffect(R"("color":{"blend":"median"})")),
            R"(scene.effects.color.blend: must be one of "robust", "mean", got "median")");
  EXPECT_EQ(rejection(withEffect(R"("color":{"depthNormalization":"nearest"})")),
            R"(scene.effects.color.depthNormalization: must be one of "capped", "photo", "set", got "nearest")");
  EXPECT_EQ(rejection(withEffect(R"("color":{"outlierDeltaE":0.5})")),
            "scene.effects.color.outlierDeltaE: must be a number in [1, 100], got 0.5");
  EXPECT_EQ(rejection(withEffect(R"("color":{"harmonize":"yes"})")),
            R"(scene.effects.color.harmonize: must be a boolean, got "yes")");
}

TEST(Scene, canonicalJsonRoundTrips) {
  for (
      const char* text :
      {R"({"kind":"object"})", R"({"kind":"site"})", R"({"kind":"print","units":"m"})",
       R"({"effects":{"ambientOcclusion":{"rays":7,"maxDistance":2.5,"obscurance":true,"bounces":3}}})",
       R"({"effects":{"sun":{"latitude":-33.5,"longitude":151.2,"date":"2024-02-29","timeZone":"-09:30","steps":1024,"northAzimuthDeg":359.5}}})",
       R"({"effects":{"sky":{"or":{"turbidity":10}},"color":{"masks":["stencil"]}}})",
       R"({"effects":{"sun":{"startTime":"06:30","endTime":"24:00","steps":8}}})"}) {
    Scene s = parsed(text);
    json canonical = sceneToJson(s);
    StatusOr<Scene> again = sceneFromJson(canonical);
    ASSERT_TRUE(again.isOk()) << again.status().toString();
    EXPECT_EQ(*again, s) << text;
    EXPECT_EQ(sceneToJson(*again).dump(), canonical.dump());
  }
}

TEST(Scene, canonicalJsonWritesEveryDefault) {
  EXPECT_EQ(
      sceneToJson(scenePreset(SceneKind::kPrint)).dump(),
      R"({"effects":{"ambientOcclusion":{"bounces":0,"maxDistance":null,"obscurance":false,"rays":128}},"kind":"print","units":"mm","version":1})");
  EXPECT_EQ(
      sceneToJson(scenePreset(SceneKind::kSite)).dump(),
      R"({"effects":{"shOcclusion":{"bounces":0,"order":2,"rays":128},"sky":{"or":{"model":"analytic","turbidity":3.0},"probes":null},"sun":{"date":"2000-03-20","latitude":0.0,"longitude":0.0,"northAzimuthDeg":0.0,"steps":92,"timeZone":"+00:00"}},"kind":"site","units":"mm","version":1})");
}

TEST(Scene, shRaysDefaultFollowsTheOrder) {
  EXPECT_EQ(parsed(R"({"effects":{"shOcclusion":{}}})").sh_occlusion->rays, 64);
  EXPECT_EQ(parsed(R"({"effects":{"shOcclusion":{"order":2}}})").sh_occlusion->rays, 128);
  EXPECT_EQ(parsed(R"({"effects":{"shOcclusion":{"order":2,"rays":32}}})").sh_occlusion->rays, 32);
  EXPECT_EQ(parsed(R"({"kind":"site"})").sh_occlusion->order, 2);
}

// --- rejections, each with its exact message -------------------------------------------------

TEST(Scene, rejectsInvalidJson) {
  EXPECT_EQ(rejection(R"({"kind": )"), "scene: not valid JSON (byte 10)");
  EXPECT_EQ(rejection(""), "scene: not valid JSON (byte 1)");
}

// Found by scene_fuzzer: nlohmann throws out_of_range (not parse_error) for 1e400-size literals.
TEST(Scene, rejectsOverflowingNumberLiteralFuzzRegression) {
  EXPECT_EQ(rejection("44000530e36976976923557"), "scene: not valid JSON (a number is out of range)");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"latitude":1e400})")), "scene: not valid JSON (a number is out of range)");
}

TEST(Scene, rejectsANonObjectDocument) { EXPECT_EQ(rejection("[1,2]"), "scene: must be an object, got [1,2]"); }

TEST(Scene, rejectsAnOversizedDocument) {
  std::string big = R"({"units":")" + std::string(kMaxSceneBytes, 'x') + R"("})";
  StatusOr<Scene> s = parseScene(big);
  ASSERT_FALSE(s.isOk());
  EXPECT_EQ(s.status().code(), StatusCode::kResourceExhausted);
  EXPECT_EQ(s.status().message(), "scene: document is 65548 bytes, the limit is 65536");
}

TEST(Scene, rejectsAnotherVersionAsUnsupported) {
  StatusOr<Scene> s = parseScene(R"({"version":2})");
  ASSERT_FALSE(s.isOk());
  EXPECT_EQ(s.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(s.status().message(), "scene.version: version 2 is not supported (this build reads version 1)");
  EXPECT_EQ(rejection(R"({"version":"1"})"), R"(scene.version: must be an integer, got "1")");
}

TEST(Scene, rejectsUnknownTopLevelField) {
  EXPECT_EQ(rejection(R"({"version":1,"colour":true})"),
            "scene.colour: unknown field (expected one of version, kind, units, effects, up)");
}

TEST(Scene, rejectsUnknownKindAndUnits) {
  EXPECT_EQ(rejection(R"({"kind":"statue"})"), R"(scene.kind: must be one of "object", "site", "print", got "statue")");
  EXPECT_EQ(rejection(R"({"units":"furlong"})"),
            R"(scene.units: must be one of "mm", "cm", "m", "km", "in", "ft", got "furlong")");
}

TEST(Scene, rejectsUnknownEffect) {
  EXPECT_EQ(rejection(withEffect(R"("caustics":{})")),
            "scene.effects.caustics: unknown effect (expected one of color, ambientOcclusion, "
            "shOcclusion, sun, sky, deviation)");
}

TEST(Scene, rejectsUnknownFieldInsideAnEffect) {
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"ray":64})")),
            "scene.effects.ambientOcclusion.ray: unknown field (expected one of rays, "
            "maxDistance, obscurance, bounces)");
  EXPECT_EQ(rejection(withEffect(R"("sky":{"or":{"model":"analytic","haze":1}})")),
            "scene.effects.sky.or.haze: unknown field (expected one of model, turbidity)");
}

TEST(Scene, quotesOddKeysInPaths) {
  EXPECT_EQ(rejection(R"({"a b":1})"),
            R"(scene["a b"]: unknown field (expected one of version, kind, units, effects, up))");
}

TEST(Scene, rejectsWrongTypes) {
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"rays":"many"})")),
            R"(scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got "many")");
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"rays":12.5})")),
            "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got 12.5");
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"obscurance":1})")),
            "scene.effects.ambientOcclusion.obscurance: must be a boolean, got 1");
  EXPECT_EQ(rejection(withEffect(R"("color":true)")), "scene.effects.color: must be an object, got true");
  EXPECT_EQ(rejection(R"({"effects":[]})"), "scene.effects: must be an object, got []");
  EXPECT_EQ(rejection(withEffect(R"("color":{"masks":"angle"})")),
            R"(scene.effects.color.masks: must be an array of mask names, got "angle")");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"latitude":"north"})")),
            R"(scene.effects.sun.latitude: must be a number in [-90, 90], got "north")");
}

TEST(Scene, rejectsOutOfRangeKnobs) {
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"rays":0})")),
            "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got 0");
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"rays":18446744073709551615})")),
            "scene.effects.ambientOcclusion.rays: must be an integer in [1, 4096], got "
            "18446744073709551615");
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"bounces":-1})")),
            "scene.effects.ambientOcclusion.bounces: must be an integer in [0, 3], got -1");
  EXPECT_EQ(rejection(withEffect(R"("ambientOcclusion":{"maxDistance":0})")),
            "scene.effects.ambientOcclusion.maxDistance: must be null or a number > 0, got 0");
  EXPECT_EQ(rejection(withEffect(R"("shOcclusion":{"order":3})")),
            "scene.effects.shOcclusion.order: must be an integer in [1, 2], got 3");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"steps":10000})")),
            "scene.effects.sun.steps: must be an integer in [1, 1024], got 10000");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"latitude":95})")),
            "scene.effects.sun.latitude: must be a number in [-90, 90], got 95");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"longitude":-180.5})")),
            "scene.effects.sun.longitude: must be a number in [-180, 180], got -180.5");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"northAzimuthDeg":360})")),
            "scene.effects.sun.northAzimuthDeg: must be a number in [0, 360), got 360");
  EXPECT_EQ(rejection(withEffect(R"("sky":{"or":{"turbidity":0.5}})")),
            "scene.effects.sky.or.turbidity: must be a number in [1, 10], got 0.5");
}

TEST(Scene, sunStartAndEndTimeAreOptionalAndGoTogether) {
  Scene none = parsed(withEffect(R"("sun":{})"));
  EXPECT_FALSE(none.sun->start_time || none.sun->end_time);
  // Absent stays absent in the canonical JSON (scenes written before the fields keep their form).
  EXPECT_FALSE(sceneToJson(none)["effects"]["sun"].contains("startTime"));
  Scene nulls = parsed(withEffect(R"("sun":{"startTime":null,"endTime":null})"));
  EXPECT_EQ(nulls, none);
  Scene s = parsed(withEffect(R"("sun":{"startTime":"00:00","endTime":"12:15"})"));
  EXPECT_EQ(s.sun->start_time, "00:00");
  EXPECT_EQ(s.sun->end_time, "12:15");
  EXPECT_EQ(sceneToJson(s)["effects"]["sun"]["endTime"], "12:15");
  for (const char* bad : {"24:01", "25:00", "6:30", "06:60", "06-30", "0630", "06:30:00"}) {
    EXPECT_EQ(
        rejection(withEffect(std::string(R"("sun":{"startTime":")") + bad + R"(","endTime":"23:00"})")),
        std::string(R"(scene.effects.sun.startTime: must be a local time "HH:MM" in [00:00, 24:00] or null, got ")") +
            bad + "\"");
  }
  EXPECT_EQ(rejection(withEffect(R"("sun":{"startTime":"06:00","endTime":630})")),
            R"(scene.effects.sun.endTime: must be a local time "HH:MM" in [00:00, 24:00] or null, got 630)");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"startTime":"06:00"})")),
            "scene.effects.sun.endTime: missing (startTime and endTime go together; neither = sunrise to sunset)");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"endTime":"18:00"})")),
            "scene.effects.sun.startTime: missing (startTime and endTime go together; neither = sunrise to sunset)");
  EXPECT_EQ(rejection(withEffect(R"("sun":{"startTime":"18:00","endTime":"18:00"})")),
            R"(scene.effects.sun.endTime: must be after startTime "18:00", got "18:00")");
  EXPECT_EQ(parseLocalTimeMinutes("06:30"), 390);
  EXPECT_EQ(parseLocalTimeMinutes("24:00"), 1440);
}

TEST(Scene, rejectsBadDates) {
  for (const char* date : {"2004-02-30", "2003-02-29", "1900-02-29", "2004-13-01", "2004-8-1", "01/08/2004",
                           "0000-01-01", "2004-08-01T00:00"}) {
    EXPECT_EQ(rejection(withEffect(std::string(R"("sun":{"date":")") + date + "\"}")),
              std::string(R"(scene.effects.sun.date: must be a calendar date "YYYY-MM-DD", got ")") + date + "\"");
  }
  EXPECT_EQ(rejection(withEffect(R"("sun":{"date":20040801})")),
            R"(scene.effects.sun.date: must be a calendar date "YYYY-MM-DD", got 20040801)");
  EXPECT_TRUE(parseScene(withEffect(R"("sun":{"date":"2000-02-29"})")).isOk());
}

TEST(Scene, rejectsBadTimeZones) {
  for (const char* zone : {"+25:00", "+14:30", "-12:01", "+03:60", "03:00", "+3:00", "UTC", "Z"}) {
    EXPECT_EQ(rejection(withEffect(std::string(R"("sun":{"timeZone":")") + zone + "\"}")),
              std::string(R"(scene.effects.sun.timeZone: must be a UTC offset "+HH:MM" in )"
                          R"([-12:00, +14:00], got ")") +
                  zone + "\"");
  }
}

TEST(Scene, rejectsUnknownAndDuplicateMasks) {
  EXPECT_EQ(rejection(withEffect(R"("color":{"masks":["angle","blur"]})")),
            R"(scene.effects.color.masks[1]: must be one of "angle", "depth", "border", )"
            R"("stencil", "focus", got "blur")");
  EXPECT_EQ(rejection(withEffect(R"("color":{"masks":["depth","depth"]})")),
            R"(scene.effects.color.masks[1]: duplicate mask "depth")");
}

TEST(Scene, rejectsUnknownSkyModelAndProbes) {
  EXPECT_EQ(rejection(withEffect(R"("sky":{"or":{"model":"hosek"}})")),
            R"(scene.effects.sky.or.model: must be one of "analytic", got "hosek")");
  EXPECT_EQ(rejection(withEffect(R"("sky":{"probes":"download"})")),
            R"(scene.effects.sky.probes: must be one of "upload", got "download")");
}

// Issue 18 item 6: the scale of uploaded probes' pixel values, absent = 1 and absent in the
// canonical JSON (scenes written before it keep their bytes).
TEST(Scene, skyProbeScaleIsOptionalPositiveAndRoundTrips) {
  Scene none = parsed(withEffect(R"("sky":{"probes":"upload"})"));
  ASSERT_TRUE(none.sky);
  EXPECT_FALSE(none.sky->probe_scale.has_value());
  EXPECT_FALSE(sceneToJson(none)["effects"]["sky"].contains("probeScale"));
  Scene s = parsed(withEffect(R"("sky":{"probes":"upload","probeScale":0.001})"));
  ASSERT_TRUE(s.sky && s.sky->probe_scale);
  EXPECT_DOUBLE_EQ(*s.sky->probe_scale, 0.001);
  EXPECT_EQ(sceneToJson(s)["effects"]["sky"]["probeScale"], 0.001);
  EXPECT_EQ(parsed(sceneToJson(s).dump()), s);
  for (const char* bad : {"0", "-1", "10000000.0", "\"1\"", "null"}) {
    EXPECT_EQ(rejection(withEffect(std::string(R"("sky":{"probeScale":)") + bad + "}")),
              std::string("scene.effects.sky.probeScale: must be a number in (0, 1000000] (kcd/m^2 per probe unit), "
                          "got ") +
                  bad)
        << bad;
  }
  EXPECT_EQ(rejection(withEffect(R"("sky":{"scale":1})")),
            "scene.effects.sky.scale: unknown field (expected one of probes, probeScale, or)");
}

TEST(Scene, truncatesLongValuesInMessages) {
  std::string long_kind(200, 'k');
  EXPECT_EQ(rejection(R"({"kind":")" + long_kind + "\"}"),
            R"(scene.kind: must be one of "object", "site", "print", got ")" + std::string(59, 'k') + "...");
}

// --- effects.color.images: staff adjustments from the colour quality report (issue 6 item 4) ---

TEST(Scene, colorImagesParseWeightExclusionAndCorrection) {
  Scene s = parsed(withEffect(
      R"("color":{"images":{"shot_1.png":{"weight":0.5,"correction":[1.1,0,0,0.01, 0,0.9,0,0, 0,0,1,0, 0,0,0,1]},)"
      R"("IMG-2.jpg":{"excluded":true},"c.tif":{"weight":0.25}}})"));
  ASSERT_TRUE(s.color);
  ASSERT_EQ(s.color->images.size(), 3u);
  const ColorImageAdjustment& shot = s.color->images.at("shot_1.png");
  EXPECT_EQ(shot.weight, 0.5);
  EXPECT_FALSE(shot.excluded);
  ASSERT_TRUE(shot.correction);
  EXPECT_EQ((*shot.correction)[0], 1.1);
  EXPECT_EQ((*shot.correction)[3], 0.01);
  EXPECT_EQ((*shot.correction)[15], 1.0);
  EXPECT_TRUE(s.color->images.at("IMG-2.jpg").excluded);
  EXPECT_EQ(s.color->images.at("IMG-2.jpg").weight, 1.0);
  EXPECT_EQ(s.color->images.at("c.tif").weight, 0.25);
  // masks keep their default beside images
  EXPECT_EQ(s.color->masks, ColorEffect{}.masks);
}

TEST(Scene, colorImagesCanonicalFormOmitsDefaults) {
  Scene s = parsed(withEffect(
      R"("color":{"masks":["angle"],"images":{"b.png":{"weight":1,"excluded":true,"correction":null},)"
      R"("a.png":{"weight":0.5,"excluded":false},"same.png":{"weight":1,"excluded":false,"correction":null},"empty.png":{}}})"));
  EXPECT_EQ(s.color->images.size(), 2u) << "all-default entries are dropped";
  EXPECT_EQ(sceneToJson(s)["effects"]["color"].dump(),
            R"({"images":{"a.png":{"weight":0.5},"b.png":{"excluded":true}},"masks":["angle"]})");
  // without adjustments the colour effect's canonical JSON is what it always was (bake cache keys)
  Scene plain = parsed(withEffect(R"("color":{"images":{"a.png":{}}})"));
  EXPECT_EQ(sceneToJson(plain)["effects"]["color"].dump(), R"({"masks":["angle","depth","border"]})");
  EXPECT_EQ(plain, parsed(withEffect(R"("color":{})")));
}

TEST(Scene, colorImagesRoundTripThroughCanonicalJson) {
  Scene s = parsed(
      withEffect(R"("color":{"images":{"x.png":{"weight":0.25,"excluded":true,)"
                 R"("correction":[0.8123456789012345,0.1,-0.2,0.003, 0.01,1.2,0,-0.004, 0,0,0.95,0, 0,0,0,1]}}})"));
  json canonical = sceneToJson(s);
  StatusOr<Scene> again = sceneFromJson(canonical);
  ASSERT_TRUE(again.isOk()) << again.status().toString();
  EXPECT_EQ(*again, s);
  EXPECT_EQ(sceneToJson(*again).dump(), canonical.dump());
  EXPECT_EQ((*again->color->images.at("x.png").correction)[0], 0.8123456789012345);
}

TEST(Scene, colorImagesRejectBadNamesAndValues) {
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":[]})")),
            "scene.effects.color.images: must be an object of photo adjustments by photo name, got []");
  EXPECT_EQ(
      rejection(withEffect(R"("color":{"images":{"../x.png":{}}})")),
      R"(scene.effects.color.images["../x.png"]: not a photo name (1 to 100 letters, digits, '.', '-', '_', not starting with '.'))");
  EXPECT_EQ(
      rejection(withEffect(R"("color":{"images":{"a b.png":{}}})")),
      R"(scene.effects.color.images["a b.png"]: not a photo name (1 to 100 letters, digits, '.', '-', '_', not starting with '.'))");
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":{"a.png":true}})")),
            R"(scene.effects.color.images["a.png"]: must be an object, got true)");
  EXPECT_EQ(
      rejection(withEffect(R"("color":{"images":{"a.png":{"weigth":0.5}}})")),
      R"(scene.effects.color.images["a.png"].weigth: unknown field (expected one of weight, excluded, correction))");
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":{"a.png":{"weight":0.3}}})")),
            R"(scene.effects.color.images["a.png"].weight: must be one of 1, 0.5, 0.25, got 0.3)");
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":{"a.png":{"weight":0}}})")),
            R"(scene.effects.color.images["a.png"].weight: must be one of 1, 0.5, 0.25, got 0)");
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":{"a.png":{"weight":"half"}}})")),
            R"(scene.effects.color.images["a.png"].weight: must be one of 1, 0.5, 0.25, got "half")");
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":{"a.png":{"excluded":1}}})")),
            R"(scene.effects.color.images["a.png"].excluded: must be a boolean, got 1)");
}

TEST(Scene, colorImagesRejectBadCorrections) {
  const std::string prefix = R"(scene.effects.color.images["a.png"].correction)";
  auto with = [](const std::string& correction) {
    return withEffect(R"("color":{"images":{"a.png":{"correction":)" + correction + "}}}");
  };
  EXPECT_EQ(rejection(with("[1,0,0,0]")),
            prefix + ": must be null or an array of 16 numbers (a row-major 4x4 affine matrix in XYZ), got [1,0,0,0]");
  EXPECT_EQ(
      rejection(with(R"("proposed")")),
      prefix + R"(: must be null or an array of 16 numbers (a row-major 4x4 affine matrix in XYZ), got "proposed")");
  EXPECT_EQ(rejection(with("[1,0,0,0, 0,1,0,0, 0,0,1,1e9, 0,0,0,1]")),
            prefix + "[11]: must be a number in [-1000, 1000], got 1000000000.0");
  EXPECT_EQ(rejection(with("[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,\"0\",1]")),
            prefix + "[14]: must be a number in [-1000, 1000], got \"0\"");
  EXPECT_EQ(rejection(with("[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0.5,1]")),
            prefix + ": the last row must be 0, 0, 0, 1 (an affine matrix), got [0.0,0.0,0.5,1.0]");
  // a matrix built in code with NaN never reaches the bake either
  json doc = json::parse(with("[1,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]"));
  doc["effects"]["color"]["images"]["a.png"]["correction"][5] = std::numeric_limits<double>::quiet_NaN();
  StatusOr<Scene> nan = sceneFromJson(doc);
  ASSERT_FALSE(nan.isOk());
  EXPECT_EQ(nan.status().message(), prefix + "[5]: must be a number in [-1000, 1000], got null");
}

TEST(Scene, colorImagesAreBounded) {
  std::string images;
  for (std::size_t i = 0; i <= kMaxColorImages; ++i) {
    images += (i ? "," : "") + ("\"p" + std::to_string(i) + ".png\":{\"excluded\":true}");
  }
  EXPECT_EQ(rejection(withEffect(R"("color":{"images":{)" + images + "}}")),
            "scene.effects.color.images: at most 1024 photos, got 1025");
  EXPECT_TRUE(isPhotoName("IMG_0001.JPG"));
  EXPECT_FALSE(isPhotoName(".hidden.png"));
  EXPECT_FALSE(isPhotoName(""));
  EXPECT_FALSE(isPhotoName(std::string(101, 'a')));
  EXPECT_TRUE(isPhotoName(std::string(100, 'a')));
}

TEST(Scene, calendarDateAndUtcOffsetHelpers) {
  EXPECT_EQ(parseCalendarDate("2004-08-01"), (CalendarDate{2004, 8, 1}));
  EXPECT_FALSE(parseCalendarDate("2004-08-32"));
  EXPECT_EQ(parseUtcOffsetMinutes("+03:00"), 180);
  EXPECT_EQ(parseUtcOffsetMinutes("-09:30"), -570);
  EXPECT_EQ(parseUtcOffsetMinutes("+14:00"), 840);
  EXPECT_EQ(parseUtcOffsetMinutes("-12:00"), -720);
  EXPECT_FALSE(parseUtcOffsetMinutes("+14:01"));
}

TEST(Scene, deviationParsesWithDefaultsAndRoundTrips) {
  Scene s = parsed(withEffect(R"("deviation":{"reference":{"model":7},"maxDistance":2.5})"));
  ASSERT_TRUE(s.deviation.has_value());
  EXPECT_EQ(s.deviation->reference_model, 7);
  EXPECT_FALSE(s.deviation->reference_version.has_value());
  EXPECT_EQ(s.deviation->max_distance, 2.5);
  EXPECT_EQ(s.deviation->align, DeviationAlign::kNone);
  EXPECT_FALSE(s.ambient_occlusion.has_value());
  EXPECT_EQ(sceneToJson(s)["effects"]["deviation"],
            json::parse(R"({"reference":{"model":7},"maxDistance":2.5,"align":"none"})"));
  Scene icp = parsed(withEffect(R"("deviation":{"reference":{"model":7,"version":3},"maxDistance":1,"align":"icp"})"));
  EXPECT_EQ(icp.deviation->reference_version, 3);
  EXPECT_EQ(icp.deviation->align, DeviationAlign::kIcp);
  StatusOr<Scene> again = sceneFromJson(sceneToJson(icp));
  ASSERT_TRUE(again.isOk()) << again.status().toString();
  EXPECT_EQ(*again, icp);
}

TEST(Scene, presetsHaveNoDeviation) {
  EXPECT_FALSE(parsed(R"({"kind":"object"})").deviation.has_value());
  EXPECT_FALSE(parsed(R"({"kind":"site"})").deviation.has_value());
  EXPECT_FALSE(sceneToJson(parsed(R"({"kind":"print"})"))["effects"].contains("deviation"));
}

TEST(Scene, deviationRejectionsNameTheJsonPath) {
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"maxDistance":1})")),
            R"(scene.effects.deviation.reference: missing (an object {"model": id, "version"?: v}))");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{},"maxDistance":1})")),
            "scene.effects.deviation.reference.model: missing (a model id)");
  EXPECT_EQ(
      rejection(withEffect(R"("deviation":{"reference":{"model":"7"},"maxDistance":1})")),
      R"(scene.effects.deviation.reference.model: must be a model id (an integer in [1, 9007199254740991]), got "7")");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":0},"maxDistance":1})")),
            "scene.effects.deviation.reference.model: must be a model id (an integer in [1, 9007199254740991]), got 0");
  EXPECT_EQ(
      rejection(withEffect(R"("deviation":{"reference":{"model":-3},"maxDistance":1})")),
      "scene.effects.deviation.reference.model: must be a model id (an integer in [1, 9007199254740991]), got -3");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1,"version":0},"maxDistance":1})")),
            "scene.effects.deviation.reference.version: must be an integer in [1, 1073741824], got 0");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1,"v":2},"maxDistance":1})")),
            "scene.effects.deviation.reference.v: unknown field (expected one of model, version)");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1}})")),
            "scene.effects.deviation.maxDistance: missing (a number > 0, in model units)");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1},"maxDistance":0})")),
            "scene.effects.deviation.maxDistance: must be a number in (0, 1e12] (model units), got 0");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1},"maxDistance":"1"})")),
            R"(scene.effects.deviation.maxDistance: must be a number in (0, 1e12] (model units), got "1")");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1},"maxDistance":1,"align":"rigid"})")),
            R"(scene.effects.deviation.align: must be one of "none", "icp", got "rigid")");
  EXPECT_EQ(rejection(withEffect(R"("deviation":{"reference":{"model":1},"maxDistance":1,"scale":2})")),
            "scene.effects.deviation.scale: unknown field (expected one of reference, maxDistance, align)");
}

// --- effects.color.source: photos or the scan's own colour (issue 16 item 2) ---
TEST(Scene, colorSourceIsPhotosOrScanAndAbsentStaysAbsent) {
  EXPECT_EQ(parsed(withEffect(R"("color":{})")).color->source, ColorSource::kAuto);
  EXPECT_EQ(parsed(withEffect(R"("color":{"source":null})")).color->source, ColorSource::kAuto);
  const Scene scan = parsed(withEffect(R"("color":{"source":"scan"})"));
  EXPECT_EQ(scan.color->source, ColorSource::kScan);
  EXPECT_EQ(sceneToJson(scan)["effects"]["color"]["source"], "scan");
  EXPECT_EQ(parsed(sceneToJson(scan).dump()).color->source, ColorSource::kScan);
  EXPECT_EQ(parsed(withEffect(R"("color":{"source":"photos"})")).color->source, ColorSource::kPhotos);
  EXPECT_FALSE(sceneToJson(parsed(withEffect(R"("color":{})")))["effects"]["color"].contains("source"));
  EXPECT_EQ(rejection(withEffect(R"("color":{"source":"texture"})")),
            R"(scene.effects.color.source: must be "photos" or "scan", got "texture")");
  EXPECT_EQ(rejection(withEffect(R"("color":{"source":1})")),
            R"(scene.effects.color.source: must be "photos" or "scan", got 1)");
}

}  // namespace
// Issue 15 item 7: the up axis
TEST(Scene, upTakesAnAxisNameOrAVectorAndRoundTrips) {
  EXPECT_FALSE(parsed("{}").up.has_value());
  EXPECT_EQ(parsed(R"({"up":"+y"})").up, (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(parsed(R"({"up":"-z"})").up, (std::array<double, 3>{0, 0, -1}));
  EXPECT_EQ(parsed(R"({"up":"+x"})").up, (std::array<double, 3>{1, 0, 0}));
  EXPECT_EQ(parsed(R"({"up":[0, 0.5, 2]})").up, (std::array<double, 3>{0, 0.5, 2}));
  Scene s = parsed(R"({"kind":"print","up":[0.25, 0, 1]})");
  auto again = sceneFromJson(sceneToJson(s));
  ASSERT_TRUE(again.isOk());
  EXPECT_EQ(*again, s);
  EXPECT_EQ(sceneToJson(s)["up"].dump(), "[0.25,0.0,1.0]");
  // absent stays absent in the canonical form (existing scenes hash as before)
  EXPECT_FALSE(sceneToJson(parsed("{}")).contains("up"));
}

TEST(Scene, upRejectionsNameTheField) {
  const std::string expected =
      R"(scene.up: must be one of "+x", "-x", "+y", "-y", "+z", "-z" or a non-zero vector [x, y, z], got )";
  EXPECT_EQ(rejection(R"({"up":"y"})"), expected + R"("y")");
  EXPECT_EQ(rejection(R"({"up":"+w"})"), expected + R"("+w")");
  EXPECT_EQ(rejection(R"({"up":[0,0,0]})"), expected + "[0,0,0]");
  EXPECT_EQ(rejection(R"({"up":[0,1]})"), expected + "[0,1]");
  EXPECT_EQ(rejection(R"({"up":[0,"1",0]})"), expected + R"([0,"1",0])");
  EXPECT_EQ(rejection(R"({"up":1})"), expected + "1");
}

TEST(Scene, defaultUpFollowsTheInputFormat) {
  EXPECT_EQ(defaultUpForFormat("obj"), (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(defaultUpForFormat("ply-binary-little-endian"), (std::array<double, 3>{0, 1, 0}));
  EXPECT_EQ(defaultUpForFormat("stl-binary"), (std::array<double, 3>{0, 0, 1}));
  EXPECT_EQ(defaultUpForFormat("stl-ascii"), (std::array<double, 3>{0, 0, 1}));
}

}  // namespace patina::protocol
