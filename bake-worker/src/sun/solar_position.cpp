// Based on: Meeus 1998 ch. 7, 12, 13, 16, 22, 25 (see solar_position.h); the NOAA solar
// calculator uses the same series. Everything in double; angles reduced before trigonometry.
#include "sun/solar_position.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace patina::bake::sun {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

double wrap360(double degrees) {
  double r = std::fmod(degrees, 360.0);
  if (r < 0) r += 360.0;
  return r;
}

}  // namespace

double julianDay(int year, int month, int day, double hours_ut) {
  // Meeus 7.1: January and February count as months 13 and 14 of the previous year.
  int y = year, m = month;
  if (m <= 2) {
    y -= 1;
    m += 12;
  }
  const int a = static_cast<int>(std::floor(y / 100.0));
  const int b = 2 - a + static_cast<int>(std::floor(a / 4.0));
  return std::floor(365.25 * (y + 4716)) + std::floor(30.6001 * (m + 1)) + day + b - 1524.5 + hours_ut / 24.0;
}

double refractionDeg(double elevation_deg, const Atmosphere& atmosphere) {
  if (elevation_deg < -1.0) return 0.0;
  // Meeus 16.4 (Saemundsson): R in arc minutes for a true (geometric) altitude h.
  const double h = elevation_deg;
  const double r_arcmin = 1.02 / std::tan((h + 10.3 / (h + 5.11)) * kDeg);
  return r_arcmin / 60.0 * (atmosphere.pressure_mbar / 1010.0) * (283.0 / (273.0 + atmosphere.temperature_c));
}

SolarPosition solarPosition(double jd_ut, double latitude_deg, double longitude_deg, const SolarOptions& options) {
  // Solar coordinates on dynamical time (Meeus ch. 25, lower accuracy).
  const double jde = jd_ut + options.delta_t_seconds / 86400.0;
  const double t = (jde - 2451545.0) / 36525.0;
  const double l0 = wrap360(280.46646 + t * (36000.76983 + t * 0.0003032));
  const double m = wrap360(357.52911 + t * (35999.05029 - t * 0.0001537));
  const double c = (1.914602 - t * (0.004817 + t * 0.000014)) * std::sin(m * kDeg) +
                   (0.019993 - t * 0.000101) * std::sin(2 * m * kDeg) + 0.000289 * std::sin(3 * m * kDeg);
  const double true_longitude = l0 + c;
  const double omega = wrap360(125.04 - 1934.136 * t);
  const double lambda = true_longitude - 0.00569 - 0.00478 * std::sin(omega * kDeg);
  const double eps0 = 23.0 + (26.0 + (21.448 - t * (46.8150 + t * (0.00059 - t * 0.001813))) / 60.0) / 60.0;
  const double eps = eps0 + 0.00256 * std::cos(omega * kDeg);
  const double alpha =
      wrap360(std::atan2(std::cos(eps * kDeg) * std::sin(lambda * kDeg), std::cos(lambda * kDeg)) / kDeg);
  const double delta = std::asin(std::sin(eps * kDeg) * std::sin(lambda * kDeg)) / kDeg;

  // Apparent sidereal time at Greenwich on UT (Meeus 12.4 + nutation in right ascension, 22).
  const double tu = (jd_ut - 2451545.0) / 36525.0;
  const double theta0 =
      280.46061837 + 360.98564736629 * (jd_ut - 2451545.0) + tu * tu * (0.000387933 - tu / 38710000.0);
  const double l_sun = 280.4665 + 36000.7698 * t, l_moon = 218.3165 + 481267.8813 * t;
  const double delta_psi_arcsec = -17.20 * std::sin(omega * kDeg) - 1.32 * std::sin(2 * l_sun * kDeg) -
                                  0.23 * std::sin(2 * l_moon * kDeg) + 0.21 * std::sin(2 * omega * kDeg);
  const double theta = wrap360(theta0 + delta_psi_arcsec / 3600.0 * std::cos(eps * kDeg));
  const double hour_angle = wrap360(theta + longitude_deg - alpha);

  // Horizontal coordinates (Meeus 13.5, 13.6); azimuth turned from south-based to north-based.
  const double phi = latitude_deg * kDeg, h_rad = hour_angle * kDeg, d_rad = delta * kDeg;
  const double sin_alt = std::sin(phi) * std::sin(d_rad) + std::cos(phi) * std::cos(d_rad) * std::cos(h_rad);
  double elevation = std::asin(std::clamp(sin_alt, -1.0, 1.0)) / kDeg;
  const double azimuth_south =
      std::atan2(std::sin(h_rad), std::cos(h_rad) * std::sin(phi) - std::tan(d_rad) * std::cos(phi)) / kDeg;
  // Topocentric: the sun's horizontal parallax (8.794 arcsec at 1 AU) lowers it slightly.
  elevation -= 8.794 / 3600.0 * std::cos(elevation * kDeg);
  if (options.refraction) elevation += refractionDeg(elevation, options.atmosphere);

  SolarPosition out;
  out.elevation_deg = elevation;
  out.zenith_deg = 90.0 - elevation;
  out.azimuth_deg = wrap360(azimuth_south + 180.0);
  out.declination_deg = delta;
  out.right_ascension_deg = alpha;
  out.hour_angle_deg = hour_angle;
  return out;
}

std::array<double, 3> sunDirectionInModel(double elevation_deg, double azimuth_deg, double north_azimuth_deg) {
  // A direction at true azimuth A lies at A + north_azimuth clockwise from the model's +y.
  const double a = (azimuth_deg + north_azimuth_deg) * kDeg, e = elevation_deg * kDeg;
  return {std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e)};
}

}  // namespace patina::bake::sun
