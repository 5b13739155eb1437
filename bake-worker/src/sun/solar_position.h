// Solar position for the sun-shadow and sky bakes (thesis ch. 5: the sun's direction at each
// time step of the day). Implemented from the published low-precision formulas, not from NREL
// SPA code (whose licence forbids redistribution):
//   Meeus, "Astronomical Algorithms", 2nd ed. (1998): ch. 7 (Julian day), ch. 12 (sidereal time),
//   ch. 13 (horizontal coordinates), ch. 16 (refraction, Saemundsson), ch. 22 (nutation, the
//   two-term approximation), ch. 25 (solar coordinates, "lower accuracy");
//   NOAA Global Monitoring Laboratory solar calculator (the same Meeus ch. 25 series).
// Accuracy (BAKE-NOTES "Sun position"): about 0.01-0.02 deg against SPA over 2000-2100 for
// |latitude| <= 66 deg; the tests check the SPA 2003-10-17 vector and two geometric vectors.
//
// Angles are degrees. Azimuth is measured from true north, eastward (clockwise seen from above):
// 0 north, 90 east, 180 south, 270 west. Zenith = 90 - elevation.
#pragma once

#include <array>

namespace patina::bake::sun {

// Julian day (UT) of a Gregorian calendar date at `hours_ut` hours after 0h UT (Meeus 7.1; the
// Gregorian correction is applied for every date, proleptically before 1582).
double julianDay(int year, int month, int day, double hours_ut);

struct Atmosphere {
  double pressure_mbar = 1010.0;  // station pressure
  double temperature_c = 10.0;    // air temperature
};

struct SolarPosition {
  double zenith_deg = 0;           // topocentric, refraction applied when requested
  double azimuth_deg = 0;          // from north, eastward, [0, 360)
  double elevation_deg = 0;        // 90 - zenith_deg
  double declination_deg = 0;      // apparent geocentric declination
  double right_ascension_deg = 0;  // apparent geocentric right ascension, [0, 360)
  double hour_angle_deg = 0;       // local hour angle, [0, 360)
};

struct SolarOptions {
  double delta_t_seconds = 69.0;  // TT - UT (the solar coordinates run on TT)
  bool refraction = true;         // apparent (refracted) elevation, with `atmosphere`
  Atmosphere atmosphere;
};

// The sun as seen from latitude/longitude (degrees, east positive) at Julian day `jd_ut`.
// Valid input: finite numbers, |latitude| <= 90. Near the poles the azimuth is still defined
// (atan2), at the exact pole it is the longitude-dependent limit.
SolarPosition solarPosition(double jd_ut, double latitude_deg, double longitude_deg, const SolarOptions& options = {});

// Atmospheric refraction (degrees) to add to a geometric elevation `elevation_deg` (Meeus 16.4,
// Saemundsson, scaled by pressure and temperature). 0 below -1 deg, where the sun is down anyway.
double refractionDeg(double elevation_deg, const Atmosphere& atmosphere);

// Unit direction towards the sun in the model frame: +z up, and true north lying at
// `north_azimuth_deg` clockwise (seen from +z) from the model's +y axis (0: +y is north and +x
// east; 90: +x is north). The scene's `sun.northAzimuthDeg` (protocol/README.md "sunmask").
std::array<double, 3> sunDirectionInModel(double elevation_deg, double azimuth_deg, double north_azimuth_deg);

}  // namespace patina::bake::sun
