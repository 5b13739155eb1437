// encodeSky: the scene's analytic sky as order-2 SH radiance coefficients (9 RGB triples), one
// set per time step of the sun's day, written into the index as the top-level `sky` object
// (protocol/README.md "sky"); the client relights the `sh` transfer with them (E = sum L_j t_j)
// and adds the sun disc as a directional light masked by `sunmask`, of the step's `sun`
// irradiance (colour and strength of the direct sun through the clear atmosphere).
// Based on: thesis §5.5.2 (sky probes as SH, "lapse attributes"); Preetham, Shirley & Smits
// 1999 (clear sky from turbidity; the sun's spectral transmittance, appendix A.1); Kasten &
// Young 1989 (air mass); CIE S 011/E:2003 type 1 (overcast); BAKE-NOTES "Spherical harmonics"
// (the sun is not projected). Runs only when the scene has `sky` (planStages).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "stages/stages.h"
#include "sun/sky_model.h"
#include "sun/sun_radiance.h"
#include "sun/sun_schedule.h"

namespace patina::bake {
namespace {

double sevenDigits(double v) {
  // 7 significant digits: float32 precision, what a client computes with.
  char text[32];
  std::snprintf(text, sizeof text, "%.7g", v);
  return std::strtod(text, nullptr);
}

// `sun` of one step (protocol/README.md "sky"): klx on a surface facing the sun; null air mass
// below the horizon.
nlohmann::json sunJson(const sun::DirectSun& s) {
  if (!s.up) return {{"irradiance", {0.0, 0.0, 0.0}}, {"illuminance", 0.0}, {"airMass", nullptr}};
  return {{"irradiance", {sevenDigits(s.irradiance[0]), sevenDigits(s.irradiance[1]), sevenDigits(s.irradiance[2])}},
          {"illuminance", sevenDigits(s.illuminance)},
          {"airMass", sevenDigits(s.air_mass)}};
}

nlohmann::json coefficientsJson(const std::array<sun::Rgb, 9>& sh) {
  nlohmann::json out = nlohmann::json::array();
  for (const sun::Rgb& c : sh) {
    nlohmann::json rgb = nlohmann::json::array();
    for (const double v : c) rgb.push_back(sevenDigits(v));
    out.push_back(std::move(rgb));
  }
  return out;
}

// What `steps[i].sun` is, for a reader of the index (sun/sun_radiance.h has the details).
constexpr const char* kSunModel =
    "direct sun through a clear atmosphere: extraterrestrial solar radiance (Preetham, Shirley & Smits 1999 "
    "reference tables, 380-750 nm at 10 nm) x Rayleigh, Angstrom aerosol (alpha 1.3, beta = 0.04608 T - 0.04586, "
    "T = turbidityUsed) and ozone (0.35 cm, Iqbal 1983) transmittance (Preetham et al. 1999 appendix A.1) at the "
    "Kasten & Young 1989 relative air mass of the apparent elevation; CIE 1931 2-degree observer, 683 lm/W, "
    "linear sRGB (Rec. 709, D65) scaled to Rec. 709 luminance = illuminance; klx on a surface facing the sun";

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
  double max_irradiance = 0.0, max_sun_illuminance = 0.0;
  if (scene_doc.sun) {
    const double turbidity_used = std::max(effect.turbidity, sun::kPreethamMinTurbidity);
    const sun::SunSchedule schedule = sun::sunSchedule(*scene_doc.sun);
    nlohmann::json steps = nlohmann::json::array();
    for (std::size_t i = 0; i < schedule.steps.size(); ++i) {
      if (context.cancelled()) throw StageError(protocol::failedPrecondition("bake cancelled"));
      const sun::SunStep& s = schedule.steps[i];
      const sun::Direction sun_dir = s.direction;
      std::array<sun::Rgb, 9> sh{};
      // The same "up" as the sky and the sunmask (apparent elevation > 0).
      const sun::DirectSun direct = s.up ? sun::directSun(s.elevation_deg, turbidity_used) : sun::DirectSun{};
      max_sun_illuminance = std::max(max_sun_illuminance, direct.illuminance);
      if (s.up) {
        sh = sun::projectHemisphere(
            [&](const sun::Direction& w) { return sun::preethamSkyRadiance(w, sun_dir, turbidity_used); });
        ++steps_up;
        const sun::Rgb e = sun::shIrradiance(sh, {0.0, 0.0, 1.0});
        max_irradiance = std::max(max_irradiance, 0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2]);
      }
      steps.push_back(
          {{"time", s.local_time}, {"sunUp", s.up}, {"sh", coefficientsJson(sh)}, {"sun", sunJson(direct)}});
      context.progress(double(i + 1) / double(schedule.steps.size()));
    }
    sky["clear"] = {{"model", "preetham1999"},
                    {"turbidity", effect.turbidity},
                    {"turbidityUsed", turbidity_used},
                    {"units", "kcd/m^2 (luminance Y); irradiance from these coefficients in klx"},
                    {"sunModel", kSunModel},
                    {"steps", steps}};
  }
  state.index_extensions["sky"] = std::move(sky);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {{"steps", scene_doc.sun ? scene_doc.sun->steps : 0},
          {"stepsSunUp", steps_up},
          {"clearSky", bool(scene_doc.sun)},
          {"maxHorizontalIrradianceKlx", max_irradiance},
          {"maxSunIlluminanceKlx", max_sun_illuminance},
          {"seconds", seconds}};
}

}  // namespace patina::bake
