// Sky probes (sun/sky_probe.h) from synthetic latitude-longitude files written with OpenImageIO:
// SH of a constant, a linear gradient and a smooth lobe against their closed forms (to 1e-3),
// the probe frame (top = zenith, centre column = north, east to the right, northAzimuthDeg),
// a sun disc separated (direction within 0.5 deg, irradiance, the SH as without it), and bad
// files refused with a message naming the file and the reason.
#include <gtest/gtest.h>
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "sun/sky_probe.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using Rgb = std::array<double, 3>;
using Dir = std::array<double, 3>;
constexpr double kPi = std::numbers::pi;

double dot(const Dir& a, const Dir& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

class SkyProbeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_probe_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes a W x W/2 probe of `channels` channels whose pixel (c, r) holds `radiance(u, v)` at
  // its centre, or the mean of `samples` x `samples` points inside it.
  fs::path write(const std::string& name, int width, const std::function<Rgb(double, double)>& radiance,
                 int channels = 3, int samples = 1, const OIIO::TypeDesc& format = OIIO::TypeDesc::FLOAT) {
    const int height = width / 2;
    std::vector<float> pixels(std::size_t(width) * std::size_t(height) * std::size_t(channels));
    for (int r = 0; r < height; ++r)
      for (int c = 0; c < width; ++c) {
        Rgb sum{0, 0, 0};
        for (int i = 0; i < samples; ++i)
          for (int j = 0; j < samples; ++j) {
            const Rgb l = radiance((c + (i + 0.5) / samples) / width, (r + (j + 0.5) / samples) / height);
            for (int k = 0; k < 3; ++k) sum[std::size_t(k)] += l[std::size_t(k)] / (samples * samples);
          }
        for (int k = 0; k < channels; ++k)
          pixels[(std::size_t(r) * std::size_t(width) + std::size_t(c)) * std::size_t(channels) + std::size_t(k)] =
              float(sum[std::size_t(std::min(k, 2))]);
      }
    fs::path path = dir_ / name;
    auto out = OIIO::ImageOutput::create(path.string());
    EXPECT_TRUE(out) << OIIO::geterror();
    OIIO::ImageSpec spec(width, height, channels, format);
    EXPECT_TRUE(out->open(path.string(), spec)) << out->geterror();
    EXPECT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data())) << out->geterror();
    EXPECT_TRUE(out->close());
    return path;
  }

  sun::ProbeProjection load(const fs::path& path, const sun::ProbeOptions& options = {}) {
    auto p = sun::loadSkyProbe(path, options);
    EXPECT_TRUE(p.isOk()) << p.status().message();
    return p.isOk() ? *p : sun::ProbeProjection{};
  }

  std::string error(const fs::path& path) {
    auto p = sun::loadSkyProbe(path);
    EXPECT_FALSE(p.isOk());
    if (p.isOk()) return "";
    EXPECT_NE(p.status().message().find(path.string()), std::string::npos) << p.status().message();
    return p.status().message();
  }

  fs::path dir_;
};

// Real SH basis (lighting/spherical_harmonics.h) at a unit direction.
std::array<double, 9> basis(const Dir& d) {
  const double x = d[0], y = d[1], z = d[2];
  return {0.282095,
          0.488603 * y,
          0.488603 * z,
          0.488603 * x,
          1.092548 * x * y,
          1.092548 * y * z,
          0.315392 * (3 * z * z - 1),
          1.092548 * x * z,
          0.546274 * (x * x - y * y)};
}

void expectSh(const sun::ProbeProjection& p, const std::array<double, 9>& want, double tolerance,
              const std::string& what) {
  for (int j = 0; j < 9; ++j)
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(p.sh[std::size_t(j)][std::size_t(c)], want[std::size_t(j)], tolerance)
          << what << " coefficient " << j << " channel " << c;
}

TEST_F(SkyProbeTest, constantProbeIsL00Only) {
  // Radiance .hdr (RGBE: 1.5 is exact) and a one-channel (grey) OpenEXR.
  const auto rgbe = write("constant.hdr", 512, [](double, double) { return Rgb{1.5, 1.5, 1.5}; });
  const auto grey = write(
      "grey.exr", 512,
      [](double, double) {
        return Rgb{1.5, 1.5, 1.5};
      },
      1);
  for (const auto& path : {rgbe, grey}) {
    const sun::ProbeProjection p = load(path);
    expectSh(p, {1.5 * 2 * std::sqrt(kPi), 0, 0, 0, 0, 0, 0, 0, 0}, 1e-4, path.string());
    EXPECT_FALSE(p.has_sun) << p.sun_note;
  }
}

TEST_F(SkyProbeTest, linearGradientHasTheClosedFormBands01) {
  // L = a + b (d.w): L00 = 2 sqrt(pi) a, L1m = sqrt(4 pi / 3) b Y1m-direction (Funk-Hecke),
  // band 2 zero. Once with the gradient up (+z), once tilted and with north rotated.
  const double a = 1.0, b = 0.6;
  for (const double north : {0.0, 30.0}) {
    const double n = std::sqrt(0.09 + 0.25 + 0.64);
    const Dir d = north == 0.0 ? Dir{0, 0, 1} : Dir{0.3 / n, -0.5 / n, 0.8 / n};
    const auto path = write("gradient.exr", 512, [&](double u, double v) {
      const double l = a + b * dot(d, sun::probeDirection(u, v, north));
      return Rgb{l, l, l};
    });
    sun::ProbeOptions options;
    options.north_azimuth_deg = north;
    const sun::ProbeProjection p = load(path, options);
    const double k = std::sqrt(4 * kPi / 3) * b;
    expectSh(p, {2 * std::sqrt(kPi) * a, k * d[1], k * d[2], k * d[0], 0, 0, 0, 0, 0}, 1e-3,
             "north " + std::to_string(north));
  }
}

TEST_F(SkyProbeTest, smoothLobeHasTheFunkHeckeCoefficients) {
  // L = exp(kappa (d.w - 1)): L_lm = 2 pi (int_-1^1 f P_l) Y_lm(d), with
  // I0 = (1 - e^-2k)/k, I1 = 1/k - 1/k^2 + e^-2k (1/k + 1/k^2), I2 = 1/k - 2/k^2 + 2/k^3 -
  // e^-2k (1/k + 2/k^2 + 2/k^3) the moments of t^n f(t), P2 = (3t^2 - 1)/2. Coloured: the
  // channels scale by (1, 0.8, 0.5).
  const double kappa = 3.0, e = std::exp(-2 * kappa);
  const double i0 = (1 - e) / kappa;
  const double i1 = 1 / kappa - 1 / (kappa * kappa) + e * (1 / kappa + 1 / (kappa * kappa));
  const double i2 = 1 / kappa - 2 / (kappa * kappa) + 2 / (kappa * kappa * kappa) -
                    e * (1 / kappa + 2 / (kappa * kappa) + 2 / (kappa * kappa * kappa));
  const double lambda[3] = {2 * kPi * i0, 2 * kPi * i1, 2 * kPi * (3 * i2 - i0) / 2};
  const double n = std::sqrt(0.04 + 0.49 + 0.36);
  const Dir d{-0.2 / n, 0.7 / n, 0.6 / n};
  const double north = 75.0;
  const Rgb tint{1.0, 0.8, 0.5};
  const auto path = write("lobe.exr", 512, [&](double u, double v) {
    const double l = std::exp(kappa * (dot(d, sun::probeDirection(u, v, north)) - 1));
    return Rgb{l * tint[0], l * tint[1], l * tint[2]};
  });
  sun::ProbeOptions options;
  options.north_azimuth_deg = north;
  // A low threshold (peak / median is ~20 here) so that the lobe is a candidate: its region
  // spans steradians, so it stays sky, not a sun.
  options.sun_threshold = 5;
  const sun::ProbeProjection p = load(path, options);
  EXPECT_FALSE(p.has_sun);
  EXPECT_NE(p.sun_note.find("kept as sky"), std::string::npos) << p.sun_note;
  const std::array<double, 9> y = basis(d);
  for (int j = 0; j < 9; ++j) {
    const int band = j == 0 ? 0 : (j < 4 ? 1 : 2);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(p.sh[std::size_t(j)][std::size_t(c)], lambda[band] * y[std::size_t(j)] * tint[std::size_t(c)], 1e-3)
          << "coefficient " << j << " channel " << c;
  }
}

TEST_F(SkyProbeTest, frameIsZenithTopNorthCentreEastRight) {
  // A small bright patch: at the centre column on the horizon (north), then three quarters
  // across (east); with northAzimuthDeg 90 north is the model's +x.
  auto patch = [&](double pu, double pv) {
    return write("patch.exr", 256, [=](double u, double v) {
      const bool in = std::abs(u - pu) < 0.004 && std::abs(v - pv) < 0.008;
      return in ? Rgb{1000, 1000, 1000} : Rgb{1, 1, 1};
    });
  };
  struct Case {
    double u, v, north;
    Dir want;
  };
  for (const Case& k : {Case{0.5, 0.5, 0, {0, 1, 0}}, Case{0.75, 0.5, 0, {1, 0, 0}}, Case{0.5, 0.5, 90, {1, 0, 0}},
                        Case{0.25, 0.5, 90, {0, 1, 0}}, Case{0.5, 0.25, 0, {0, std::sqrt(0.5), std::sqrt(0.5)}}}) {
    sun::ProbeOptions options;
    options.north_azimuth_deg = k.north;
    const sun::ProbeProjection p = load(patch(k.u, k.v), options);
    ASSERT_TRUE(p.has_sun) << p.sun_note;
    EXPECT_GT(dot(p.sun_direction, k.want), std::cos(1.5 * kPi / 180)) << k.u << " " << k.v << " " << k.north;
  }
  // The top rows bright: the zenith is +z (L10 > 0).
  const sun::ProbeProjection top = load(write("top.exr", 256, [](double, double v) {
    return v < 0.25 ? Rgb{2, 2, 2} : Rgb{1, 1, 1};
  }));
  EXPECT_GT(top.sh[2][0], 0.5);
}

TEST_F(SkyProbeTest, sunDiscIsSeparatedAndItsDirectionRecovered) {
  // A sky gradient plus a 0.6-deg-radius disc 2e4 times brighter, antialiased (4 x 4 samples per
  // pixel), at several places, one across the image's left/right seam (azimuth wraps).
  const double disc = 0.6 * kPi / 180;
  const double sun_radiance = 2.0e4;
  auto sky = [](const Dir& w) { return Rgb{0.6 + 0.3 * w[2], 0.7 + 0.3 * w[2], 1.0 + 0.4 * w[2]}; };
  struct Case {
    double elevation, azimuth, north;
  };
  for (const Case& k : {Case{35, 200, 15}, Case{8, 180, 0}, Case{70, 95, 300}}) {
    const double e = k.elevation * kPi / 180, a = (k.azimuth + k.north) * kPi / 180;
    const Dir s{std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e)};
    auto with_sun = [&](double u, double v) {
      const Dir w = sun::probeDirection(u, v, k.north);
      Rgb l = sky(w);
      if (dot(w, s) > std::cos(disc))
        for (double& c : l) c += sun_radiance;
      return l;
    };
    auto without_sun = [&](double u, double v) { return sky(sun::probeDirection(u, v, k.north)); };
    sun::ProbeOptions options;
    options.north_azimuth_deg = k.north;
    const sun::ProbeProjection p = load(write("sun.exr", 1024, with_sun, 3, 4), options);
    const sun::ProbeProjection clean = load(write("clean.exr", 1024, without_sun), options);
    const std::string what = "elevation " + std::to_string(k.elevation) + " azimuth " + std::to_string(k.azimuth);
    ASSERT_TRUE(p.has_sun) << what << ": " << p.sun_note;
    EXPECT_FALSE(clean.has_sun) << what;
    const double error_deg = std::acos(std::min(1.0, dot(p.sun_direction, s))) * 180 / kPi;
    EXPECT_LT(error_deg, 0.5) << what;
    // Irradiance: L_sun x the disc's solid angle 2 pi (1 - cos r), within the antialiasing error
    // (coverage in 1/16 steps over the ~20 rim pixels of a ~40-pixel disc: up to ~2 %).
    const double want = sun_radiance * 2 * kPi * (1 - std::cos(disc));
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(p.sun_irradiance[std::size_t(c)], want, 0.03 * want) << what;
    // What is left projects like the sky alone: the disc neither smears nor rings in the SH
    // (it alone would add want * Y00 = 0.03 to L00 and up to 0.05 to the others).
    for (int j = 0; j < 9; ++j)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(p.sh[std::size_t(j)][std::size_t(c)], clean.sh[std::size_t(j)][std::size_t(c)], 1e-3)
            << what << " coefficient " << j;
  }
}

TEST_F(SkyProbeTest, badProbesAreRefusedNamingTheFileAndWhy) {
  auto nan_at = [](double u, double v) {
    return (int(u * 64) == 5 && int(v * 32) == 3) ? Rgb{1, std::nan(""), 1} : Rgb{1, 1, 1};
  };
  EXPECT_NE(error(write("nan.exr", 64, nan_at)).find("pixel (5, 3) channel 1 is NaN"), std::string::npos);
  auto negative_at = [](double u, double v) {
    return (int(u * 64) == 60 && int(v * 32) == 31) ? Rgb{1, 1, -0.25} : Rgb{1, 1, 1};
  };
  EXPECT_NE(error(write("negative.exr", 64, negative_at)).find("pixel (60, 31) channel 2 is negative (-0.25)"),
            std::string::npos);
  auto infinite_at = [](double u, double v) { return u < 0.01 && v < 0.02 ? Rgb{INFINITY, 1, 1} : Rgb{1, 1, 1}; };
  EXPECT_NE(error(write("inf.exr", 64, infinite_at)).find("pixel (0, 0) channel 0 is infinite"), std::string::npos);

  // Wrong aspect: 64 x 48.
  {
    const fs::path path = dir_ / "aspect.exr";
    auto out = OIIO::ImageOutput::create(path.string());
    std::vector<float> pixels(64 * 48 * 3, 1.0f);
    ASSERT_TRUE(out->open(path.string(), OIIO::ImageSpec(64, 48, 3, OIIO::TypeDesc::FLOAT)));
    ASSERT_TRUE(out->write_image(OIIO::TypeDesc::FLOAT, pixels.data()));
    ASSERT_TRUE(out->close());
    EXPECT_NE(error(path).find("is 64x48; a latitude-longitude probe is twice as wide as it is high (2:1)"),
              std::string::npos);
  }
  EXPECT_NE(error(write(
                      "two.exr", 64,
                      [](double, double) {
                        return Rgb{1, 1, 1};
                      },
                      2))
                .find("2 channels"),
            std::string::npos);
  EXPECT_NE(error(write(
                      "ldr.png", 64,
                      [](double, double) {
                        return Rgb{0.5, 0.5, 0.5};
                      },
                      3, 1, OIIO::TypeDesc::UINT8))
                .find("a probe must be HDR"),
            std::string::npos);
  EXPECT_NE(error(write("tiny.exr", 8,
                        [](double, double) {
                          return Rgb{1, 1, 1};
                        }))
                .find("at least 16x8"),
            std::string::npos);
  {
    const fs::path path = dir_ / "text.exr";
    std::ofstream(path) << "not an image";
    const std::string message = error(path);
    EXPECT_NE(message.find("not a readable image"), std::string::npos) << message;
  }
  auto missing = sun::loadSkyProbe(dir_ / "missing.exr");
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(missing.status().message(), (dir_ / "missing.exr").string() + ": sky probe not found");
}

}  // namespace
}  // namespace patina::bake
