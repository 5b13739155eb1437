// Captured sky probes (thesis §5.5.2: the Parthenon's skies were HDR light probes, one per time
// step, reduced to SH "lapse attributes"): an HDR latitude-longitude image read through
// OpenImageIO (OpenEXR, Radiance HDR, any float format it reads), validated, its sun disc
// separated as a directional light, the rest projected onto the order-2 SH basis of the `sh`
// attribute (lighting/spherical_harmonics.h, the same basis and normalisation as
// sky_model.h's projectHemisphere) with exact per-row solid-angle weights.
//
// Probe frame (docs: protocol/README.md "sky", bake-worker/src/sun/README.md): an equirectangular
// W x H image, W = 2H, top row first. Row r spans the polar angle theta in [r, r+1] * pi / H
// (top row at the zenith, bottom row at the nadir). Column c spans the compass azimuth
// A in [c, c+1] * 360 / W - 180 degrees: the centre column (A = 0, between columns W/2 - 1 and
// W/2) looks true north, azimuth increases eastward to the right (A = 90 at u = 3/4 of the
// width). In the model frame (+z up, true north `north_azimuth_deg` clockwise from +y, the
// sun's frame of protocol/README.md "sunmask") the direction of (theta, A) is
// (sin(A+N) sin theta, cos(A+N) sin theta, cos theta). The whole sphere is projected: the
// lower half is the ground as captured.
//
// Sun separation: the brightest pixel's 4-connected region of pixels whose luminance exceeds
// `sun_threshold` x the probe's median luminance (azimuth wraps) is the sun when its solid
// angle is at most `max_sun_solid_angle` (or a 3 x 3 block of the peak's pixels, for coarse
// probes) — a broad bright lobe is sky, not sun. Its direction is the luminance- and
// solid-angle-weighted centroid on the sphere; its irradiance sum (L - L_sky) dw over the
// region, with L_sky the mean radiance of the pixels bordering the region, which then replaces
// the region before the projection, so the disc neither smears into nor rings in the SH.
#pragma once

#include <array>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "patina/protocol/status.h"
#include "patina/skyprobe/probe_image.h"

namespace patina::bake::sun {

// The file reader is shared with the server (skyprobe/: it validates an upload when it arrives).
using skyprobe::ProbeImage;
using skyprobe::readProbeImage;

struct ProbeOptions {
  double north_azimuth_deg = 0;         // the scene's sun.northAzimuthDeg
  double sun_threshold = 100;           // x the median luminance
  double max_sun_solid_angle = 2.0e-3;  // sr; ~30 solar discs (a 1.45 deg radius cap)
};

struct ProbeProjection {
  // L_j = sum over pixels of L Y_j(w) dw (sun removed), probe radiance units, basis order
  // [Y00, Y1-1, Y10, Y11, Y2-2, Y2-1, Y20, Y21, Y22].
  std::array<std::array<double, 3>, 9> sh{};
  bool has_sun = false;
  std::array<double, 3> sun_direction{0, 0, 1};   // unit, model frame
  std::array<double, 3> sun_irradiance{0, 0, 0};  // probe radiance units x sr, facing the sun
  double sun_solid_angle = 0;                     // sr of the replaced region
  int sun_pixels = 0;
  double peak_over_median = 0;  // the brightest pixel's luminance / the median
  std::string sun_note;         // why no sun was separated, when has_sun is false
};

// The model-frame unit direction of image coordinates (u, v) in [0, 1] x [0, 1] (u right, v
// down from the top edge): the probe frame above.
std::array<double, 3> probeDirection(double u, double v, double north_azimuth_deg);

ProbeProjection projectProbe(const ProbeImage& probe, const ProbeOptions& options = {});

// readProbeImage then projectProbe.
protocol::StatusOr<ProbeProjection> loadSkyProbe(const std::filesystem::path& file, const ProbeOptions& options = {});

}  // namespace patina::bake::sun
