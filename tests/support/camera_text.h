// Camera registrations written in other tools' text formats, for tests that read them back
// (tests/unit/protocol/camera_test.cpp, tests/integration/color_integration_test.cpp): numbers
// printed with 17 significant digits, so a rig written and parsed again is the same rig.
#pragma once

#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "patina/protocol/camera.h"

namespace patina::testsupport {

inline std::string exactNumber(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// COLMAP writes world-to-camera quaternions (QW QX QY QZ); Shepperd's method, as COLMAP does.
inline std::array<double, 4> colmapQuaternion(const std::array<double, 9>& m) {
  const double tr = m[0] + m[4] + m[8];
  double w, x, y, z;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    w = s / 4, x = (m[7] - m[5]) / s, y = (m[2] - m[6]) / s, z = (m[3] - m[1]) / s;
  } else if (m[0] > m[4] && m[0] > m[8]) {
    const double s = std::sqrt(1.0 + m[0] - m[4] - m[8]) * 2;
    w = (m[7] - m[5]) / s, x = s / 4, y = (m[1] + m[3]) / s, z = (m[2] + m[6]) / s;
  } else if (m[4] > m[8]) {
    const double s = std::sqrt(1.0 + m[4] - m[0] - m[8]) * 2;
    w = (m[2] - m[6]) / s, x = (m[1] + m[3]) / s, y = s / 4, z = (m[5] + m[7]) / s;
  } else {
    const double s = std::sqrt(1.0 + m[8] - m[0] - m[4]) * 2;
    w = (m[3] - m[1]) / s, x = (m[2] + m[6]) / s, y = (m[5] + m[7]) / s, z = s / 4;
  }
  return {w, x, y, z};
}

struct ColmapText {
  std::string cameras, images;
};

// A COLMAP text model of `rig`, one OPENCV camera per image (fx fy cx cy k1 k2 p1 p2, p = 0: any
// Patina camera whose k3 is 0), empty POINTS2D lines.
inline ColmapText writeColmapOpenCv(const protocol::CameraRig& rig) {
  ColmapText out;
  out.cameras = "# CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  out.images = "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n# POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const protocol::Camera& c = rig.cameras[i];
    out.cameras += std::to_string(i + 1) + " OPENCV " + std::to_string(c.width) + " " + std::to_string(c.height) + " " +
                   exactNumber(c.fx) + " " + exactNumber(c.fy) + " " + exactNumber(c.cx) + " " + exactNumber(c.cy) +
                   " " + exactNumber(c.k1) + " " + exactNumber(c.k2) + " 0 0\n";
    const std::array<double, 4> q = colmapQuaternion(c.rotation);
    out.images += std::to_string(i + 1) + " " + exactNumber(q[0]) + " " + exactNumber(q[1]) + " " + exactNumber(q[2]) +
                  " " + exactNumber(q[3]) + " " + exactNumber(c.translation[0]) + " " + exactNumber(c.translation[1]) +
                  " " + exactNumber(c.translation[2]) + " " + std::to_string(i + 1) + " " + c.image + "\n\n";
  }
  return out;
}

struct BundlerText {
  std::string bundle, list;
};

// A Bundler v0.3 pair of `rig` (bundle.out + list.txt). Bundler's camera has square pixels, the
// principal point at the image centre and k1 k2 only, and looks down -z with y up: rows 2 and 3
// of R and t change sign (exactly). One 3D point follows the cameras, as Bundler writes them.
inline BundlerText writeBundler(const protocol::CameraRig& rig) {
  BundlerText out;
  out.bundle = "# Bundle file v0.3\n" + std::to_string(rig.cameras.size()) + " 1\n";
  for (const protocol::Camera& c : rig.cameras) {
    const auto& r = c.rotation;
    const auto& t = c.translation;
    out.bundle += exactNumber(c.fx) + " " + exactNumber(c.k1) + " " + exactNumber(c.k2) + "\n";
    out.bundle += exactNumber(r[0]) + " " + exactNumber(r[1]) + " " + exactNumber(r[2]) + "\n";
    out.bundle += exactNumber(-r[3]) + " " + exactNumber(-r[4]) + " " + exactNumber(-r[5]) + "\n";
    out.bundle += exactNumber(-r[6]) + " " + exactNumber(-r[7]) + " " + exactNumber(-r[8]) + "\n";
    out.bundle += exactNumber(t[0]) + " " + exactNumber(-t[1]) + " " + exactNumber(-t[2]) + "\n";
    out.list += c.image + " 0 " + exactNumber(c.fx) + "\n";
  }
  out.bundle += "0.1 0.2 0.3\n255 0 0\n1 0 12 3.5 -2.25\n";
  return out;
}

}  // namespace patina::testsupport
