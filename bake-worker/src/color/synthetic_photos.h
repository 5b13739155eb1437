// Synthetic registered photo sets with a known answer (test data for the colour bake, issue 6
// item 6): a textured mesh is rendered by ray casting from known cameras, with the defects real
// campaigns have — lighting that varies per photo, an exposure/white-balance bias, a photo out
// of focus, an occluding object in front (marked in the alpha channel, the stencil case),
// sensor noise, 8-bit quantisation and radial lens distortion. The ground truth of each vertex
// is the texture sampled at the vertex's UV (or the procedural texture at its position).
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "color/color_space.h"
#include "color/photo_image.h"
#include "mesh/mesh.h"
#include "patina/protocol/camera.h"
#include "patina/protocol/status.h"
#include "raycast/ray_scene.h"

namespace patina::bake::color {

struct TexturedMesh {
  Mesh mesh;                                    // with unit vertex normals
  std::vector<std::array<float, 2>> corner_uv;  // 3 per triangle; empty for a procedural texture
  PhotoImage texture;                           // linear; empty for a procedural texture
  std::vector<Rgb> truth;                       // ground-truth albedo per vertex (linear)

  // Albedo at barycentric (u, v) of `triangle` (the RayHit convention).
  Rgb albedo(std::uint32_t triangle, float u, float v) const;
};

// An OBJ with `vt` texture coordinates (v/vt or v/vt/vn faces, polygons fanned) and its
// texture image, e.g. ../shared/data/spot. A small reader for test data, not the ingest stage.
protocol::StatusOr<TexturedMesh> loadTexturedObj(const std::filesystem::path& obj,
                                                 const std::filesystem::path& texture);

// A height-field relief over [-0.5, 0.5]^2 (z up) with a steep bump that occludes itself from
// oblique views, (side-1)^2 * 2 triangles, coloured by reliefAlbedo().
TexturedMesh makeTexturedRelief(int side);
// The relief's procedural texture: a checker of two hues times a smooth sinusoidal shading.
Rgb reliefAlbedo(float x, float y);

struct SyntheticShot {
  protocol::Camera camera;
  double exposure = 1.0;         // multiplies linear colour
  Rgb white_balance{1, 1, 1};    // per-channel gain
  double blur_sigma = 0;         // Gaussian blur in pixels (out of focus)
  bool occluder = false;         // a sphere in front of the object, alpha = 0 there
  bool occluder_stencil = true;  // false: the sphere is not marked in alpha (no alpha channel)
  Vec3f light{0, 0, 1};          // shading 1 + light_strength * (n . light)
  double light_strength = 0.1;
  double noise_sigma = 0.01;  // Gaussian, in sRGB units, before 8-bit rounding
  std::uint64_t seed = 1;
  int supersample = 2;  // rays per pixel side (2: 2x2 samples per pixel)
};

// `count` (>= 4) cameras orbiting the mesh's bounding sphere at `distance` radii, looking at
// its centre with `up` as the world up axis, elevations alternating around `elevation_deg`,
// with radial distortion (k1, k2). Shot 1 is exposure/white-balance biased, shot 2 out of
// focus, shot 3 has an occluder; every shot gets its own light direction and noise seed.
std::vector<SyntheticShot> orbitShots(const Mesh& mesh, int count, int width, int height, const Vec3f& up,
                                      double elevation_deg, double distance, double k1, double k2, std::uint64_t seed);

// The occluding sphere of a shot (mesh frame): centre and radius.
struct Sphere {
  Vec3f centre;
  float radius;
};
Sphere occluderSphere(const TexturedMesh& textured, const SyntheticShot& shot);

// Lighting that changes between shots, as outdoors or with moving lamps (issue 17): every shot
// gets an exposure (log-uniform in [0.6, 1.6]), a colour cast (up to ±15% per channel) and a
// directional light of strength 0.35, all drawn from `seed`; the shots listed in `close_ups`
// move to `close_factor` of their distance from the mesh's centre and are the darkest ones
// (exposure 0.5, lit from behind the object).
void lightUnevenly(std::vector<SyntheticShot>& shots, const Mesh& mesh, const std::vector<std::size_t>& close_ups,
                   double close_factor, std::uint64_t seed);

// Renders one shot (supersample x supersample rays per pixel through the distorted camera). Alpha is present only for
// a shot with a stencilled occluder.
PhotoImage renderShot(const TexturedMesh& textured, const RayScene& scene, const SyntheticShot& shot, int threads);

// Renders every shot into `dir` as shot_<i>.png and writes `dir`/cameras.json (Patina JSON);
// returns the rig written.
protocol::StatusOr<protocol::CameraRig> writePhotoSet(const TexturedMesh& textured, const RayScene& scene,
                                                      const std::vector<SyntheticShot>& shots,
                                                      const std::filesystem::path& dir, int threads);

}  // namespace patina::bake::color
