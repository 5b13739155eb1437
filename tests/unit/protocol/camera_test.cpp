#include "patina/protocol/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "camera_text.h"
#include "test_files.h"

namespace patina::protocol {
namespace {

using testsupport::readFile;

using Mat3 = std::array<double, 9>;

// Rotation about unit axis (x, y, z) by angle a (Rodrigues), row-major.
Mat3 axisAngle(double x, double y, double z, double a) {
  double n = std::sqrt(x * x + y * y + z * z);
  x /= n, y /= n, z /= n;
  double c = std::cos(a), s = std::sin(a), t = 1 - c;
  return {c + x * x * t,     x * y * t - z * s, x * z * t + y * s, y * x * t + z * s, c + y * y * t,
          y * z * t - x * s, z * x * t - y * s, z * y * t + x * s, c + z * z * t};
}

// A rig of four cameras around the origin: distinct poses, square pixels, radial k1 k2 only and
// the principal point at the image centre, so that every format can express it exactly.
CameraRig referenceRig() {
  CameraRig rig;
  const double angles[4] = {0.0, 0.7, -1.9, 2.8};
  for (int i = 0; i < 4; ++i) {
    Camera c;
    c.image = "IMG_000" + std::to_string(i + 1) + ".jpg";
    c.width = 640 + 64 * i;
    c.height = 480;
    c.fx = c.fy = 800.25 + 10 * i;
    c.cx = c.width / 2.0;
    c.cy = c.height / 2.0;
    c.k1 = -0.05 + 0.01 * i;
    c.k2 = 0.003 * i;
    c.rotation = axisAngle(0.2 + i, 1.0, -0.3 * i, angles[i]);
    c.translation = {0.125 * i, -0.5, 4.0 + i};
    rig.cameras.push_back(c);
  }
  return rig;
}

std::string number(double v) { return testsupport::exactNumber(v); }
std::array<double, 4> quaternion(const Mat3& m) { return testsupport::colmapQuaternion(m); }

using testsupport::ColmapText;

ColmapText writeColmap(const CameraRig& rig) {
  ColmapText out;
  out.cameras = "# Camera list with one line of data per camera:\n"
                "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n# Number of cameras: 4\n";
  out.images = "# Image list with two lines of data per image:\n"
               "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
               "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& c = rig.cameras[i];
    out.cameras += std::to_string(i + 1) + " RADIAL " + std::to_string(c.width) + " " + std::to_string(c.height) + " " +
                   number(c.fx) + " " + number(c.cx) + " " + number(c.cy) + " " + number(c.k1) + " " + number(c.k2) +
                   "\n";
    auto q = quaternion(c.rotation);
    out.images += std::to_string(i + 1) + " " + number(q[0]) + " " + number(q[1]) + " " + number(q[2]) + " " +
                  number(q[3]) + " " + number(c.translation[0]) + " " + number(c.translation[1]) + " " +
                  number(c.translation[2]) + " " + std::to_string(i + 1) + " " + c.image + "\n";
    out.images += i % 2 ? "\n" : "320.5 240.5 -1 100.25 17.0 12\n";  // POINTS2D, maybe empty
  }
  return out;
}

struct BundlerText {
  std::string bundle, list;
};

BundlerText writeBundler(const CameraRig& rig) {
  BundlerText out;
  out.bundle = "# Bundle file v0.3\n" + std::to_string(rig.cameras.size()) + " 1\n";
  for (const Camera& c : rig.cameras) {
    const auto& r = c.rotation;
    const auto& t = c.translation;
    out.bundle += number(c.fx) + " " + number(c.k1) + " " + number(c.k2) + "\n";
    // Bundler's camera looks down -z with y up: rows 2 and 3 of R and t change sign.
    out.bundle += number(r[0]) + " " + number(r[1]) + " " + number(r[2]) + "\n";
    out.bundle += number(-r[3]) + " " + number(-r[4]) + " " + number(-r[5]) + "\n";
    out.bundle += number(-r[6]) + " " + number(-r[7]) + " " + number(-r[8]) + "\n";
    out.bundle += number(t[0]) + " " + number(-t[1]) + " " + number(-t[2]) + "\n";
    out.list += c.image + " 0 " + number(c.fx) + "\n";
  }
  out.bundle += "0.1 0.2 0.3\n255 0 0\n1 0 12 320.5 -240.25\n";  // one point, ignored
  return out;
}

ImageSizeLookup sizesOf(const CameraRig& rig) {
  std::map<std::string, std::array<int, 2>, std::less<>> sizes;
  for (const Camera& c : rig.cameras) sizes[c.image] = {c.width, c.height};
  return [sizes](std::string_view name) -> std::optional<std::array<int, 2>> {
    auto it = sizes.find(name);
    if (it == sizes.end()) return std::nullopt;
    return it->second;
  };
}

void expectSameRig(const CameraRig& a, const CameraRig& b, double tol) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (std::size_t i = 0; i < a.cameras.size(); ++i) {
    const Camera& x = a.cameras[i];
    const Camera& y = b.cameras[i];
    SCOPED_TRACE(x.image);
    EXPECT_EQ(x.image, y.image);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    EXPECT_NEAR(x.fx, y.fx, tol);
    EXPECT_NEAR(x.fy, y.fy, tol);
    EXPECT_NEAR(x.cx, y.cx, tol);
    EXPECT_NEAR(x.cy, y.cy, tol);
    EXPECT_NEAR(x.k1, y.k1, tol);
    EXPECT_NEAR(x.k2, y.k2, tol);
    EXPECT_NEAR(x.k3, y.k3, tol);
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(x.rotation[k], y.rotation[k], tol);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(x.translation[k], y.translation[k], tol);
  }
}

std::filesystem::path writeFile(const std::string& name, const std::string& text) {
  auto dir = std::filesystem::path(PATINA_BINARY_DIR) / "test-data" / "camera_test";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / name, std::ios::binary) << text;
  return dir / name;
}

TEST(Camera, threeFormatsOfTheSameRigAgreeTo1e9) {
  CameraRig rig = referenceRig();
  // Real files on disk, read back as an upload would be.
  auto json_path = writeFile("cameras.json", cameraRigToJson(rig).dump(2));
  ColmapText colmap = writeColmap(rig);
  auto cameras_txt = writeFile("cameras.txt", colmap.cameras);
  auto images_txt = writeFile("images.txt", colmap.images);
  BundlerText bundler = writeBundler(rig);
  auto bundle_out = writeFile("bundle.out", bundler.bundle);
  auto list_txt = writeFile("list.txt", bundler.list);

  StatusOr<CameraRig> from_json = parsePatinaCameras(readFile(json_path));
  ASSERT_TRUE(from_json.isOk()) << from_json.status().toString();
  StatusOr<CameraRig> from_colmap = parseColmapCameras(readFile(cameras_txt), readFile(images_txt));
  ASSERT_TRUE(from_colmap.isOk()) << from_colmap.status().toString();
  StatusOr<CameraRig> from_bundler = parseBundlerCameras(readFile(bundle_out), readFile(list_txt), sizesOf(rig));
  ASSERT_TRUE(from_bundler.isOk()) << from_bundler.status().toString();

  expectSameRig(*from_json, rig, 0.0);  // JSON round-trips doubles exactly
  expectSameRig(*from_colmap, *from_json, 1e-9);
  expectSameRig(*from_bundler, *from_json, 1e-9);
  expectSameRig(*from_bundler, *from_colmap, 1e-9);
}

// Bundler's own projection (bundler's README: p = -P / P.z, p' = f r(p) p, origin at the image
// centre, y up) must land on the pixel Camera::project computes from the imported camera.
TEST(Camera, bundlerImportProjectsLikeBundler) {
  CameraRig rig = referenceRig();
  BundlerText bundler = writeBundler(rig);
  StatusOr<CameraRig> imported = parseBundlerCameras(bundler.bundle, bundler.list, sizesOf(rig));
  ASSERT_TRUE(imported.isOk()) << imported.status().toString();
  const std::array<double, 3> points[3] = {{0, 0, 0}, {0.3, -0.2, 0.1}, {-0.4, 0.25, -0.3}};
  for (std::size_t i = 0; i < rig.cameras.size(); ++i) {
    const Camera& c = rig.cameras[i];
    for (const auto& point : points) {
      // Bundler camera: R_b = diag(1,-1,-1) R, t_b = diag(1,-1,-1) t.
      const auto& r = c.rotation;
      double p[3];
      for (int row = 0; row < 3; ++row) {
        double s = row == 0 ? 1 : -1;
        p[row] =
            s * (r[3 * row] * point[0] + r[3 * row + 1] * point[1] + r[3 * row + 2] * point[2] + c.translation[row]);
      }
      ASSERT_LT(p[2], 0) << "point must be in front of the Bundler camera";
      double px = -p[0] / p[2], py = -p[1] / p[2];
      double rho2 = px * px + py * py;
      double rr = 1 + c.k1 * rho2 + c.k2 * rho2 * rho2;
      double bx = c.fx * rr * px, by = c.fx * rr * py;  // centred, y up
      auto uv = imported->cameras[i].project(point);
      ASSERT_TRUE(uv.has_value());
      EXPECT_NEAR((*uv)[0], c.width / 2.0 + bx, 1e-9);
      EXPECT_NEAR((*uv)[1], c.height / 2.0 - by, 1e-9);
    }
  }
}

TEST(Camera, projectAndCenterFollowTheConvention) {
  Camera c;
  c.width = 100, c.height = 80;
  c.fx = 100, c.fy = 120, c.cx = 50, c.cy = 40;
  c.translation = {0, 0, 10};
  auto center = c.center();
  EXPECT_DOUBLE_EQ(center[2], -10);
  auto uv = c.project({1, 2, 0});  // camera frame (1, 2, 10)
  ASSERT_TRUE(uv);
  EXPECT_DOUBLE_EQ((*uv)[0], 60);
  EXPECT_DOUBLE_EQ((*uv)[1], 64);
  EXPECT_FALSE(c.project({0, 0, -10}));  // at the centre: z_c = 0
  EXPECT_FALSE(c.project({0, 0, -20}));  // behind
  c.k1 = 0.1;
  auto distorted = c.project({1, 2, 0});  // r^2 = 0.05, d = 1.005
  EXPECT_DOUBLE_EQ((*distorted)[0], 50 + 100 * 1.005 * 0.1);
}

// Issue 17: one upload carries a COLMAP text model or a Bundler pair in a JSON envelope; it
// parses to the same rig as the files themselves, and its errors name the file inside it.
TEST(Camera, anUploadEnvelopeCarriesColmapAndBundlerFilesByName) {
  const CameraRig rig = referenceRig();
  const ColmapText colmap = writeColmap(rig);
  const BundlerText bundler = writeBundler(rig);
  const nlohmann::json colmap_doc = {{"colmap", {{"cameras.txt", colmap.cameras}, {"images.txt", colmap.images}}}};
  auto from_colmap = parseCameraUpload(colmap_doc.dump(), "cameras", sizesOf(rig));
  ASSERT_TRUE(from_colmap.isOk()) << from_colmap.status().toString();
  EXPECT_EQ(from_colmap->format, "colmap");
  EXPECT_EQ(from_colmap->rig.cameras, parseColmapCameras(colmap.cameras, colmap.images)->cameras);
  const nlohmann::json bundler_doc = {{"bundler", {{"bundle.out", bundler.bundle}, {"list.txt", bundler.list}}}};
  auto from_bundler = parseCameraUpload(bundler_doc.dump(), "cameras", sizesOf(rig));
  ASSERT_TRUE(from_bundler.isOk()) << from_bundler.status().toString();
  EXPECT_EQ(from_bundler->format, "bundler");
  EXPECT_EQ(from_bundler->rig.cameras, parseBundlerCameras(bundler.bundle, bundler.list, sizesOf(rig))->cameras);
  auto from_json = parseCameraUpload(cameraRigToJson(rig).dump(), "cameras", sizesOf(rig));
  ASSERT_TRUE(from_json.isOk()) << from_json.status().toString();
  EXPECT_EQ(from_json->format, "patina");
  expectSameRig(from_json->rig, rig, 1e-12);

  auto message = [](const std::string& text) {
    auto parsed = parseCameraUpload(text, "cameras", [](std::string_view) { return std::nullopt; });
    return parsed.isOk() ? std::string("accepted") : parsed.status().message();
  };
  EXPECT_EQ(message(R"({"colmap":{"cameras.txt":"1 PINHOLE 100 80 90 90 50 40\n"}})"),
            "cameras: colmap.images.txt is missing");
  EXPECT_EQ(message(R"({"colmap":{"cameras.txt":"","images.txt":"","rig.txt":""}})"),
            "cameras: colmap: unknown file \"rig.txt\" (expected cameras.txt, images.txt, points3D.txt)");
  EXPECT_EQ(message(R"({"bundler":{"bundle.out":7,"list.txt":""}})"),
            "cameras: bundler.bundle.out must be the file's text");
  EXPECT_EQ(message(R"({"colmap":["cameras.txt"]})"), "cameras: colmap must be an object of file texts");
  EXPECT_EQ(message("IMG_1.jpg 0 500"),
            "cameras: not valid JSON (byte 1): a registration is Patina JSON, or {\"colmap\": {\"cameras.txt\", "
            "\"images.txt\"}} or {\"bundler\": {\"bundle.out\", \"list.txt\"}} with the files' text, or those files "
            "as multipart/form-data parts");
  // One of a tool's files sent alone, as a new user might: the answer says how to send them.
  const std::string alone =
      " sent alone; send the tool's files together, as multipart/form-data parts (curl -F f=@cameras.txt -F "
      "f=@images.txt, or -F f=@bundle.out -F f=@list.txt) or in a JSON envelope";
  EXPECT_EQ(message("# Bundle file v0.3\n1 0\n"),
            "cameras: not valid JSON (byte 1): this looks like Bundler's bundle.out" + alone);
  EXPECT_EQ(message(colmap.cameras), "cameras: not valid JSON (byte 1): this looks like COLMAP's cameras.txt" + alone);
  EXPECT_EQ(message("1 PINHOLE 100 80 90 90 50 40\n"),
            "cameras: not valid JSON (byte 3): this looks like COLMAP's cameras.txt" + alone);
  EXPECT_EQ(message("1 1 0 0 0 0 0 5 1 a.png\n\n"),
            "cameras: not valid JSON (byte 3): this looks like COLMAP's images.txt" + alone);
  // An error inside a file names it and its line, and nothing on a server's disk.
  const std::string bad = message(
      R"({"colmap":{"cameras.txt":"1 PINHOLE 100 80 90 90 50 40\n","images.txt":"1 1 0 0 0 0 0 x 1 a.png\n\n"}})");
  EXPECT_EQ(bad.rfind("images.txt: line 1", 0), 0u) << bad;
}

// Issue 17: a registration sent as its files (multipart parts, by file name) becomes the
// envelope parseCameraUpload reads; points3D.txt is dropped, a Patina .json passes as it is, and
// a set of files that is no registration is refused naming them.
TEST(Camera, registrationFilesBecomeTheEnvelopeOfTheirTool) {
  const CameraRig rig = referenceRig();
  const ColmapText colmap = writeColmap(rig);
  auto envelope = cameraUploadFromFiles(
      {{"images.txt", colmap.images}, {"cameras.txt", colmap.cameras}, {"points3D.txt", "1 0 0 0 255 0 0 0.5\n"}});
  ASSERT_TRUE(envelope.isOk()) << envelope.status().toString();
  EXPECT_EQ(nlohmann::json::parse(*envelope),
            (nlohmann::json{{"colmap", {{"cameras.txt", colmap.cameras}, {"images.txt", colmap.images}}}}));
  auto from_files = parseCameraUpload(*envelope, "cameras", sizesOf(rig));
  ASSERT_TRUE(from_files.isOk()) << from_files.status().toString();
  EXPECT_EQ(from_files->format, "colmap");
  EXPECT_EQ(from_files->rig.cameras, parseColmapCameras(colmap.cameras, colmap.images)->cameras);

  const testsupport::BundlerText bundler = testsupport::writeBundler(rig);
  envelope = cameraUploadFromFiles({{"bundle.out", bundler.bundle}, {"list.txt", bundler.list}});
  ASSERT_TRUE(envelope.isOk()) << envelope.status().toString();
  auto from_bundler = parseCameraUpload(*envelope, "cameras", sizesOf(rig));
  ASSERT_TRUE(from_bundler.isOk()) << from_bundler.status().toString();
  EXPECT_EQ(from_bundler->format, "bundler");
  expectSameRig(from_bundler->rig, rig, 0.0);  // exact numbers, exact sign flips

  const std::string json_text = cameraRigToJson(rig).dump();
  EXPECT_EQ(cameraUploadFromFiles({{"rig.json", json_text}}).value(), json_text);

  auto message = [](const std::vector<std::pair<std::string, std::string>>& files) {
    auto made = cameraUploadFromFiles(files);
    return made.isOk() ? std::string("accepted") : made.status().message();
  };
  const std::string expected =
      " (a registration is cameras.txt + images.txt (+ points3D.txt) of COLMAP, bundle.out + list.txt of Bundler, or "
      "one Patina .json)";
  EXPECT_EQ(message({}), "no files" + expected);
  EXPECT_EQ(message({{"cameras.txt", ""}}), "images.txt is missing (got cameras.txt)" + expected);
  EXPECT_EQ(message({{"bundle.out", ""}, {"images.txt", ""}}),
            "COLMAP and Bundler files mixed: bundle.out, images.txt" + expected);
  EXPECT_EQ(message({{"cameras.txt", ""}, {"images.txt", ""}, {"project.ini", ""}}),
            "unknown file project.ini among cameras.txt, images.txt, project.ini" + expected);
  EXPECT_EQ(message({{"cameras.txt", ""}, {"cameras.txt", ""}}), "file cameras.txt is sent twice");
  EXPECT_EQ(message({{"a.json", "{}"}, {"list.txt", ""}}), "unknown file a.json among a.json, list.txt" + expected);
  EXPECT_EQ(message({{"cameras.txt", ""}, {"images.txt", "1 1 0 0 0 0 0 5 1 caf\xe9.png\n"}}),
            "images.txt: not UTF-8 text");
}

TEST(Camera, colmapReadsEveryPinholeModel) {
  std::string cameras = "1 SIMPLE_PINHOLE 100 80 90 50 40\n"
                        "2 PINHOLE 100 80 90 91 50 40\n"
                        "3 SIMPLE_RADIAL 100 80 90 50 40 -0.1\n"
                        "4 OPENCV 100 80 90 91 50 40 -0.1 0.01 0 0\n"
                        "5 FULL_OPENCV 100 80 90 91 50 40 -0.1 0.01 0 0 0.002 0 0 0\n";
  std::string images;
  for (int i = 1; i <= 5; ++i) {
    images += std::to_string(i) + " 1 0 0 0 0 0 5 " + std::to_string(i) + " photo " + std::to_string(i) + ".png\n\n";
  }
  StatusOr<CameraRig> rig = parseColmapCameras(cameras, images);
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  ASSERT_EQ(rig->cameras.size(), 5u);
  EXPECT_EQ(rig->cameras[0].image, "photo 1.png");  // names may contain spaces
  EXPECT_EQ(rig->cameras[0].fy, 90);
  EXPECT_EQ(rig->cameras[1].fy, 91);
  EXPECT_EQ(rig->cameras[2].k1, -0.1);
  EXPECT_EQ(rig->cameras[3].k2, 0.01);
  EXPECT_EQ(rig->cameras[4].k3, 0.002);
}

TEST(Camera, bundlerSkipsUnregisteredCameras) {
  std::string bundle = "# Bundle file v0.3\n2 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n0 0 0\n"
                       "500 0 0\n1 0 0\n0 1 0\n0 0 1\n0 0 -5\n";
  StatusOr<CameraRig> rig = parseBundlerCameras(bundle, "a.jpg\nb.jpg\n", [](std::string_view) {
    return std::optional<std::array<int, 2>>({{64, 48}});
  });
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  ASSERT_EQ(rig->cameras.size(), 1u);
  EXPECT_EQ(rig->cameras[0].image, "b.jpg");
  EXPECT_EQ(rig->cameras[0].cx, 32);
  EXPECT_EQ(rig->cameras[0].translation[2], 5);
}

// --- rejections -----------------------------------------------------------------------------

std::string jsonRejection(const nlohmann::json& document) {
  StatusOr<CameraRig> rig = cameraRigFromJson(document);
  EXPECT_FALSE(rig.isOk());
  return rig.isOk() ? "<parsed>" : rig.status().message();
}

nlohmann::json oneCamera() { return cameraRigToJson(CameraRig{{referenceRig().cameras[1]}}); }

TEST(Camera, rejectsNonOrthonormalRotation) {
  auto doc = oneCamera();
  doc["cameras"][0]["R"][0][0] = doc["cameras"][0]["R"][0][0].get<double>() * 1.02;
  std::string message = jsonRejection(doc);
  EXPECT_EQ(message.rfind("cameras.json: camera 0 (IMG_0002.jpg): rotation is not orthonormal "
                          "(|R R^T - I| = 0.0",
                          0),
            0u)
      << message;
  auto mirror = oneCamera();
  for (int k = 0; k < 3; ++k) {
    mirror["cameras"][0]["R"][2][k] = -mirror["cameras"][0]["R"][2][k].get<double>();
  }
  EXPECT_EQ(jsonRejection(mirror), "cameras.json: camera 0 (IMG_0002.jpg): rotation is a reflection (det R = -1)");
}

TEST(Camera, rejectsNaN) {
  StatusOr<CameraRig> rig = parseColmapCameras("1 PINHOLE 100 80 nan 90 50 40\n", "1 1 0 0 0 0 0 5 1 a.png\n\n");
  ASSERT_FALSE(rig.isOk());
  EXPECT_EQ(rig.status().message(), "images.txt: line 1: image 1 (a.png): intrinsics are not finite (NaN or infinity)");
  StatusOr<CameraRig> pose = parseColmapCameras("1 PINHOLE 100 80 90 90 50 40\n", "1 1 0 0 0 0 inf 5 1 a.png\n\n");
  ASSERT_FALSE(pose.isOk());
  EXPECT_EQ(pose.status().message(), "images.txt: line 1: image 1 (a.png): pose is not finite (NaN or infinity)");
}

TEST(Camera, rejectsUnknownModel) {
  StatusOr<CameraRig> rig = parseColmapCameras("# c\n7 FISHEYE 100 80 90 50 40 0.1\n", "");
  ASSERT_FALSE(rig.isOk());
  EXPECT_EQ(rig.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(rig.status().message(), "cameras.txt: line 2: camera 7: camera model \"FISHEYE\" is not supported "
                                    "(SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL, OPENCV, FULL_OPENCV)");
  StatusOr<CameraRig> tangential = parseColmapCameras("3 OPENCV 100 80 90 91 50 40 -0.1 0.01 0.001 0\n", "");
  ASSERT_FALSE(tangential.isOk());
  EXPECT_EQ(tangential.status().message(),
            "cameras.txt: line 1: camera 3: tangential distortion (p1, p2) is not supported");
}

TEST(Camera, rejectsSizeMismatches) {
  StatusOr<CameraRig> params = parseColmapCameras("1 PINHOLE 100 80 90 91 50\n", "");
  ASSERT_FALSE(params.isOk());
  EXPECT_EQ(params.status().message(), "cameras.txt: line 1: camera 1: model PINHOLE takes 4 parameters, got 3");
  StatusOr<CameraRig> size = parseColmapCameras("1 PINHOLE 0 80 90 91 50 40\n", "");
  ASSERT_FALSE(size.isOk());
  EXPECT_EQ(size.status().message(),
            "cameras.txt: line 1: camera 1: image size \"0 80\" is not two integers in 1..65536");
  auto doc = oneCamera();
  doc["cameras"][0]["width"] = 70000;
  EXPECT_EQ(jsonRejection(doc),
            "cameras.json: camera 0 (IMG_0002.jpg): width must be an integer in [1, 65536], got 70000");
  BundlerText bundler = writeBundler(referenceRig());
  StatusOr<CameraRig> list = parseBundlerCameras(bundler.bundle, "IMG_0001.jpg\n", sizesOf(referenceRig()));
  ASSERT_FALSE(list.isOk());
  EXPECT_EQ(list.status().message(), "bundle.out: line 2: 4 cameras, but the image list (list.txt) has 1 images");
}

TEST(Camera, rejectsMalformedColmapImages) {
  const std::string cameras = "1 PINHOLE 100 80 90 91 50 40\n";
  StatusOr<CameraRig> quat = parseColmapCameras(cameras, "1 1 0.5 0 0 0 0 5 1 a.png\n");
  ASSERT_FALSE(quat.isOk());
  EXPECT_EQ(quat.status().message(),
            "images.txt: line 1: image 1 (a.png): rotation is not orthonormal (quaternion length 1.11803)");
  StatusOr<CameraRig> missing = parseColmapCameras(cameras, "1 1 0 0 0 0 0 5 2 a.png\n");
  ASSERT_FALSE(missing.isOk());
  EXPECT_EQ(missing.status().message(), "images.txt: line 1: image 1 (a.png): camera 2 is not in cameras.txt");
  StatusOr<CameraRig> text = parseColmapCameras(cameras, "1 1 0 zero 0 0 0 5 1 a.png\n");
  ASSERT_FALSE(text.isOk());
  EXPECT_EQ(text.status().message(),
            "images.txt: line 1: image 1 (a.png): QW QX QY QZ TX TY TZ: \"zero\" is not a number");
  StatusOr<CameraRig> twice = parseColmapCameras(cameras, "1 1 0 0 0 0 0 5 1 a.png\n\n2 1 0 0 0 0 0 6 1 a.png\n\n");
  ASSERT_FALSE(twice.isOk());
  EXPECT_EQ(twice.status().message(), "images.txt: line 3: camera 1 (a.png): image name appears twice (also line 1)");
}

TEST(Camera, rejectsMalformedBundler) {
  auto anySize = [](std::string_view) { return std::optional<std::array<int, 2>>({{64, 48}}); };
  StatusOr<CameraRig> header = parseBundlerCameras("# Bundle file v0.4\n0 0\n", "", anySize);
  ASSERT_FALSE(header.isOk());
  EXPECT_EQ(header.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(header.status().message(), "bundle.out: line 1: expected \"# Bundle file v0.3\"");
  StatusOr<CameraRig> truncated = parseBundlerCameras("# Bundle file v0.3\n1 0\n500 0 0\n1 0 0\n", "a.jpg\n", anySize);
  ASSERT_FALSE(truncated.isOk());
  EXPECT_EQ(truncated.status().message(),
            "bundle.out: camera 0 (a.jpg): file ends after line 4, inside the camera (expected R row 2)");
  StatusOr<CameraRig> nan =
      parseBundlerCameras("# Bundle file v0.3\n1 0\n500 nan 0\n1 0 0\n0 1 0\n0 0 1\n0 0 -5\n", "a.jpg\n", anySize);
  ASSERT_FALSE(nan.isOk());
  EXPECT_EQ(nan.status().message(),
            "bundle.out: camera 0 (a.jpg): lines 3-7: intrinsics are not finite (NaN or infinity)");
  StatusOr<CameraRig> skew =
      parseBundlerCameras("# Bundle file v0.3\n1 0\n500 0 0\n1 0.1 0\n0 1 0\n0 0 1\n0 0 -5\n", "a.jpg\n", anySize);
  ASSERT_FALSE(skew.isOk());
  EXPECT_EQ(skew.status().message(),
            "bundle.out: camera 0 (a.jpg): lines 3-7: rotation is not orthonormal (|R R^T - I| = 0.1)");
  StatusOr<CameraRig> nosize =
      parseBundlerCameras("# Bundle file v0.3\n1 0\n500 0 0\n1 0 0\n0 1 0\n0 0 1\n0 0 -5\n", "a.jpg\n",
                          [](std::string_view) { return std::optional<std::array<int, 2>>(); });
  ASSERT_FALSE(nosize.isOk());
  EXPECT_EQ(nosize.status().message(), "bundle.out: camera 0 (a.jpg): image size unknown (the photo is missing)");
  auto message = [&](std::string_view bundle, std::string_view list) {
    auto rig = parseBundlerCameras(bundle, list, anySize);
    return rig.isOk() ? std::string("accepted") : rig.status().message();
  };
  EXPECT_EQ(message("# Bundle file v0.3\n\n", ""),
            "bundle.out: file ends after line 1 (expected \"<num_cameras> <num_points>\")");
  EXPECT_EQ(message("# Bundle file v0.3\n\n1 0 7\n", "a.jpg\n"),
            "bundle.out: line 3: expected \"<num_cameras> <num_points>\", got 3 fields");
  const std::string camera = "500 0 0\n1 0 0\n0 1 0\n0 0 1\n0 0 -5\n";
  EXPECT_EQ(message("# Bundle file v0.3\n2 0\n" + camera + camera, "a.jpg\n\nb.jpg 0 500\na.jpg\n"),
            "bundle.out: line 2: 2 cameras, but the image list (list.txt) has 3 images");
  EXPECT_EQ(message("# Bundle file v0.3\n2 0\n" + camera + camera, "a.jpg\n\na.jpg 0 500\n"),
            "list.txt: line 3: camera 1 (a.jpg): image name appears twice (also line 1)");
}

TEST(Camera, staffWeightAndCorrectionRoundTripAndAreValidated) {
  auto doc = oneCamera();
  doc["cameras"][0]["weight"] = 0.25;
  doc["cameras"][0]["correction"] = {{0.9, 0.01, 0, 0.002}, {0, 0.95, 0, 0}, {0, 0, 1.1, -0.001}, {0, 0, 0, 1}};
  StatusOr<CameraRig> rig = cameraRigFromJson(doc);
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  EXPECT_EQ(rig->cameras[0].weight, 0.25);
  ASSERT_TRUE(rig->cameras[0].correction.has_value());
  EXPECT_EQ((*rig->cameras[0].correction)[10], 1.1);
  StatusOr<CameraRig> again = cameraRigFromJson(cameraRigToJson(*rig));
  ASSERT_TRUE(again.isOk());
  EXPECT_EQ(again->cameras[0], rig->cameras[0]);
  EXPECT_EQ(referenceRig().cameras[0].weight, 1.0);  // default: full weight, no correction
  auto heavy = oneCamera();
  heavy["cameras"][0]["weight"] = 2;
  EXPECT_EQ(jsonRejection(heavy), "cameras.json: camera 0 (IMG_0002.jpg): weight must be a number in [0, 1], got 2");
  auto projective = doc;
  projective["cameras"][0]["correction"][3] = {0, 0, 0.1, 1};
  EXPECT_EQ(
      jsonRejection(projective),
      "cameras.json: camera 0 (IMG_0002.jpg): correction must be a 4x4 array of numbers (rows) with last row 0 0 0 1");
}

TEST(Camera, rejectsMalformedJson) {
  StatusOr<CameraRig> text = parsePatinaCameras("{\"version\":1,");
  ASSERT_FALSE(text.isOk());
  EXPECT_EQ(text.status().message(), "cameras.json: not valid JSON (byte 14)");
  EXPECT_EQ(jsonRejection({{"version", 2}, {"cameras", nlohmann::json::array()}}),
            "cameras.json: version 2 is not supported (this build reads version 1)");
  auto doc = oneCamera();
  doc["cameras"][0]["fx"] = -3;
  EXPECT_EQ(jsonRejection(doc),
            "cameras.json: camera 0 (IMG_0002.jpg): focal length must be > 0, got fx -3, fy 810.25");
  auto typo = oneCamera();
  typo["cameras"][0]["focal"] = 3;
  EXPECT_EQ(jsonRejection(typo), "cameras.json: camera 0 (IMG_0002.jpg): unknown field \"focal\"");
  auto r = oneCamera();
  r["cameras"][0]["R"] = {1, 0, 0};
  EXPECT_EQ(jsonRejection(r), "cameras.json: camera 0 (IMG_0002.jpg): R must be a 3x3 array of numbers (rows)");
  auto noname = oneCamera();
  noname["cameras"][0].erase("image");
  EXPECT_EQ(jsonRejection(noname), "cameras.json: camera 0: image must be a non-empty string");
}

}  // namespace
}  // namespace patina::protocol
