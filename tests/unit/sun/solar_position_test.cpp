// Solar position against the BAKE-NOTES vectors (NREL SPA 2003-10-17; geometric Pisa and Sydney
// vectors), and the day schedule: local time from date + timeZone, sunrise/sunset at elevation
// 0, steps at slice centres, north rotation, polar day and night.
#include <gtest/gtest.h>

#include <cmath>

#include "sun/solar_position.h"
#include "sun/sun_schedule.h"

namespace patina::bake::sun {
namespace {

// NOAA/Meeus against SPA: max 0.0175 deg over 2000-2100 (BAKE-NOTES "Sun position").
constexpr double kNoaaErrorDeg = 0.0175;

TEST(SolarPosition, julianDayMatchesMeeusAndSpa) {
  EXPECT_DOUBLE_EQ(julianDay(2000, 1, 1, 12.0), 2451545.0);                        // J2000.0
  EXPECT_DOUBLE_EQ(julianDay(1957, 10, 4, 0.81 * 24), 2436116.31);                 // Meeus example 7.a
  EXPECT_NEAR(julianDay(2003, 10, 17, 19.5 + 30.0 / 3600), 2452930.312847, 1e-6);  // SPA
  EXPECT_DOUBLE_EQ(julianDay(1988, 1, 27, 0.0), 2447187.5);                        // Meeus table 7.a
}

TEST(SolarPosition, spaVectorWithinNoaaError) {
  SolarOptions options;
  options.delta_t_seconds = 67.0;
  options.atmosphere = {820.0, 11.0};
  const SolarPosition p = solarPosition(julianDay(2003, 10, 17, 19.5 + 30.0 / 3600), 39.742476, -105.1786, options);
  EXPECT_NEAR(p.zenith_deg, 50.11162, kNoaaErrorDeg);
  EXPECT_NEAR(p.azimuth_deg, 194.34024, kNoaaErrorDeg);
  EXPECT_NEAR(p.declination_deg, -9.31434, kNoaaErrorDeg);
  EXPECT_NEAR(p.hour_angle_deg, 11.10590, kNoaaErrorDeg);
  EXPECT_NEAR(p.elevation_deg, 90.0 - p.zenith_deg, 1e-12);
}

TEST(SolarPosition, refractionRaisesTheSunByTheSaemundssonAmount) {
  SolarOptions geometric;
  geometric.refraction = false;
  const double jd = julianDay(2003, 10, 17, 19.5 + 30.0 / 3600);
  const SolarPosition g = solarPosition(jd, 39.742476, -105.1786, geometric);
  const SolarPosition a = solarPosition(jd, 39.742476, -105.1786);
  EXPECT_NEAR(a.elevation_deg - g.elevation_deg, refractionDeg(g.elevation_deg, {}), 1e-12);
  EXPECT_NEAR(a.azimuth_deg, g.azimuth_deg, 1e-12);
  // Standard atmosphere at the horizon: about 29 arc minutes (Meeus 16: 28.7').
  EXPECT_NEAR(refractionDeg(0.0, {}) * 60.0, 28.7, 0.5);
  EXPECT_EQ(refractionDeg(-2.0, {}), 0.0);
}

TEST(SolarPosition, geometricPisaAndSydneyVectors) {
  SolarOptions geometric;
  geometric.refraction = false;
  geometric.delta_t_seconds = 69.0;
  // BAKE-NOTES gives no coordinates for these two: the Leaning Tower (43.7230 N, 10.3966 E) and
  // the Opera House (33.8568 S, 151.2153 E) reproduce them within 0.01 deg.
  const SolarPosition pisa = solarPosition(julianDay(2024, 6, 20, 11.0), 43.7230, 10.3966, geometric);
  EXPECT_NEAR(pisa.zenith_deg, 20.7037, kNoaaErrorDeg);
  EXPECT_NEAR(pisa.azimuth_deg, 166.8537, kNoaaErrorDeg);
  const SolarPosition sydney = solarPosition(julianDay(2025, 3, 20, 5.0), -33.8568, 151.2153, geometric);
  EXPECT_NEAR(sydney.zenith_deg, 53.5295, kNoaaErrorDeg);
  EXPECT_NEAR(sydney.azimuth_deg, 299.6163, kNoaaErrorDeg);
}

TEST(SolarPosition, modelDirectionFollowsNorthAzimuth) {
  // Sun due south at 30 deg: model -y when +y is north; -x when north is at +x (90).
  auto d = sunDirectionInModel(30.0, 180.0, 0.0);
  EXPECT_NEAR(d[0], 0.0, 1e-12);
  EXPECT_NEAR(d[1], -std::cos(30.0 * M_PI / 180), 1e-12);
  EXPECT_NEAR(d[2], 0.5, 1e-12);
  d = sunDirectionInModel(30.0, 180.0, 90.0);
  EXPECT_NEAR(d[0], -std::cos(30.0 * M_PI / 180), 1e-12);
  EXPECT_NEAR(d[1], 0.0, 1e-12);
  // East (90) with north at +x: +x rotated clockwise by 90 = -y.
  d = sunDirectionInModel(0.0, 90.0, 90.0);
  EXPECT_NEAR(d[1], -1.0, 1e-12);
}

protocol::SunEffect pisaSolstice() {
  protocol::SunEffect e;
  e.latitude = 43.7228;
  e.longitude = 10.4017;
  e.date = "2024-06-20";
  e.time_zone = "+02:00";
  e.steps = 92;
  return e;
}

TEST(SunSchedule, stepsSpanDaylightAtSliceCentresInLocalTime) {
  const protocol::SunEffect e = pisaSolstice();
  const SunSchedule s = sunSchedule(e);
  ASSERT_EQ(s.steps.size(), 92u);
  EXPECT_FALSE(s.polar_day);
  EXPECT_FALSE(s.polar_night);
  // Day length at 43.7 N on the solstice is about 15 h 20 min (almanacs count the upper limb,
  // a few minutes longer than this centre-of-disc day); solar noon near 13:20 CEST (11:20 UTC at 10.4 E).
  EXPECT_NEAR(s.daylight_end_minutes - s.daylight_begin_minutes, 15 * 60 + 20, 15);
  EXPECT_NEAR(0.5 * (s.daylight_end_minutes + s.daylight_begin_minutes), 13 * 60 + 20, 5);
  const double jd0 = julianDay(2024, 6, 20, 0.0) - 120.0 / 1440.0;
  EXPECT_NEAR(solarPosition(jd0 + s.daylight_begin_minutes / 1440, e.latitude, e.longitude).elevation_deg, 0.0, 1e-4);
  EXPECT_NEAR(solarPosition(jd0 + s.daylight_end_minutes / 1440, e.latitude, e.longitude).elevation_deg, 0.0, 1e-4);
  const double slice = (s.daylight_end_minutes - s.daylight_begin_minutes) / 92;
  for (std::size_t i = 0; i < s.steps.size(); ++i) {
    const SunStep& st = s.steps[i];
    EXPECT_NEAR(st.local_minutes, s.daylight_begin_minutes + (i + 0.5) * slice, 1e-9);
    EXPECT_TRUE(st.up) << i;
    EXPECT_GT(st.direction[2], 0.0);
    EXPECT_NEAR(std::hypot(st.direction[0], st.direction[1], st.direction[2]), 1.0, 1e-12);
    // 11:00 UTC = 13:00 local: the Pisa vector (zenith 20.70 deg) at the matching instant.
    const SolarPosition p = solarPosition(st.julian_day, e.latitude, e.longitude);
    EXPECT_NEAR(st.elevation_deg, p.elevation_deg, 1e-12);
  }
  EXPECT_EQ(s.steps.front().local_time.substr(0, 11), "2024-06-20T");
  EXPECT_EQ(s.steps.front().local_time.substr(19), "+02:00");
  // Morning sun in the east, evening sun in the west.
  EXPECT_LT(s.steps.front().azimuth_deg, 90.0);
  EXPECT_GT(s.steps.back().azimuth_deg, 270.0);
}

TEST(SunSchedule, startAndEndTimeReplaceSunriseToSunset) {
  protocol::SunEffect e = pisaSolstice();
  const SunSchedule full = sunSchedule(e);
  e.start_time = "04:00";  // before sunrise (about 05:40 CEST): the first steps are in the dark
  e.end_time = "12:00";
  e.steps = 8;
  const SunSchedule s = sunSchedule(e);
  EXPECT_EQ(s.interval_begin_minutes, 240.0);
  EXPECT_EQ(s.interval_end_minutes, 720.0);
  EXPECT_EQ(s.daylight_begin_minutes, full.daylight_begin_minutes);  // still sunrise and sunset
  EXPECT_EQ(s.daylight_end_minutes, full.daylight_end_minutes);
  ASSERT_EQ(s.steps.size(), 8u);
  for (std::size_t i = 0; i < 8; ++i) EXPECT_NEAR(s.steps[i].local_minutes, 240 + (i + 0.5) * 60, 1e-9);
  EXPECT_EQ(s.steps[0].local_time, "2024-06-20T04:30:00+02:00");
  EXPECT_FALSE(s.steps[0].up);
  EXPECT_TRUE(s.steps[7].up);
  const nlohmann::json j = scheduleToJson(e, s);
  EXPECT_EQ(j["startTime"], "04:00");
  EXPECT_EQ(j["endTime"], "12:00");
  EXPECT_FALSE(scheduleToJson(pisaSolstice(), full).contains("startTime"));
}

TEST(SunSchedule, timeZoneShiftsLocalClockNotTheSun) {
  protocol::SunEffect a = pisaSolstice(), b = pisaSolstice();
  b.time_zone = "+00:00";  // the same day seen on a UTC clock: daylight two hours earlier
  const SunSchedule sa = sunSchedule(a), sb = sunSchedule(b);
  EXPECT_NEAR(sa.daylight_begin_minutes - sb.daylight_begin_minutes, 120.0, 0.5);
  EXPECT_NEAR(sa.steps[40].elevation_deg, sb.steps[40].elevation_deg, 0.01);
}

TEST(SunSchedule, polarNightAndPolarDay) {
  protocol::SunEffect night;
  night.latitude = 80;
  night.date = "2024-12-21";
  night.steps = 10;
  const SunSchedule n = sunSchedule(night);
  EXPECT_TRUE(n.polar_night);
  EXPECT_EQ(n.daylight_begin_minutes, 0.0);
  EXPECT_EQ(n.daylight_end_minutes, 1440.0);
  for (const SunStep& s : n.steps) EXPECT_FALSE(s.up);
  protocol::SunEffect day = night;
  day.date = "2024-06-21";
  const SunSchedule d = sunSchedule(day);
  EXPECT_TRUE(d.polar_day);
  for (const SunStep& s : d.steps) EXPECT_TRUE(s.up);
  EXPECT_NEAR(d.steps[0].local_minutes, 72.0, 1e-9);  // 1440 / 10 / 2
}

}  // namespace
}  // namespace patina::bake::sun
