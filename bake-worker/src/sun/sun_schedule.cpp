// Based on: thesis §5.4.1 (92 samples between sunrise and sunset); sunrise/sunset found by
// bracketing on a 5-minute grid and bisection on the apparent elevation (solar_position.h).
#include "sun/sun_schedule.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "sun/solar_position.h"

namespace patina::bake::sun {
namespace {

constexpr double kGridMinutes = 5.0;

struct Day {
  double jd_midnight = 0;  // Julian day (UT) of local 00:00
  double latitude = 0, longitude = 0;
  double elevation(double local_minutes) const {
    return solarPosition(jd_midnight + local_minutes / 1440.0, latitude, longitude).elevation_deg;
  }
  // The crossing of elevation 0 in [a, b], where the sign differs at the ends.
  double crossing(double a, double b) const {
    const bool a_up = elevation(a) > 0;
    for (int i = 0; i < 40; ++i) {  // 5 min / 2^40: far below a second
      const double mid = 0.5 * (a + b);
      if ((elevation(mid) > 0) == a_up) a = mid;
      else b = mid;
    }
    return 0.5 * (a + b);
  }
};

}  // namespace

SunSchedule sunSchedule(const protocol::SunEffect& effect) {
  const auto date = protocol::parseCalendarDate(effect.date);
  const auto offset = protocol::parseUtcOffsetMinutes(effect.time_zone);
  if (!date || !offset) {
    throw std::invalid_argument("sun: date \"" + effect.date + "\" / timeZone \"" + effect.time_zone +
                                "\" do not parse");
  }
  Day day;
  day.jd_midnight = julianDay(date->year, date->month, date->day, 0.0) - *offset / 1440.0;
  day.latitude = effect.latitude;
  day.longitude = effect.longitude;

  SunSchedule out;
  const int n = static_cast<int>(1440.0 / kGridMinutes);
  double first_up = -1, last_up = -1;
  for (int i = 0; i <= n; ++i) {
    const double t = std::min(i * kGridMinutes, 1440.0);
    if (day.elevation(t) > 0) {
      if (first_up < 0) first_up = t;
      last_up = t;
    }
  }
  if (first_up < 0) {
    out.polar_night = true;
  } else {
    out.daylight_begin_minutes = first_up == 0 ? 0.0 : day.crossing(first_up - kGridMinutes, first_up);
    out.daylight_end_minutes = last_up >= 1440.0 ? 1440.0 : day.crossing(last_up, last_up + kGridMinutes);
    out.polar_day = first_up == 0 && last_up >= 1440.0;
    if (out.polar_day) {
      out.daylight_begin_minutes = 0;
      out.daylight_end_minutes = 1440;
    }
  }

  // The scene's startTime/endTime (both or neither, start < end: parseScene) replace sunrise to
  // sunset as the sampled interval; `daylight` still reports sunrise and sunset.
  double begin = out.daylight_begin_minutes, end = out.daylight_end_minutes;
  if (effect.start_time && effect.end_time) {
    const auto start = protocol::parseLocalTimeMinutes(*effect.start_time);
    const auto stop = protocol::parseLocalTimeMinutes(*effect.end_time);
    if (!start || !stop || *start >= *stop) {
      throw std::invalid_argument("sun: startTime \"" + *effect.start_time + "\" / endTime \"" + *effect.end_time +
                                  "\" do not parse as an interval");
    }
    begin = *start;
    end = *stop;
  }
  out.interval_begin_minutes = begin;
  out.interval_end_minutes = end;
  const double span = end - begin;
  out.steps.reserve(static_cast<std::size_t>(effect.steps));
  for (int i = 0; i < effect.steps; ++i) {
    SunStep step;
    step.local_minutes = begin + (i + 0.5) * span / effect.steps;
    step.julian_day = day.jd_midnight + step.local_minutes / 1440.0;
    const SolarPosition p = solarPosition(step.julian_day, effect.latitude, effect.longitude);
    step.elevation_deg = p.elevation_deg;
    step.azimuth_deg = p.azimuth_deg;
    step.direction = sunDirectionInModel(p.elevation_deg, p.azimuth_deg, effect.north_azimuth_deg);
    step.up = p.elevation_deg > 0;
    const long seconds = std::lround(step.local_minutes * 60.0);
    char text[64];
    std::snprintf(text, sizeof text, "%04d-%02d-%02dT%02ld:%02ld:%02ld%s", date->year, date->month, date->day,
                  seconds / 3600, (seconds / 60) % 60, seconds % 60, effect.time_zone.c_str());
    step.local_time = text;
    out.steps.push_back(std::move(step));
  }
  return out;
}

nlohmann::json scheduleToJson(const protocol::SunEffect& effect, const SunSchedule& schedule) {
  nlohmann::json times = nlohmann::json::array(), minutes = nlohmann::json::array(),
                 elevation = nlohmann::json::array(), azimuth = nlohmann::json::array(),
                 directions = nlohmann::json::array();
  // Rounded so the index stays small and stable: 1e-6 in a unit vector is 0.2 arc seconds.
  auto round = [](double v, double q) { return std::round(v / q) * q; };
  for (const SunStep& s : schedule.steps) {
    times.push_back(s.local_time);
    minutes.push_back(round(s.local_minutes, 1e-3));
    elevation.push_back(round(s.elevation_deg, 1e-4));
    azimuth.push_back(round(s.azimuth_deg, 1e-4));
    directions.push_back({round(s.direction[0], 1e-6), round(s.direction[1], 1e-6), round(s.direction[2], 1e-6)});
  }
  nlohmann::json out = {
      {"date", effect.date},
      {"timeZone", effect.time_zone},
      {"latitude", effect.latitude},
      {"longitude", effect.longitude},
      {"northAzimuthDeg", effect.north_azimuth_deg},
      {"daylight", {round(schedule.daylight_begin_minutes, 1e-3), round(schedule.daylight_end_minutes, 1e-3)}},
      {"frame", "model, +z up, true north at northAzimuthDeg clockwise from +y"},
      {"times", times},
      {"minutes", minutes},
      {"elevationDeg", elevation},
      {"azimuthDeg", azimuth},
      {"directions", directions}};
  if (effect.start_time) out["startTime"] = *effect.start_time;
  if (effect.end_time) out["endTime"] = *effect.end_time;
  return out;
}

}  // namespace patina::bake::sun
