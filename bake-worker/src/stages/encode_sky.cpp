// encodeSky: the scene's analytic sky as order-2 SH radiance coefficients (9 RGB triples), one
// set per time step of the sun's day, written into the index as the top-level `sky` object
// (protocol/README.md "sky"); the client relights the `sh` transfer with them (E = sum L_j t_j)
// and adds the sun disc as a directional light masked by `sunmask`, of the step's `sun`
// irradiance (colour and strength of the direct sun through the clear atmosphere). With
// `sky.probes: "upload"` it also writes `sky.probe`: per sun step the captured probe nearest in
// time, projected (sun/sky_probe.h: its sun disc separated as the step's directional sun, the
// rest as SH), scaled by `sky.probeScale` into the analytic sky's units.
// Based on: thesis §5.5.2 (sky probes as SH, "lapse attributes"); Debevec 1998 (light probes);
// Preetham, Shirley & Smits
// 1999 (clear sky from turbidity; the sun's spectral transmittance, appendix A.1); Kasten &
// Young 1989 (air mass); CIE S 011/E:2003 type 1 (overcast); BAKE-NOTES "Spherical harmonics"
// (the sun is not projected). Runs only when the scene has `sky` (planStages).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "patina/protocol/job_inputs.h"
#include "stages/stages.h"
#include "sun/sky_model.h"
#include "sun/sky_probe.h"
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

nlohmann::json tripleJson(const std::array<double, 3>& v) {
  return {sevenDigits(v[0]), sevenDigits(v[1]), sevenDigits(v[2])};
}

// `sun` of one step (protocol/README.md "sky"): klx on a surface facing the sun; null air mass
// below the horizon.
nlohmann::json sunJson(const sun::DirectSun& s) {
  if (!s.up) return {{"irradiance", {0.0, 0.0, 0.0}}, {"illuminance", 0.0}, {"airMass", nullptr}};
  return {{"irradiance", tripleJson(s.irradiance)},
          {"illuminance", sevenDigits(s.illuminance)},
          {"airMass", sevenDigits(s.air_mass)}};
}

nlohmann::json coefficientsJson(const std::array<sun::Rgb, 9>& sh) {
  nlohmann::json out = nlohmann::json::array();
  for (const sun::Rgb& c : sh) out.push_back(tripleJson(c));
  return out;
}

// What `steps[i].sun` is, for a reader of the index (sun/sun_radiance.h has the details).
constexpr const char* kSunModel =
    "direct sun through a clear atmosphere: extraterrestrial solar radiance (Preetham, Shirley & Smits 1999 "
    "reference tables, 380-750 nm at 10 nm) x Rayleigh, Angstrom aerosol (alpha 1.3, beta = 0.04608 T - 0.04586, "
    "T = turbidityUsed) and ozone (0.35 cm, Iqbal 1983) transmittance (Preetham et al. 1999 appendix A.1) at the "
    "Kasten & Young 1989 relative air mass of the apparent elevation; CIE 1931 2-degree observer, 683 lm/W, "
    "linear sRGB (Rec. 709, D65) scaled to Rec. 709 luminance = illuminance; klx on a surface facing the sun";

// One captured probe of the bake's probes folder, projected.
struct CapturedProbe {
  std::string file;
  std::string time;  // "HH:MM"
  int minutes = 0;
  sun::ProbeProjection projection;
};

// The probes folder's manifest (protocol/job_inputs.h SkyProbeManifest), sorted by time.
std::vector<CapturedProbe> readManifest(const std::filesystem::path& folder) {
  const std::filesystem::path manifest = folder / "probes.json";
  std::ifstream in(manifest, std::ios::binary);
  if (!in) throw StageError(protocol::notFound(manifest.string() + ": cannot open the sky probes' manifest"));
  std::stringstream text;
  text << in.rdbuf();
  auto parsed = protocol::SkyProbeManifest::parse(text.str(), manifest.string());
  if (!parsed.isOk()) throw StageError(parsed.status());
  std::vector<CapturedProbe> probes;
  for (const protocol::SkyProbeManifest::Entry& e : parsed->probes) probes.push_back({e.file, e.time, e.minutes, {}});
  return probes;
}

// The probe nearest in time to `minutes` (ties: the earlier).
const CapturedProbe& nearestProbe(const std::vector<CapturedProbe>& probes, double minutes) {
  const CapturedProbe* best = &probes.front();
  for (const CapturedProbe& p : probes) {
    if (std::abs(p.minutes - minutes) < std::abs(best->minutes - minutes)) best = &p;
  }
  return *best;
}

double angleDeg(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  const double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  return std::acos(std::clamp(d, -1.0, 1.0)) * 180.0 / std::numbers::pi;
}

struct ProbeSummary {
  int probes = 0, probes_with_sun = 0;
  double max_sun_angle_deg = 0;  // probe sun vs schedule sun, over the steps with both up
};

// `sky.probe` (protocol/README.md "sky", "probe"): the captured probes, one per sun step.
nlohmann::json probeSky(const BakeInputs& inputs, const protocol::SkyEffect& effect,
                        const protocol::SunEffect& sun_effect, const sun::SunSchedule& schedule,
                        const StageContext& context, ProbeSummary& summary) {
  const std::filesystem::path* folder = inputs.file("probes");
  if (!folder) {
    throw StageError(protocol::failedPrecondition(
        "scene.effects.sky.probes: \"upload\", but the bake has no sky probes (upload them: PUT "
        "/api/models/{id}/probes/{name}; offline: patina-bake bake --probes DIR)"));
  }
  std::vector<CapturedProbe> probes = readManifest(*folder);
  sun::ProbeOptions options;
  options.north_azimuth_deg = sun_effect.north_azimuth_deg;
  for (CapturedProbe& probe : probes) {
    if (context.cancelled()) throw StageError(protocol::failedPrecondition("bake cancelled"));
    auto projected = sun::loadSkyProbe(*folder / probe.file, options);
    if (!projected.isOk()) throw StageError(projected.status());
    probe.projection = std::move(projected).value();
    summary.probes_with_sun += probe.projection.has_sun;
  }
  summary.probes = int(probes.size());
  const double scale = effect.probe_scale.value_or(1.0);
  nlohmann::json files = nlohmann::json::array(), times = nlohmann::json::array();
  for (const CapturedProbe& p : probes) {
    files.push_back(p.file);
    times.push_back(p.time);
  }
  nlohmann::json steps = nlohmann::json::array();
  for (const sun::SunStep& s : schedule.steps) {
    const CapturedProbe& probe = nearestProbe(probes, s.local_minutes);
    const sun::ProbeProjection& pr = probe.projection;
    std::array<sun::Rgb, 9> sh{};
    for (std::size_t j = 0; j < 9; ++j)
      for (std::size_t c = 0; c < 3; ++c) sh[j][c] = pr.sh[j][c] * scale;
    nlohmann::json step = {
        {"time", s.local_time}, {"probe", probe.file}, {"probeTime", probe.time}, {"sh", coefficientsJson(sh)}};
    if (pr.has_sun) {
      const sun::Rgb e{pr.sun_irradiance[0] * scale, pr.sun_irradiance[1] * scale, pr.sun_irradiance[2] * scale};
      const double angle = angleDeg(pr.sun_direction, s.direction);
      if (s.up) summary.max_sun_angle_deg = std::max(summary.max_sun_angle_deg, angle);
      step["sun"] = {{"direction", tripleJson(pr.sun_direction)},
                     {"irradiance", tripleJson(e)},
                     {"illuminance", sevenDigits(0.2126 * e[0] + 0.7152 * e[1] + 0.0722 * e[2])},
                     {"solidAngle", sevenDigits(pr.sun_solid_angle)},
                     {"angleToScheduleDeg", sevenDigits(angle)}};
    } else {
      step["sun"] = nullptr;
      step["sunNote"] = pr.sun_note;
    }
    steps.push_back(std::move(step));
  }
  return {{"source", "upload"},
          {"files", files},
          {"times", times},
          {"selection", "nearest in time (ties: the earlier); no interpolation between probes"},
          {"probeScale", scale},
          {"units", "probe value x probeScale = kcd/m^2 (luminance); irradiance from sh and sun in klx"},
          {"sphere", "whole sphere as captured (the lower half is the ground)"},
          {"steps", std::move(steps)}};
}

}  // namespace

nlohmann::json encodeSky(BakeState& state, const StageContext& context) {
  const protocol::Scene& scene_doc = state.inputs->scene;
  if (!scene_doc.sky) {
    throw StageError(protocol::failedPrecondition("the scene has no sky effect"));
  }
  const protocol::SkyEffect& effect = *scene_doc.sky;
  if (effect.probes == "upload" && !scene_doc.sun) {
    throw StageError(protocol::invalidArgument(
        "scene.effects.sky.probes: \"upload\" needs effects.sun (its steps are the times the probes are "
        "chosen for, its northAzimuthDeg orients them)"));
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
  ProbeSummary probe_summary;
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
    if (effect.probes == "upload") {
      sky["probe"] = probeSky(*state.inputs, effect, *scene_doc.sun, schedule, context, probe_summary);
    }
  }
  state.index_extensions["sky"] = std::move(sky);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  nlohmann::json metrics = {{"steps", scene_doc.sun ? scene_doc.sun->steps : 0},
                            {"stepsSunUp", steps_up},
                            {"clearSky", bool(scene_doc.sun)},
                            {"maxHorizontalIrradianceKlx", max_irradiance},
                            {"maxSunIlluminanceKlx", max_sun_illuminance},
                            {"seconds", seconds}};
  if (effect.probes == "upload") {
    metrics["probes"] = probe_summary.probes;
    metrics["probesWithSun"] = probe_summary.probes_with_sun;
    metrics["maxProbeSunAngleToScheduleDeg"] = probe_summary.max_sun_angle_deg;
  }
  return metrics;
}

}  // namespace patina::bake
