// Camera registrations: where each photo of a scan was taken from (input of the colour bake,
// DESIGN.md upload step 1, `PUT /api/models/{id}/cameras`). Three importers read what
// registration tools produce — Patina's own JSON, COLMAP text (cameras.txt + images.txt) and
// Bundler v0.3 (bundle.out + image list) — into one camera model. All of them are safe for
// untrusted input: they never assert, and every error names the file, line and camera.
//
// Camera model (the convention of every Camera, whatever the source format):
//   world-to-camera  x_c = R * X + t   (X in world units, R orthonormal with det +1, row-major)
//   camera frame     +x right, +y down, +z forward (the camera looks along +z; OpenCV/COLMAP)
//   normalised       (x, y) = (x_c / z_c, y_c / z_c), only for z_c > 0
//   radial (Brown)   d = 1 + k1 r^2 + k2 r^4 + k3 r^6, r^2 = x^2 + y^2
//   pixel            (u, v) = (fx * d * x + cx, fy * d * y + cy), in pixels, with (0, 0) the
//                    top-left corner of the top-left pixel (its centre is at (0.5, 0.5))
// Bundler's camera (looking down -z, y up, image origin at the centre) is converted on import:
// R' = diag(1,-1,-1) R, t' = diag(1,-1,-1) t, fx = fy = f, (cx, cy) = (width / 2, height / 2).
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "patina/protocol/status.h"

namespace patina::protocol {

inline constexpr int kCameraRigVersion = 1;
// Largest accepted image side, in pixels.
inline constexpr int kMaxImageSide = 65536;
// Tolerance of the orthonormality check |R R^T - I|_max and of |det R - 1|.
inline constexpr double kRotationTolerance = 1e-6;

struct Camera {
  std::string image;  // photo file name, relative to the photos directory
  int width = 0;      // pixels, 1..kMaxImageSide
  int height = 0;
  double fx = 0, fy = 0;                                      // focal lengths in pixels, > 0
  double cx = 0, cy = 0;                                      // principal point in pixels
  double k1 = 0, k2 = 0, k3 = 0;                              // radial distortion
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};  // R, row-major, world-to-camera
  std::array<double, 3> translation{0, 0, 0};                 // t, world units
  // Staff decisions from the colour quality report (Patina JSON only; thesis §3.6): a weight
  // scale for this photo in [0, 1] (1/2, 1/4 to reduce a poor photo's influence, 0 to exclude
  // it), and a colour correction applied to its pixels before blending: a 4x4 affine matrix in
  // CIE XYZ, row-major, last row 0 0 0 1 (as proposed by the report).
  double weight = 1.0;
  std::optional<std::array<double, 16>> correction;

  // Camera centre in world coordinates, -R^T t.
  std::array<double, 3> center() const;
  // Pixel position of world point X, or nullopt when X is not in front of the camera (z_c <= 0).
  // The result may lie outside the image.
  std::optional<std::array<double, 2>> project(const std::array<double, 3>& world) const;
  friend bool operator==(const Camera&, const Camera&) = default;
};

struct CameraRig {
  std::vector<Camera> cameras;  // in the order of the source file; image names distinct
};

// Patina's JSON:
//   {"version": 1, "cameras": [{"image": "IMG_0001.jpg", "width": 2560, "height": 1920,
//     "fx": 2400, "fy": 2400, "cx": 1280, "cy": 960, "k1": 0, "k2": 0, "k3": 0,
//     "R": [[1,0,0],[0,1,0],[0,0,1]], "t": [0, 0, 500], "weight": 1,
//     "correction": [[…4…],[…4…],[…4…],[0,0,0,1]]}]}
// k1..k3 may be omitted (0), weight (1) and correction (none) too. `source` names the
// document in messages ("cameras.json").
StatusOr<CameraRig> parsePatinaCameras(std::string_view json_text, std::string_view source = "cameras.json");
StatusOr<CameraRig> cameraRigFromJson(const nlohmann::json& document, std::string_view source = "cameras.json");
// Canonical JSON of a rig (the format above, every field written, numbers round-trip exactly).
nlohmann::json cameraRigToJson(const CameraRig& rig);

// COLMAP text export. Camera models read: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL, RADIAL,
// OPENCV (tangential p1 = p2 = 0 only), FULL_OPENCV (p1 = p2 = k4..k6 = 0 only); any other model
// is kUnsupported, naming the camera. Quaternions (QW QX QY QZ) must have unit length within
// kRotationTolerance. The POINTS2D line after each image line is skipped.
StatusOr<CameraRig> parseColmapCameras(std::string_view cameras_txt, std::string_view images_txt);

// Bundler v0.3: `bundle.out` ("# Bundle file v0.3", counts, then per camera "f k1 k2", three
// rows of R, t) and the image list (one line per camera, first token the image name). Cameras
// with f = 0 are unregistered in Bundler and are skipped. Bundler does not store image sizes:
// `image_size(name)` returns {width, height} for an image (read from the photo's header), or
// nullopt when unknown, which is an error naming the camera.
using ImageSizeLookup = std::function<std::optional<std::array<int, 2>>(std::string_view image)>;
StatusOr<CameraRig> parseBundlerCameras(std::string_view bundle_out, std::string_view image_list,
                                        const ImageSizeLookup& image_size);

// A camera registration as one upload (PUT /api/models/{id}/cameras; the worker's cameras file):
// Patina JSON, or a JSON envelope carrying another tool's text files under their own names,
//   {"colmap":  {"cameras.txt": "...", "images.txt": "...", "points3D.txt"?: "..."}}
//   {"bundler": {"bundle.out": "...", "list.txt": "..."}}
// (points3D.txt is accepted and not read). `format` is "patina", "colmap" or "bundler". Errors
// name the file inside the upload and its line ("images.txt: line 7: ..."), or `source` for
// the envelope itself, never a path on a server.
struct CameraUpload {
  CameraRig rig;
  std::string format;
};
StatusOr<CameraUpload> parseCameraUpload(std::string_view text, std::string_view source,
                                         const ImageSizeLookup& image_size);

// A registration sent as its files, each by its own name (PUT /api/models/{id}/cameras as
// multipart/form-data, one part per file): the upload parseCameraUpload reads. cameras.txt +
// images.txt (+ points3D.txt, dropped: it is not read) are COLMAP, bundle.out + list.txt are
// Bundler (their envelope, above); one file named *.json is Patina JSON, returned as it is. Any
// other set of names (a file of neither tool, one named twice, the two tools mixed, a file
// missing) is invalidArgument naming the files. The files' contents are checked only by
// parseCameraUpload.
StatusOr<std::string> cameraUploadFromFiles(const std::vector<std::pair<std::string, std::string>>& files);

// Checks one camera (finite numbers, focal lengths > 0, size in range, R orthonormal with
// det +1). `where` prefixes the message, e.g. "cameras.json: camera 2 (IMG_0003.jpg)".
Status validateCamera(const Camera& camera, const std::string& where);

}  // namespace patina::protocol
