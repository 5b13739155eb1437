// The time steps of a scene's day (thesis §5.4.1: "regularly sample the daytime", 92 steps from
// just after sunrise to just before sunset): which instants bit i of the `sunmask` attribute and
// step i of the index `sky` stand for, and where the sun is then, in the model frame.
//
// The day is the scene's `sun.date` in local standard time `sun.timeZone` (a fixed UTC offset:
// no daylight-saving rules are applied; give the offset in force on that date). Daylight is the
// interval from the first sunrise to the last sunset of that local day (apparent sun centre at
// elevation 0, standard refraction); `steps` instants sit at the centres of `steps` equal slices
// of it. When the sun is up all day (polar day) or never up (polar night) the interval is the
// whole local day [00:00, 24:00). A scene's `startTime`/`endTime` replace that interval (the
// steps then sample [start, end]; steps with the sun down are simply unlit).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "patina/protocol/scene.h"

namespace patina::bake::sun {

struct SunStep {
  double local_minutes = 0;                  // minutes after local midnight of sun.date, [0, 1440)
  double julian_day = 0;                     // the same instant, Julian day (UT)
  std::string local_time;                    // "YYYY-MM-DDTHH:MM:SS+HH:MM" (ISO 8601, rounded to the second)
  double elevation_deg = 0;                  // apparent (refracted)
  double azimuth_deg = 0;                    // true azimuth, from north, eastward
  std::array<double, 3> direction{0, 0, 1};  // unit, towards the sun, model frame (+z up)
  bool up = false;                           // elevation_deg > 0
};

struct SunSchedule {
  double daylight_begin_minutes = 0;   // local minutes; sunrise, or 0
  double daylight_end_minutes = 1440;  // local minutes; sunset, or 1440
  bool polar_day = false, polar_night = false;
  double interval_begin_minutes = 0;  // what the steps sample: daylight, or startTime..endTime
  double interval_end_minutes = 1440;
  std::vector<SunStep> steps;  // effect.steps entries
};

// Throws std::invalid_argument when effect.date / effect.time_zone do not parse (parseScene
// has validated them for any scene that reached a bake).
SunSchedule sunSchedule(const protocol::SunEffect& effect);

// The schedule as the index carries it: {"timeZone", "daylight": [begin, end] (local minutes),
// "frame", "times": [...], "minutes": [...], "elevationDeg": [...], "azimuthDeg": [...],
// "directions": [[x,y,z], ...]} (protocol/README.md "sunmask").
nlohmann::json scheduleToJson(const protocol::SunEffect& effect, const SunSchedule& schedule);

}  // namespace patina::bake::sun
