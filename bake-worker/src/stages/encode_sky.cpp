// encodeSky: the scene's analytic sky as order-2 SH radiance coefficients (9 RGB triples), one
// set per time step of the sun's day, written into the index as the top-level `sky` object
// (protocol/README.md "sky"); the client relights the `sh` transfer with them (E = sum L_j t_j)
// and adds the sun disc as a directional light masked by `sunmask`.
// Based on: thesis §5.5.2 (sky probes as SH, "lapse attributes"); Preetham, Shirley & Smits
// 1999 (clear sky from turbidity); CIE S 011/E:2003 type 1 (overcast); BAKE-NOTES "Spherical
// harmonics" (the sun is not projected). Runs only when the scene has `sky` (planStages).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "stages/stages.h"
#include "sun/sky_model.h"
#include "sun/sun_schedule.h"

namespace patina::bake {
namespace {

nlohmann::json coefficientsJson(const std::array<sun::Rgb, 9>& sh) {
  nlohmann::json out = nlohmann::json::array();
  for (const sun::Rgb& c : sh) {
    nlohmann::json rgb = nlohmann::json::array();
    for (const double v : c) {
      // 7 significant digits: float32 precision, what a client computes with.
      char text[32];
      std::snprintf(text, sizeof text, "%.7g", v);
      rgb.push_back(std::strtod(text, nullptr));
    }
    out.push_back(std::move(rgb));
  }
  return out;
}

}  // namespace

nlohmann::json encodeSky(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.sky) {
    throw StageError(protocol::failedPrecondition("the scene has no sky effect"));
  }
  const protocol::SkyEffect& effect = *scene_doc.sky;
  if (effect.probes == "upload") {
    throw StageError(protocol::unsupported(
        "scene.effects.sky.probes: uploaded sky probes (\"upload\") are not supported by this "
        "patina-bake; remove \"probes\" to bake the analytic sky (\"or\": {\"model\": \"analytic\"})"));
  }
  if (effect.model != "analytic") {
    throw StageError(protocol::unsupported("scene.effects.sky.or.model: \"" + effect.model +
                                           "\" is not supported (expected \"analytic\")"));
  }
  const auto t0 = std::chrono::steady_clock::now();
  nlohmann::json sky = {{"basis", "sh-real-orthonormal"},
                        {"order", 2},
                        {"coefficients", 9},
                        {"frame", "model, +z up"},
                        {"color", "linear sRGB (Rec. 709 primaries, D65)"},
                        {"sunDisc", "excluded: add the sun as a directional light masked by sunmask"},
                        {"quadrature", {{"rings", 64}, {"segments", 128}}}};
  // Sun-independent: the CIE overcast sky of unit zenith luminance, always present.
  const std::array<sun::Rgb, 9> overcast = sun::projectHemisphere([](const sun::Direction& w) {
    const double l = sun::cieOvercastRadiance(w, 1.0);
    return sun::Rgb{l, l, l};
  });
  sky["overcast"] = {{"model", "cie-overcast"}, {"zenithLuminance", 1.0}, {"sh", coefficientsJson(overcast)}};

  int steps_up = 0;
  double max_irradiance = 0.0;
  if (scene_doc.sun) {
    const double turbidity_used = std::max(effect.turbidity, sun::kPreethamMinTurbidity);
    const sun::SunSchedule schedule = sun::sunSchedule(*scene_doc.sun);
    nlohmann::json steps = nlohmann::json::array();
    for (std::size_t i = 0; i < schedule.steps.size(); ++i) {
      if (context.cancelled()) throw StageError(protocol::failedPrecondition("bake cancelled"));
      const sun::SunStep& s = schedule.steps[i];
      const sun::Direction sun_dir = s.direction;
      std::array<sun::Rgb, 9> sh{};
      if (s.up) {
        sh = sun::projectHemisphere(
            [&](const sun::Direction& w) { return sun::preethamSkyRadiance(w, sun_dir, turbidity_used); });
        ++steps_up;
        const sun::Rgb e = sun::shIrradiance(sh, {0.0, 0.0, 1.0});
        max_irradiance = std::max(max_irradiance, 0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2]);
      }
      steps.push_back({{"time", s.local_time}, {"sunUp", s.up}, {"sh", coefficientsJson(sh)}});
      context.progress(double(i + 1) / double(schedule.steps.size()));
    }
    sky["clear"] = {{"model", "preetham1999"},
                    {"turbidity", effect.turbidity},
                    {"turbidityUsed", turbidity_used},
                    {"units", "kcd/m^2 (luminance Y); irradiance from these coefficients in klx"},
                    {"steps", steps}};
  }
  state.index_extensions["sky"] = std::move(sky);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {{"steps", scene_doc.sun ? scene_doc.sun->steps : 0},
          {"stepsSunUp", steps_up},
          {"clearSky", bool(scene_doc.sun)},
          {"maxHorizontalIrradianceKlx", max_irradiance},
          {"seconds", seconds}};
}

}  // namespace patina::bake
