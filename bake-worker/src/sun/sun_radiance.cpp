// Based on: Kasten & Young 1989 (relative air mass); Preetham, Shirley & Smits 1999 appendix A.1
// (Rayleigh, Angstrom aerosol from turbidity, ozone transmittance; extraterrestrial solar
// radiance); Iqbal 1983 p. 127 (ozone absorption coefficients); CIE 015:2004 (CIE 1931 2-degree
// observer); IEC 61966-2-1 (XYZ -> linear sRGB). See sun_radiance.h for the model.
#include "sun/sun_radiance.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>
#include <stdexcept>
#include <string>

#include "sun/sky_model.h"

namespace patina::bake::sun {
namespace {

constexpr double kFirstNm = 380.0;
constexpr double kStepNm = 10.0;
constexpr int kSamples = 38;  // 380 ... 750 nm

// Solar spectral radiance outside the atmosphere, W m^-2 sr^-1 nm^-1, 380 ... 750 nm (Preetham
// et al. 1999 reference implementation).
constexpr double kSolarRadiance[kSamples] = {
    16559.0, 16233.7, 21127.5, 25888.2, 25829.1, 24232.3, 26760.5, 29658.3, 30545.4, 30057.5, 30663.7, 28830.4, 28712.1,
    27825.0, 27100.6, 27233.6, 26361.3, 25503.8, 25060.2, 25311.6, 25355.9, 25134.2, 24631.5, 24173.2, 23685.3, 23212.1,
    22827.7, 22339.8, 21970.2, 21526.7, 21097.9, 20728.3, 20240.4, 19870.8, 19427.2, 19072.4, 18628.9, 18259.2};

// CIE 1931 2-degree colour matching functions x-bar, y-bar, z-bar at 380 ... 750 nm (CIE 015).
constexpr double kCmf[kSamples][3] = {
    {0.001368, 0.000039, 0.006450}, {0.004243, 0.000120, 0.020050}, {0.014310, 0.000396, 0.067850},
    {0.043510, 0.001210, 0.207400}, {0.134380, 0.004000, 0.645600}, {0.283900, 0.011600, 1.385600},
    {0.348280, 0.023000, 1.747060}, {0.336200, 0.038000, 1.772110}, {0.290800, 0.060000, 1.669200},
    {0.195360, 0.090980, 1.287640}, {0.095640, 0.139020, 0.812950}, {0.032010, 0.208020, 0.465180},
    {0.004900, 0.323000, 0.272000}, {0.009300, 0.503000, 0.158200}, {0.063270, 0.710000, 0.078250},
    {0.165500, 0.862000, 0.042160}, {0.290400, 0.954000, 0.020300}, {0.433450, 0.994950, 0.008750},
    {0.594500, 0.995000, 0.003900}, {0.762100, 0.952000, 0.002100}, {0.916300, 0.870000, 0.001650},
    {1.026300, 0.757000, 0.001100}, {1.062200, 0.631000, 0.000800}, {1.002600, 0.503000, 0.000340},
    {0.854450, 0.381000, 0.000190}, {0.642400, 0.265000, 0.000050}, {0.447900, 0.175000, 0.000020},
    {0.283500, 0.107000, 0.000000}, {0.164900, 0.061000, 0.000000}, {0.087400, 0.032000, 0.000000},
    {0.046770, 0.017000, 0.000000}, {0.022700, 0.008210, 0.000000}, {0.011359, 0.004102, 0.000000},
    {0.005790, 0.002091, 0.000000}, {0.002899, 0.001047, 0.000000}, {0.001440, 0.000520, 0.000000},
    {0.000690, 0.000249, 0.000000}, {0.000332, 0.000120, 0.000000}};

// Ozone absorption coefficient k_o (cm^-1) against wavelength (nm), Iqbal 1983 p. 127 as listed
// by Preetham et al. 1999 (zero between 355 and 445 nm).
constexpr double kOzoneNm[] = {300, 305, 310, 315, 320, 325, 330, 335, 340, 345, 350, 355, 445, 450, 455, 460,
                               465, 470, 475, 480, 485, 490, 495, 500, 505, 510, 515, 520, 525, 530, 535, 540,
                               545, 550, 555, 560, 565, 570, 575, 580, 585, 590, 595, 600, 605, 610, 620, 630,
                               640, 650, 660, 670, 680, 690, 700, 710, 720, 730, 740, 750, 760, 770, 780, 790};
constexpr double kOzoneK[] = {10.0,  4.8,   2.7,   1.35,  0.8,   0.38,  0.16,  0.075, 0.04,  0.019, 0.007, 0.0,   0.003,
                              0.003, 0.004, 0.006, 0.008, 0.009, 0.012, 0.014, 0.017, 0.021, 0.025, 0.03,  0.035, 0.04,
                              0.045, 0.048, 0.057, 0.063, 0.07,  0.075, 0.08,  0.085, 0.095, 0.103, 0.11,  0.12,  0.122,
                              0.12,  0.118, 0.115, 0.12,  0.125, 0.13,  0.12,  0.105, 0.09,  0.079, 0.067, 0.057, 0.048,
                              0.036, 0.028, 0.023, 0.018, 0.014, 0.011, 0.01,  0.009, 0.007, 0.004, 0.0,   0.0};
static_assert(std::size(kOzoneNm) == std::size(kOzoneK));

constexpr double kOzoneColumnCm = 0.35;
constexpr double kAngstromAlpha = 1.3;
constexpr double kLuminousEfficacy = 683.0;  // lm/W
constexpr double kSunAngularRadiusDeg = 0.2666;

double ozoneCoefficient(double nm) {
  const auto* hi = std::upper_bound(std::begin(kOzoneNm), std::end(kOzoneNm), nm);
  if (hi == std::begin(kOzoneNm) || hi == std::end(kOzoneNm)) return 0.0;
  const auto i = std::size_t(hi - std::begin(kOzoneNm));
  const double t = (nm - kOzoneNm[i - 1]) / (kOzoneNm[i] - kOzoneNm[i - 1]);
  return kOzoneK[i - 1] + t * (kOzoneK[i] - kOzoneK[i - 1]);
}

double sunSolidAngle() {
  return 2.0 * std::numbers::pi * (1.0 - std::cos(kSunAngularRadiusDeg * std::numbers::pi / 180.0));
}

}  // namespace

double relativeAirMass(double apparent_elevation_deg) {
  if (!(apparent_elevation_deg > 0.0 && apparent_elevation_deg <= 90.0)) {
    throw std::invalid_argument("relativeAirMass: apparent elevation " + std::to_string(apparent_elevation_deg) +
                                " deg is outside (0, 90]");
  }
  const double z = 90.0 - apparent_elevation_deg;
  return 1.0 / (std::cos(z * std::numbers::pi / 180.0) + 0.50572 * std::pow(96.07995 - z, -1.6364));
}

double clearSkyTransmittance(double wavelength_nm, double air_mass, double turbidity) {
  const double um = wavelength_nm / 1000.0;
  const double beta = std::max(0.0, 0.04608 * turbidity - 0.04586);
  const double rayleigh = 0.008735 * std::pow(um, -4.08);
  const double aerosol = beta * std::pow(um, -kAngstromAlpha);
  const double ozone = ozoneCoefficient(wavelength_nm) * kOzoneColumnCm;
  return std::exp(-(rayleigh + aerosol + ozone) * air_mass);
}

DirectSun directSunAtAirMass(double air_mass, double turbidity) {
  const double omega = sunSolidAngle();
  double xyz[3] = {0, 0, 0};
  for (int i = 0; i < kSamples; ++i) {
    const double nm = kFirstNm + kStepNm * i;
    // W m^-2 in this 10 nm band on a surface facing the sun.
    const double band = kSolarRadiance[i] * omega * clearSkyTransmittance(nm, air_mass, turbidity) * kStepNm;
    for (int c = 0; c < 3; ++c) xyz[c] += band * kCmf[i][c];
  }
  for (double& v : xyz) v *= kLuminousEfficacy / 1000.0;  // klx
  DirectSun out;
  out.up = true;
  out.air_mass = air_mass;
  out.illuminance = xyz[1];
  const SunRgb clamped = xyzToLinearSrgb(xyz[0], xyz[1], xyz[2]);
  const double luminance = 0.2126 * clamped[0] + 0.7152 * clamped[1] + 0.0722 * clamped[2];
  const double scale = luminance > 0.0 ? out.illuminance / luminance : 0.0;
  for (int c = 0; c < 3; ++c) out.irradiance[std::size_t(c)] = clamped[std::size_t(c)] * scale;
  return out;
}

DirectSun directSun(double apparent_elevation_deg, double turbidity) {
  if (!(apparent_elevation_deg > 0.0)) return {};
  return directSunAtAirMass(relativeAirMass(std::min(apparent_elevation_deg, 90.0)), turbidity);
}

}  // namespace patina::bake::sun
