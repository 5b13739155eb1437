// The direct sun per step (sun/sun_radiance.h): strength against published clear-sky values,
// monotonic in air mass, redder near the horizon, luminance of the RGB = the illuminance, and
// the encodeSky stage writes `sun` for every step (zeros below the horizon).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "patina/protocol/scene.h"
#include "stages/stages.h"
#include "sun/sun_radiance.h"
#include "sun/sun_schedule.h"

namespace patina::bake {
namespace {

double luminance(const sun::SunRgb& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }

TEST(SunRadiance, airMassIsKastenYoung) {
  EXPECT_NEAR(sun::relativeAirMass(90.0), 1.0, 1e-3);
  // sec z at moderate zenith angles (the correction term is tiny there).
  EXPECT_NEAR(sun::relativeAirMass(30.0), 1.0 / std::cos(60.0 * M_PI / 180.0), 0.01);
  // Kasten & Young 1989 table: 37.92 at the horizon (apparent elevation -> 0).
  EXPECT_NEAR(sun::relativeAirMass(1e-9), 37.92, 0.05);
  EXPECT_THROW((void)sun::relativeAirMass(0.0), std::invalid_argument);
  EXPECT_THROW((void)sun::relativeAirMass(-3.0), std::invalid_argument);
}

TEST(SunRadiance, extraterrestrialIlluminanceIsTheLuminousSolarConstant) {
  // Air mass 0: published luminous solar constants range from 127.5 klx (IES) to 133.8 klx
  // (Darula, Kittler & Gueymard 2005); the spectrum's own integral is 128.0 klx.
  const sun::DirectSun top = sun::directSunAtAirMass(0.0, 3.0);
  EXPECT_GT(top.illuminance, 126.0);
  EXPECT_LT(top.illuminance, 134.0);
  // Outside the atmosphere the sun is near-white in sRGB (about 5800 K: R >= B, within 15 %).
  EXPECT_NEAR(top.irradiance[2] / top.irradiance[0], 0.95, 0.1);
}

TEST(SunRadiance, zenithSunAtTurbidity3IsClearSkyDirectNormalIlluminance) {
  // At m = 1 and T = 3 Rayleigh (0.90 at 550 nm), aerosol (beta 0.092: 0.82) and ozone (0.97)
  // pass ~72 % of the 128 klx outside the atmosphere: ~92 klx, within the ~90-110 klx usually
  // quoted for the direct normal illuminance of a clear sky with the sun high; the window is
  // the transmittance range 0.69-0.78 of clear (T 2.5-4) air. A wrong unit (W vs klx), a
  // missing 683 lm/W or solar solid angle, or a transmittance applied twice lands far outside.
  const sun::DirectSun s = sun::directSun(90.0, 3.0);
  ASSERT_TRUE(s.up);
  EXPECT_GT(s.illuminance, 88.0);
  EXPECT_LT(s.illuminance, 100.0);
  EXPECT_NEAR(s.air_mass, 1.0, 1e-3);
  EXPECT_NEAR(luminance(s.irradiance), s.illuminance, 1e-9 * s.illuminance);
  // Clearer air lets more through.
  EXPECT_GT(sun::directSun(90.0, 2.0).illuminance, s.illuminance);
  EXPECT_LT(sun::directSun(90.0, 6.0).illuminance, s.illuminance);
}

TEST(SunRadiance, illuminanceDecreasesMonotonicallyWithAirMass) {
  double previous = std::numeric_limits<double>::infinity();
  for (double m = 0.0; m <= 38.0; m += 0.25) {
    const sun::DirectSun s = sun::directSunAtAirMass(m, 3.0);
    EXPECT_LT(s.illuminance, previous) << "air mass " << m;
    EXPECT_GE(s.illuminance, 0.0);
    previous = s.illuminance;
  }
  // Through the elevation too (air mass grows as the sun sinks).
  double last_mass = 0.0;
  previous = std::numeric_limits<double>::infinity();
  for (double e = 90.0; e > 0.5; e -= 0.5) {
    const sun::DirectSun s = sun::directSun(e, 3.0);
    EXPECT_GT(s.air_mass, last_mass) << e;
    EXPECT_LT(s.illuminance, previous) << e;
    last_mass = s.air_mass;
    previous = s.illuminance;
  }
}

TEST(SunRadiance, lowSunIsRedder) {
  // Up to T = 4: in hazier air the 5-deg sun's blue falls to 0 and the ratio is unbounded.
  for (const double t : {2.0, 3.0, 4.0}) {
    const sun::DirectSun low = sun::directSun(5.0, t), high = sun::directSun(60.0, t);
    ASSERT_GT(low.irradiance[2], 0.0) << t;
    const double ratio_low = low.irradiance[0] / low.irradiance[2];
    const double ratio_high = high.irradiance[0] / high.irradiance[2];
    EXPECT_GT(ratio_low, 1.5 * ratio_high) << "turbidity " << t;
    EXPECT_GT(ratio_high, 1.0) << t;  // even at 60 deg the direct sun is warmer than D65
    EXPECT_NEAR(luminance(low.irradiance), low.illuminance, 1e-9 * low.illuminance);
  }
}

TEST(SunRadiance, transmittanceIsBetweenZeroAndOneAndFallsTowardsBlue) {
  for (double nm = 380; nm <= 750; nm += 10) {
    const double t = sun::clearSkyTransmittance(nm, 2.0, 3.0);
    EXPECT_GT(t, 0.0);
    EXPECT_LT(t, 1.0);
    EXPECT_DOUBLE_EQ(sun::clearSkyTransmittance(nm, 0.0, 3.0), 1.0);
  }
  EXPECT_LT(sun::clearSkyTransmittance(400, 1.0, 3.0), sun::clearSkyTransmittance(700, 1.0, 3.0));
  // Rayleigh alone at 550 nm, m = 1: exp(-0.008735 * 0.55^-4.08) (T where beta = 0).
  EXPECT_NEAR(sun::clearSkyTransmittance(550, 1.0, 0.04586 / 0.04608) / std::exp(-0.085 * 0.35),
              std::exp(-0.008735 * std::pow(0.55, -4.08)), 1e-12);
}

TEST(SunRadiance, belowTheHorizonIsDark) {
  for (const double e : {0.0, -0.5, -30.0}) {
    const sun::DirectSun s = sun::directSun(e, 3.0);
    EXPECT_FALSE(s.up);
    EXPECT_EQ(s.illuminance, 0.0);
    EXPECT_EQ(s.irradiance, (sun::SunRgb{0, 0, 0}));
  }
}

// encodeSky: every step carries `sun`. The schedule spans daylight, so a normal day has the sun
// up at every step; a polar night (80 N at the December solstice) has it down at every step.
TEST(SunRadiance, encodeSkyWritesSunForEveryStep) {
  BakeObserver observer;
  for (const double latitude : {37.9715, 80.0}) {  // Athens in August; 80 N in winter: polar night
    BakeInputs inputs;
    BakeState state;
    state.inputs = &inputs;
    inputs.scene.sky = protocol::SkyEffect{};
    inputs.scene.sky->turbidity = 1.5;  // below Preetham's range: evaluated at 2 ("turbidityUsed")
    protocol::SunEffect e;
    e.latitude = latitude;
    e.longitude = 23.7267;
    e.date = latitude > 60 ? "2004-12-21" : "2004-08-01";
    e.time_zone = "+03:00";
    e.steps = 24;
    inputs.scene.sun = e;
    const nlohmann::json metrics = encodeSky(state, StageContext("encodeSky", observer));
    const nlohmann::json& clear = state.index_extensions["sky"]["clear"];
    EXPECT_TRUE(clear["sunModel"].get<std::string>().find("Kasten & Young 1989") != std::string::npos);
    const sun::SunSchedule schedule = sun::sunSchedule(e);
    ASSERT_EQ(clear["steps"].size(), schedule.steps.size());
    int up = 0;
    double peak = 0.0;
    for (std::size_t i = 0; i < schedule.steps.size(); ++i) {
      const nlohmann::json& step = clear["steps"][i];
      ASSERT_TRUE(step.contains("sun")) << i;
      const nlohmann::json& s = step["sun"];
      ASSERT_EQ(s["irradiance"].size(), 3u);
      ASSERT_EQ(step["sunUp"].get<bool>(), schedule.steps[i].up);
      if (!schedule.steps[i].up) {
        EXPECT_EQ(s["irradiance"], nlohmann::json::array({0.0, 0.0, 0.0})) << i;
        EXPECT_EQ(s["illuminance"].get<double>(), 0.0) << i;
        EXPECT_TRUE(s["airMass"].is_null()) << i;
        continue;
      }
      ++up;
      const sun::DirectSun want = sun::directSun(schedule.steps[i].elevation_deg, 2.0);
      EXPECT_NEAR(s["illuminance"].get<double>(), want.illuminance, 1e-6 * want.illuminance) << i;
      EXPECT_NEAR(s["airMass"].get<double>(), want.air_mass, 1e-6 * want.air_mass) << i;
      const sun::SunRgb got{s["irradiance"][0].get<double>(), s["irradiance"][1].get<double>(),
                            s["irradiance"][2].get<double>()};
      EXPECT_NEAR(luminance(got), s["illuminance"].get<double>(), 1e-5 * want.illuminance) << i;
      peak = std::max(peak, s["illuminance"].get<double>());
    }
    if (latitude > 60) {
      EXPECT_EQ(up, 0);  // polar night: every step dark, every step still has `sun`
      EXPECT_EQ(metrics["maxSunIlluminanceKlx"].get<double>(), 0.0);
    } else {
      EXPECT_EQ(up, 24);
      // Athens, 1 August, noon elevation ~70 deg at T = 2: near 100 klx.
      EXPECT_GT(peak, 90.0);
      EXPECT_NEAR(metrics["maxSunIlluminanceKlx"].get<double>(), peak, 1e-6 * peak);
    }
  }
}

}  // namespace
}  // namespace patina::bake
