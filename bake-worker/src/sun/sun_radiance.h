// The direct sun of each time step (thesis ch. 5: the day's light changes in strength and colour;
// a constant white sun makes dawn look like noon): the extraterrestrial solar spectrum attenuated
// along the slant path through a clear atmosphere, integrated against the CIE 1931 observer and
// expressed as linear sRGB irradiance on a surface facing the sun, plus its illuminance.
//
// Model (all spectral quantities sampled at 380, 390, ..., 750 nm, the range of the spectrum):
// - Relative optical air mass m of the apparent (refracted) solar elevation: Kasten & Young
//   1989, "Revised optical air mass tables and approximation formula", Applied Optics 28(22)
//   4735, m = 1 / (cos z + 0.50572 (96.07995 - z)^-1.6364), z the apparent zenith angle in
//   degrees (sea level; no pressure correction).
// - Spectral transmittance, Preetham, Shirley & Smits 1999, "A practical analytic model for
//   daylight", appendix A.1 (after Iqbal 1983, "An Introduction to Solar Radiation", ch. 6),
//   lambda in micrometres:
//     Rayleigh  tau_R = exp(-0.008735 lambda^-4.08 m)
//     aerosol   tau_a = exp(-beta lambda^-alpha m), Angstrom alpha = 1.3,
//               beta = 0.04608 T - 0.04586 for turbidity T
//     ozone     tau_o = exp(-k_o(lambda) l m), l = 0.35 cm, k_o from Iqbal 1983 p. 127 (linear
//               interpolation of the tabulated coefficients, cm^-1)
//   Mixed-gas (O2 759-771 nm) and water-vapour (>= 690 nm) bands are left out: the CIE y-bar
//   there is below 0.01 and they change the illuminance by less than 0.1 % (water vapour
//   w = 2 cm: 0.002 % at the zenith, 0.06 % at 3 deg elevation).
// - Extraterrestrial spectrum: the solar spectral radiance outside the atmosphere tabulated at
//   10 nm from 380 to 750 nm in the reference implementation of Preetham et al. 1999 (B. Smits,
//   1999, W m^-2 sr^-1 nm^-1), times the solid angle of the solar disc (mean angular radius
//   0.2666 deg) at the mean Earth-Sun distance (the +-3.4 % annual variation is not applied):
//   128.0 klx outside the atmosphere, against published luminous solar constants of 127.5
//   (IES) to 133.8 klx (Darula, Kittler & Gueymard 2005).
// - Colour: CIE 1931 2-degree standard colorimetric observer (CIE 015:2004, every second
//   sample of the 5 nm table), Km = 683 lm/W, XYZ -> linear sRGB (IEC 61966-2-1, Rec. 709 primaries, D65),
//   negative channels clamped to 0 and the triple scaled so that its Rec. 709 luminance
//   (0.2126 R + 0.7152 G + 0.0722 B) equals the illuminance.
#pragma once

#include <array>

namespace patina::bake::sun {

using SunRgb = std::array<double, 3>;

// Kasten & Young 1989 relative air mass for an apparent (refracted) solar elevation in degrees.
// Defined for elevation_deg in (0, 90]: 1 at the zenith, ~37.9 at the horizon. Throws
// std::invalid_argument outside that range.
double relativeAirMass(double apparent_elevation_deg);

// Product of the Rayleigh, aerosol and ozone transmittances above at `wavelength_nm` for
// relative air mass `air_mass` (>= 0) and turbidity T (the Angstrom beta of T is clamped at 0).
double clearSkyTransmittance(double wavelength_nm, double air_mass, double turbidity);

struct DirectSun {
  bool up = false;             // apparent elevation > 0
  SunRgb irradiance{0, 0, 0};  // linear sRGB, klx, on a surface facing the sun
  double illuminance = 0;      // klx, = Rec. 709 luminance of `irradiance`
  double air_mass = 0;         // relative air mass (meaningless when !up)
};

// The direct sun through a clear atmosphere of turbidity T at relative air mass `air_mass`
// (0: outside the atmosphere). `up` is set.
DirectSun directSunAtAirMass(double air_mass, double turbidity);

// The direct sun at apparent elevation `apparent_elevation_deg` (degrees). At or below the
// horizon: up false, irradiance 0, illuminance 0.
DirectSun directSun(double apparent_elevation_deg, double turbidity);

}  // namespace patina::bake::sun
