// Colour from the scan (issue 16 item 2, color/scan_color.h): Spot's texture transferred to
// its vertices, several materials and atlases, and the errors for textures that are missing,
// outside the upload or ambiguous.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

#include "color/color_space.h"
#include "color/photo_image.h"
#include "color/scan_color.h"
#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "ingest/ingest.h"
#include "ingest/obj_reader.h"
#include "ingest/ply_reader.h"
#include "patina/protocol/scene.h"
#include "stages/stages.h"
#include "test_files.h"

namespace patina::bake::color {
namespace {

namespace fs = std::filesystem;

const fs::path kSpot = fs::path(PATINA_SOURCE_DIR) / "../shared/data/spot";

void writeText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary);
  out << text;
}

void writeSolid(const fs::path& file, Rgb color, int size = 8) {
  PhotoImage image;
  image.width = image.height = size;
  for (int i = 0; i < size * size; ++i) image.rgb.insert(image.rgb.end(), color.begin(), color.end());
  ASSERT_TRUE(writePhoto(image, file).isOk()) << file;
}

Rgb linearOf(const Rgba8& c) { return {srgb8ToLinear(c[0]), srgb8ToLinear(c[1]), srgb8ToLinear(c[2])}; }

class TempDir {
 public:
  TempDir() {
    dir_ = fs::temp_directory_path() /
           ("patina-scan-color-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~TempDir() { fs::remove_all(dir_); }
  const fs::path& path() const { return dir_; }

 private:
  static inline int counter_ = 0;
  fs::path dir_;
};

// Spot uploaded with no photos: every vertex within mean ΔE*ab 1 of the texture at its UV (the
// mean over its wedges on a seam), and the report states the loss per texture.
TEST(ScanColor, SpotVerticesMatchTheTextureAtTheirUv) {
  const fs::path obj = kSpot / "spot_triangulated.obj";
  ASSERT_TRUE(fs::exists(obj)) << obj << " is missing (../shared/data, see its README)";
  auto ingested = ingestMesh(obj);
  ASSERT_TRUE(ingested.isOk()) << ingested.status().message();
  const Mesh& mesh = ingested->mesh;
  const IngestReport& report = ingested->report;
  EXPECT_EQ(report.color_source, "texture");
  ASSERT_TRUE(mesh.hasColors());
  ASSERT_EQ(mesh.colors.size(), mesh.positions.size());
  ASSERT_EQ(report.texture["textures"].size(), 1u) << report.texture.dump();
  const auto& loss = report.texture["textures"][0];
  EXPECT_EQ(loss["file"], "spot_texture.png");
  EXPECT_EQ(loss["width"], 1024);
  EXPECT_EQ(loss["triangles"], 5856);
  EXPECT_GT(loss["deltaE"]["mean"].get<double>(), 0.0);
  EXPECT_LE(loss["deltaE"]["mean"].get<double>(), loss["deltaE"]["p95"].get<double>() + 0.05);
  EXPECT_EQ(report.texture["untexturedVertices"], 0);

  // The reference: the texture at each wedge's UV, averaged over a vertex's wedges.
  const std::string bytes = testsupport::readFile(obj);
  auto parsed = readObj(bytes, "spot.obj");
  ASSERT_TRUE(parsed.isOk());
  auto texture = readPhoto(kSpot / "spot_texture.png");
  ASSERT_TRUE(texture.isOk());
  const ScanTexturing& tex = parsed->texturing;
  ASSERT_EQ(tex.corner_uv.size(), mesh.triangles.size());
  std::vector<std::array<double, 4>> reference(mesh.positions.size(), {0, 0, 0, 0});
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const auto& uv = tex.uvs[tex.corner_uv[t][std::size_t(k)]];
      const Rgb c = sampleTexture(*texture, uv[0], uv[1]);
      auto& r = reference[mesh.triangles[t][std::size_t(k)]];
      r = {r[0] + c[0], r[1] + c[1], r[2] + c[2], r[3] + 1};
    }
  }
  double total = 0;
  std::size_t counted = 0;
  for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
    if (reference[v][3] == 0) continue;
    const Rgb ref{float(reference[v][0] / reference[v][3]), float(reference[v][1] / reference[v][3]),
                  float(reference[v][2] / reference[v][3])};
    total += deltaE76(ref, linearOf(mesh.colors[v]));
    ++counted;
  }
  ASSERT_EQ(counted, mesh.positions.size());
  const double mean = total / double(counted);
  EXPECT_LE(mean, 1.0) << "mean ΔE*ab per vertex against the texture at its UV";
  RecordProperty("meanDeltaE", std::to_string(mean));
}

// Two materials, each with its own atlas (solid red, solid blue): each triangle's vertices take
// its material's texture; the vertex both share averages them.
TEST(ScanColor, SeveralMaterialsAndAtlases) {
  TempDir dir;
  writeSolid(dir.path() / "red.png", {1, 0, 0});
  fs::create_directories(dir.path() / "tex");
  writeSolid(dir.path() / "tex" / "blue.png", {0, 0, 1});
  fs::create_directories(dir.path() / "mat");
  writeText(dir.path() / "mat" / "scan.mtl",
            "newmtl red\nKd 1 1 1\nmap_Kd ../red.png\nnewmtl blue\nmap_Kd -s 1 1 1 ../tex/blue.png\n");
  writeText(dir.path() / "scan.obj", "mtllib mat/scan.mtl\n"
                                     "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
                                     "vt 0.1 0.1\nvt 0.9 0.1\nvt 0.1 0.9\n"
                                     "usemtl red\nf 1/1 2/2 3/3\n"
                                     "usemtl blue\nf 2/1 4/2 5/3\n");
  auto ingested = ingestMesh(dir.path() / "scan.obj");
  ASSERT_TRUE(ingested.isOk()) << ingested.status().message();
  const Mesh& mesh = ingested->mesh;
  ASSERT_TRUE(mesh.hasColors());
  EXPECT_EQ(mesh.colors[0], (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(mesh.colors[2], (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(mesh.colors[3], (Rgba8{0, 0, 255, 255}));
  EXPECT_EQ(mesh.colors[4], (Rgba8{0, 0, 255, 255}));
  EXPECT_GT(mesh.colors[1][0], 100);  // shared: the mean of both sides
  EXPECT_GT(mesh.colors[1][2], 100);
  const auto& textures = ingested->report.texture["textures"];
  ASSERT_EQ(textures.size(), 2u);
  EXPECT_EQ(textures[0]["file"], "../red.png");
  EXPECT_EQ(textures[1]["file"], "../tex/blue.png");
}

protocol::Status ingestError(const fs::path& obj) {
  auto r = ingestMesh(obj);
  return r.isOk() ? protocol::Status::ok() : r.status();
}

TEST(ScanColor, MissingMapKdIsAnErrorNamingIt) {
  TempDir dir;
  writeText(dir.path() / "m.mtl", "newmtl a\nmap_Kd missing.png\n");
  writeText(dir.path() / "s.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl a\nf 1/1 2/1 3/1\n");
  const protocol::Status st = ingestError(dir.path() / "s.obj");
  EXPECT_EQ(st.code(), protocol::StatusCode::kNotFound);
  EXPECT_NE(st.message().find("m.mtl: line 2: map_Kd 'missing.png': no such file in the upload"), std::string::npos)
      << st.message();
}

TEST(ScanColor, MissingMaterialLibraryIsAnErrorNamingIt) {
  TempDir dir;
  writeText(dir.path() / "s.obj", "v 0 0 0\nv 1 0 0\nmtllib gone.mtl\nv 0 1 0\nf 1 2 3\n");
  const protocol::Status st = ingestError(dir.path() / "s.obj");
  EXPECT_EQ(st.code(), protocol::StatusCode::kNotFound);
  EXPECT_NE(st.message().find("s.obj: line 3: mtllib 'gone.mtl': no such file"), std::string::npos) << st.message();
}

TEST(ScanColor, TexturesOutsideTheUploadAreRefused) {
  TempDir dir;
  fs::create_directories(dir.path() / "scan");
  writeSolid(dir.path() / "outside.png", {1, 1, 1});
  for (const std::string ref : {"../outside.png", "/etc/passwd", "a/../../outside.png", "C:\\\\tex.png"}) {
    writeText(dir.path() / "scan" / "m.mtl", "newmtl a\nmap_Kd " + ref + "\n");
    writeText(dir.path() / "scan" / "s.obj",
              "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl a\nf 1/1 2/1 3/1\n");
    const protocol::Status st = ingestError(dir.path() / "scan" / "s.obj");
    EXPECT_EQ(st.code(), protocol::StatusCode::kInvalidArgument) << ref << ": " << st.message();
    EXPECT_NE(st.message().find("m.mtl: line 2: map_Kd"), std::string::npos) << st.message();
  }
}

TEST(ScanColor, UnreadableTextureIsAnErrorNamingIt) {
  TempDir dir;
  writeText(dir.path() / "t.png", "this is no PNG");
  writeText(dir.path() / "m.mtl", "newmtl a\nmap_Kd t.png\n");
  writeText(dir.path() / "s.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nusemtl a\nf 1/1 2/1 3/1\n");
  const protocol::Status st = ingestError(dir.path() / "s.obj");
  EXPECT_FALSE(st.isOk());
  EXPECT_NE(st.message().find("m.mtl: line 2: map_Kd 't.png': cannot read the image"), std::string::npos)
      << st.message();
}

TEST(ScanColor, UvsWithoutAMaterialAndSeveralImagesAreAmbiguous) {
  TempDir dir;
  writeSolid(dir.path() / "a.png", {1, 1, 1});
  writeSolid(dir.path() / "b.png", {0, 0, 0});
  writeText(dir.path() / "s.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n");
  const protocol::Status st = ingestError(dir.path() / "s.obj");
  EXPECT_EQ(st.code(), protocol::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("several images (a.png, b.png)"), std::string::npos) << st.message();
}

TEST(ScanColor, UntexturedMeshHasNoColourSource) {
  TempDir dir;
  writeText(dir.path() / "s.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  auto r = ingestMesh(dir.path() / "s.obj");
  ASSERT_TRUE(r.isOk());
  EXPECT_FALSE(r->mesh.hasColors());
  EXPECT_EQ(r->report.color_source, "");
  EXPECT_TRUE(r->report.toJson()["colorSource"].is_null());
}

// PLY: vertex colours are kept; per-vertex texture coordinates with `comment TextureFile` take
// the texture; a TextureFile that is not there is an error naming the header line.
TEST(ScanColor, PlyVertexColoursAreKept) {
  TempDir dir;
  writeText(
      dir.path() / "c.ply",
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0 200 10 20\n1 0 0 30 210 40\n0 1 0 50 60 220\n3 0 1 2\n");
  auto r = ingestMesh(dir.path() / "c.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.color_source, "vertex");
  ASSERT_EQ(r->mesh.colors.size(), 3u);
  EXPECT_EQ(r->mesh.colors[0], (Rgba8{200, 10, 20, 255}));
  EXPECT_EQ(r->mesh.colors[1], (Rgba8{30, 210, 40, 255}));
  EXPECT_EQ(r->mesh.colors[2], (Rgba8{50, 60, 220, 255}));
}

TEST(ScanColor, PlyTextureFileAndTextureCoordinates) {
  TempDir dir;
  writeSolid(dir.path() / "green.png", {0, 1, 0});
  const std::string header =
      "ply\nformat binary_little_endian 1.0\ncomment TextureFile green.png\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nproperty float s\nproperty float t\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  std::string body;
  auto put = [&body](const auto& v) { body.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  const float vertices[3][5] = {{0, 0, 0, 0.1f, 0.1f}, {1, 0, 0, 0.9f, 0.1f}, {0, 1, 0, 0.1f, 0.9f}};
  for (const auto& v : vertices) {
    for (float f : v) put(f);
  }
  put(std::uint8_t{3});
  for (std::int32_t i : {0, 1, 2}) put(i);
  writeText(dir.path() / "t.ply", header + body);
  auto r = ingestMesh(dir.path() / "t.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.color_source, "texture");
  for (const Rgba8& c : r->mesh.colors) EXPECT_EQ(c, (Rgba8{0, 255, 0, 255}));
  fs::remove(dir.path() / "green.png");
  auto missing = ingestMesh(dir.path() / "t.ply");
  ASSERT_FALSE(missing.isOk());
  EXPECT_NE(missing.status().message().find("t.ply: header line 3: texture 'green.png': no such file in the upload"),
            std::string::npos)
      << missing.status().message();
}

// PLY as MeshLab writes a textured mesh: UVs per face corner (`property list uchar float
// texcoord`), several `comment TextureFile` lines and a per-face `texnumber` picking one.
// Vertices 0-2 are only on face 0 (texture 0, red), 3-5 only on face 1 (texture 1, blue); vertex
// 6 is on both faces through its own corners (texcoords differ per face: a UV seam).
const std::string kWedgeHeader =
    "comment TextureFile red.png\ncomment TextureFile sub dir/blue.png\nelement vertex 7\nproperty float x\n"
    "property float y\nproperty float z\nelement face 3\nproperty list uchar int vertex_indices\n"
    "property list uchar float texcoord\nproperty int texnumber\nend_header\n";

std::string wedgePlyAscii(int third_texnumber, const std::string& third_texcoord = "6 0.1 0.1 0.9 0.1 0.5 0.9") {
  return "ply\nformat ascii 1.0\n" + kWedgeHeader +
         "0 0 0\n1 0 0\n0 1 0\n3 0 0\n4 0 0\n3 1 0\n2 2 0\n"
         "3 0 1 2 6 0.1 0.1 0.9 0.1 0.1 0.9 0\n"
         "3 3 4 5 6 0.1 0.1 0.9 0.1 0.1 0.9 1\n"
         "3 1 6 4 " +
         third_texcoord + " " + std::to_string(third_texnumber) + "\n";
}

void writeWedgeTextures(const fs::path& dir) {
  writeSolid(dir / "red.png", {1, 0, 0});
  fs::create_directories(dir / "sub dir");
  writeSolid(dir / "sub dir" / "blue.png", {0, 0, 1});
}

TEST(ScanColor, PlyPerFaceTexcoordsAndSeveralTextureFiles) {
  TempDir dir;
  writeWedgeTextures(dir.path());
  // the third face: red and blue vertices joined by a blue face (texture 1)
  writeText(dir.path() / "w.ply", wedgePlyAscii(1));
  auto parsed = readPly(testsupport::readFile(dir.path() / "w.ply"), "w.ply");
  ASSERT_TRUE(parsed.isOk()) << parsed.status().message();
  const ScanTexturing& tex = parsed->texturing;
  ASSERT_EQ(tex.uvs.size(), 9u);  // one per face corner
  ASSERT_EQ(tex.corner_uv.size(), 3u);
  EXPECT_EQ(tex.corner_uv[2], (std::array<std::uint32_t, 3>{6, 7, 8}));
  EXPECT_FLOAT_EQ(tex.uvs[8][0], 0.5f);
  EXPECT_FLOAT_EQ(tex.uvs[8][1], 0.9f);
  EXPECT_EQ(tex.triangle_material, (std::vector<std::uint32_t>{0, 1, 1}));
  ASSERT_EQ(tex.materials.size(), 2u);
  EXPECT_EQ(tex.materials[1].texture, "sub dir/blue.png");
  EXPECT_EQ(tex.materials[1].defined_at, "w.ply: header line 4 (TextureFile 1, first used by face 1)");

  auto r = ingestMesh(dir.path() / "w.ply");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.color_source, "texture");
  const Mesh& mesh = r->mesh;
  ASSERT_EQ(mesh.colors.size(), 7u);
  for (int v : {0, 2}) EXPECT_EQ(mesh.colors[std::size_t(v)], (Rgba8{255, 0, 0, 255})) << v;
  for (int v : {3, 5, 6}) EXPECT_EQ(mesh.colors[std::size_t(v)], (Rgba8{0, 0, 255, 255})) << v;
  // vertex 1 is on the red face 0 and the blue face 2: the area-weighted mean of both sides
  EXPECT_GT(mesh.colors[1][0], 100);
  EXPECT_GT(mesh.colors[1][2], 100);
  EXPECT_EQ(mesh.colors[1][1], 0);
  const auto& textures = r->report.texture["textures"];
  ASSERT_EQ(textures.size(), 2u);
  EXPECT_EQ(textures[0]["file"], "red.png");
  EXPECT_EQ(textures[0]["triangles"], 1);
  EXPECT_EQ(textures[1]["file"], "sub dir/blue.png");
  EXPECT_EQ(textures[1]["triangles"], 2);

  // the same mesh as binary little-endian (the reader's other path), texture 0 on the third face
  std::string body;
  auto put = [&body](const auto& v) { body.append(reinterpret_cast<const char*>(&v), sizeof(v)); };
  const float positions[7][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {3, 0, 0}, {4, 0, 0}, {3, 1, 0}, {2, 2, 0}};
  for (const auto& p : positions) {
    for (float f : p) put(f);
  }
  const std::int32_t faces[3][3] = {{0, 1, 2}, {3, 4, 5}, {1, 6, 4}};
  const std::int32_t texnumbers[3] = {0, 1, 0};
  for (int f = 0; f < 3; ++f) {
    put(std::uint8_t{3});
    for (std::int32_t i : faces[f]) put(i);
    put(std::uint8_t{6});
    for (float t : {0.1f, 0.1f, 0.9f, 0.1f, 0.1f, 0.9f}) put(t);
    put(texnumbers[f]);
  }
  writeText(dir.path() / "b.ply", "ply\nformat binary_little_endian 1.0\n" + kWedgeHeader + body);
  auto binary = ingestMesh(dir.path() / "b.ply");
  ASSERT_TRUE(binary.isOk()) << binary.status().message();
  EXPECT_EQ(binary->mesh.colors[6], (Rgba8{255, 0, 0, 255}));  // only on the third face: red now
  EXPECT_EQ(binary->mesh.colors[5], (Rgba8{0, 0, 255, 255}));
  EXPECT_EQ(binary->report.texture["textures"][0]["triangles"], 2);
}

TEST(ScanColor, PlyPerFaceTexturingErrorsNameTheFaceAndFile) {
  TempDir dir;
  writeWedgeTextures(dir.path());
  // texnumber beyond the TextureFile comments
  writeText(dir.path() / "w.ply", wedgePlyAscii(2));
  protocol::Status st = ingestError(dir.path() / "w.ply");
  EXPECT_EQ(st.code(), protocol::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("w.ply: face 2: texnumber 2 out of range (2 TextureFile comments)"), std::string::npos)
      << st.message();
  writeText(dir.path() / "w.ply", wedgePlyAscii(-1));
  st = ingestError(dir.path() / "w.ply");
  EXPECT_NE(st.message().find("w.ply: face 2: texnumber -1 out of range"), std::string::npos) << st.message();
  // a texcoord list that is not u, v per corner
  writeText(dir.path() / "w.ply", wedgePlyAscii(0, "4 0.1 0.1 0.9 0.1"));
  st = ingestError(dir.path() / "w.ply");
  EXPECT_EQ(st.code(), protocol::StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("w.ply: face 2: texcoord has 4 values for 3 corners (u and v per corner: 6)"),
            std::string::npos)
      << st.message();
  writeText(dir.path() / "w.ply", wedgePlyAscii(0, "6 0.1 0.1 0.9 nan 0.5 0.9"));
  st = ingestError(dir.path() / "w.ply");
  EXPECT_NE(st.message().find("w.ply: face 2: texture coordinate is not finite"), std::string::npos) << st.message();
  // a texture that is not in the upload: the file, its header line and the first face using it
  writeText(dir.path() / "w.ply", wedgePlyAscii(1));
  fs::remove(dir.path() / "sub dir" / "blue.png");
  st = ingestError(dir.path() / "w.ply");
  EXPECT_EQ(st.code(), protocol::StatusCode::kNotFound);
  EXPECT_NE(st.message().find("w.ply: header line 4 (TextureFile 1, first used by face 1): texture "
                              "'sub dir/blue.png': no such file in the upload"),
            std::string::npos)
      << st.message();
  // a TextureFile no face uses is not read, so its absence is no error
  writeText(dir.path() / "w.ply", "ply\nformat ascii 1.0\n" + kWedgeHeader +
                                      "0 0 0\n1 0 0\n0 1 0\n3 0 0\n4 0 0\n3 1 0\n2 2 0\n"
                                      "3 0 1 2 6 0.1 0.1 0.9 0.1 0.1 0.9 0\n3 3 4 5 6 0.1 0.1 0.9 0.1 0.1 0.9 0\n"
                                      "3 1 6 4 6 0.1 0.1 0.9 0.1 0.5 0.9 0\n");
  auto unused = ingestMesh(dir.path() / "w.ply");
  ASSERT_TRUE(unused.isOk()) << unused.status().message();
  for (const Rgba8& c : unused->mesh.colors) EXPECT_EQ(c, (Rgba8{255, 0, 0, 255}));
  // a texcoord of integers is refused in the header
  writeText(dir.path() / "i.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nproperty list uchar int texcoord\nend_header\n"
            "0 0 0\n1 0 0\n0 1 0\n3 0 1 2 6 0 0 1 0 0 1\n");
  st = ingestError(dir.path() / "i.ply");
  EXPECT_NE(st.message().find("i.ply: header line 9: texcoord type must be float or double"), std::string::npos)
      << st.message();
}

// MTL Kd (the spec: map_Kd is multiplied by Kd; a material with Kd and no map_Kd has the flat
// colour Kd), linear RGB. Three separate triangles so each vertex has one material.
TEST(ScanColor, MtlKdMultipliesTheTextureOrIsTheFlatColour) {
  TempDir dir;
  writeSolid(dir.path() / "grey.png", {0.5f, 0.5f, 0.5f});
  writeText(dir.path() / "m.mtl", "newmtl tinted\nKd 1 0.5 0.25\nmap_Kd grey.png\n"
                                  "newmtl flat\nKa 1 1 1\nKd 0.2 0.4 0.8\n"
                                  "newmtl grey\nKd 0.5\n"
                                  "newmtl plain\nmap_Kd grey.png\n");
  const std::string vertices = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 2 0 0\nv 3 0 0\nv 2 1 0\nv 4 0 0\nv 5 0 0\nv 4 1 0\n"
                               "v 6 0 0\nv 7 0 0\nv 6 1 0\n";
  writeText(dir.path() / "s.obj", "mtllib m.mtl\n" + vertices +
                                      "vt 0.1 0.1\nvt 0.9 0.1\nvt 0.1 0.9\n"
                                      "usemtl tinted\nf 1/1 2/2 3/3\nusemtl flat\nf 4 5 6\nusemtl grey\nf 7 8 9\n"
                                      "usemtl plain\nf 10/1 11/2 12/3\n");
  auto r = ingestMesh(dir.path() / "s.obj");
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.color_source, "texture");
  const Mesh& mesh = r->mesh;
  ASSERT_EQ(mesh.colors.size(), 12u);
  const Rgba8 tinted{linearToSrgb8(0.5f), linearToSrgb8(0.25f), linearToSrgb8(0.125f), 255};
  const Rgba8 flat{linearToSrgb8(0.2f), linearToSrgb8(0.4f), linearToSrgb8(0.8f), 255};
  const Rgba8 grey{linearToSrgb8(0.5f), linearToSrgb8(0.5f), linearToSrgb8(0.5f), 255};
  auto near = [](const Rgba8& a, const Rgba8& b) {
    for (int k = 0; k < 4; ++k) {
      if (std::abs(int(a[std::size_t(k)]) - int(b[std::size_t(k)])) > 1) return false;
    }
    return true;
  };
  for (int v = 0; v < 3; ++v) EXPECT_TRUE(near(mesh.colors[std::size_t(v)], tinted)) << v;
  for (int v = 3; v < 6; ++v) EXPECT_TRUE(near(mesh.colors[std::size_t(v)], flat)) << v;
  for (int v = 6; v < 9; ++v) EXPECT_TRUE(near(mesh.colors[std::size_t(v)], grey)) << v;
  for (int v = 9; v < 12; ++v) EXPECT_TRUE(near(mesh.colors[std::size_t(v)], grey)) << v;  // no Kd: as is
  // the loss is the textures' alone (one image, both textured materials)
  const auto& textures = r->report.texture["textures"];
  ASSERT_EQ(textures.size(), 1u);
  EXPECT_EQ(textures[0]["triangles"], 2);
  EXPECT_LT(textures[0]["deltaE"]["mean"].get<double>(), 1.0);

  // no texture coordinates and no images at all: the flat colours alone
  writeText(dir.path() / "f.obj",
            "mtllib m.mtl\n" + vertices + "f 10 11 12\nusemtl flat\nf 1 2 3\nf 4 5 6\nusemtl grey\nf 7 8 9\n");
  auto f = ingestMesh(dir.path() / "f.obj");
  ASSERT_TRUE(f.isOk()) << f.status().message();
  EXPECT_EQ(f->report.color_source, "material");
  EXPECT_EQ(f->report.texture["source"], "material");
  EXPECT_TRUE(f->report.texture["textures"].empty());
  ASSERT_EQ(f->mesh.colors.size(), 12u);
  EXPECT_TRUE(near(f->mesh.colors[0], flat));
  EXPECT_TRUE(near(f->mesh.colors[5], flat));
  EXPECT_TRUE(near(f->mesh.colors[8], grey));
  EXPECT_EQ(f->mesh.colors[9], (Rgba8{128, 128, 128, 255}));  // a face with no material: the untextured grey

  // a library no face's material uses gives no colour
  writeText(dir.path() / "n.obj", "mtllib m.mtl\n" + vertices + "f 1 2 3\n");
  auto none = ingestMesh(dir.path() / "n.obj");
  ASSERT_TRUE(none.isOk()) << none.status().message();
  EXPECT_EQ(none->report.color_source, "");
  EXPECT_FALSE(none->mesh.hasColors());
}

TEST(ScanColor, MtlKdValuesAndErrorsNameTheLine) {
  auto kd = [](const std::string& mtl) { return readMtl(mtl, "k.mtl"); };
  auto one = kd("newmtl a\n  Kd   0.25\t\n");
  ASSERT_TRUE(one.isOk()) << one.status().message();
  ASSERT_EQ(one->size(), 1u);
  EXPECT_TRUE((*one)[0].has_kd);
  EXPECT_EQ((*one)[0].kd, (std::array<float, 3>{0.25f, 0.25f, 0.25f}));
  EXPECT_EQ((*one)[0].kd_line, 2u);
  auto xyz = kd("newmtl a\nKd xyz 0.9505 1.0 1.089\n");  // D65 white
  ASSERT_TRUE(xyz.isOk()) << xyz.status().message();
  for (float c : (*xyz)[0].kd) EXPECT_NEAR(c, 1.0f, 2e-3f);
  auto none = kd("newmtl a\nmap_Kd t.png\n");
  ASSERT_TRUE(none.isOk());
  EXPECT_FALSE((*none)[0].has_kd);
  const std::pair<std::string, std::string> bad[] = {
      {"newmtl a\nKd -1 0 0\n", "k.mtl: line 2: Kd: '-1' is not a finite number >= 0"},
      {"newmtl a\nKd 1 x 0\n", "k.mtl: line 2: Kd: bad number 'x'"},
      {"newmtl a\nKd 1 0\n", "k.mtl: line 2: Kd: two values (give one, or three)"},
      {"newmtl a\nKd 1 0 0 1\n", "k.mtl: line 2: Kd: more than three values"},
      {"newmtl a\nKd\n", "k.mtl: line 2: Kd without a value"},
      {"newmtl a\n\nKd inf 0 0\n", "k.mtl: line 3: Kd: 'inf' is not a finite number >= 0"},
      {"Kd 1 1 1\nnewmtl a\n", "k.mtl: line 1: Kd before any newmtl"},
      {"newmtl a\nKd spectral gold.rfl 1\n", "k.mtl: line 2: Kd spectral: reflectance curve files are not read"},
  };
  for (const auto& [mtl, message] : bad) {
    auto r = kd(mtl);
    ASSERT_FALSE(r.isOk()) << mtl;
    EXPECT_NE(r.status().message().find(message), std::string::npos) << r.status().message();
  }
}

// The bakeColor stage on Spot with no photos: the scan's colour on every node; the finest nodes
// carry the transferred colour itself, and every coarser level, seen region by region, keeps the
// colour of the full-resolution surface it replaces (area-weighted mean, ΔE*ab within 3).
struct SpotBake {
  IngestResult ingested;
  BakeState state;
  BakeInputs inputs;
  nlohmann::json metrics;
  std::string error;
};

std::unique_ptr<SpotBake> bakeSpot(const std::string& scene, bool with_photos_dir = false) {
  auto run = std::make_unique<SpotBake>();
  auto ingested = ingestMesh(kSpot / "spot_triangulated.obj");
  EXPECT_TRUE(ingested.isOk()) << ingested.status().message();
  if (!ingested.isOk()) return run;
  run->ingested = std::move(ingested).value();
  auto parsed = protocol::parseScene(scene);
  EXPECT_TRUE(parsed.isOk());
  run->inputs.scene = *parsed;
  run->inputs.mesh = kSpot / "spot_triangulated.obj";
  if (with_photos_dir) run->inputs.photos_dir = kSpot;
  run->state.inputs = &run->inputs;
  run->state.mesh = run->ingested.mesh;
  run->state.ingest_report = run->ingested.report.toJson();
  HierarchyOptions h;
  h.max_cell_triangles = 1024;  // several levels on Spot's 5,856 triangles
  h.root_triangles = 256;
  auto dag = buildPatchDag(run->state.mesh, h);
  EXPECT_TRUE(dag.isOk());
  run->state.dag = std::move(dag).value();
  BakeObserver observer;
  StageContext context("bakeColor", observer);
  try {
    run->metrics = bakeColor(run->state, context);
  } catch (const StageError& e) {
    run->error = e.status().message();
  }
  return run;
}

Rgb colorOf(const VertexAttribute& a, std::size_t v) {
  return {srgb8ToLinear(a.data[v * 4]), srgb8ToLinear(a.data[v * 4 + 1]), srgb8ToLinear(a.data[v * 4 + 2])};
}

const VertexAttribute& colorAttribute(const PatchNode& node) {
  for (const VertexAttribute& a : node.attributes) {
    if (a.name == "color") return a;
  }
  throw std::runtime_error("node " + std::to_string(node.id) + " has no color");
}

TEST(ScanColorBake, SpotWithoutPhotosShowsItsTextureAtEveryLevel) {
  ASSERT_TRUE(fs::exists(kSpot / "spot_triangulated.obj")) << kSpot << " is missing (../shared/data)";
  auto run = bakeSpot(R"({"effects":{"color":{}}})");
  ASSERT_EQ(run->error, "");
  EXPECT_EQ(run->metrics["source"], "scan");
  EXPECT_EQ(run->metrics["scanColor"], "texture");
  ASSERT_EQ(run->metrics["texture"]["textures"].size(), 1u);
  EXPECT_EQ(run->metrics["texture"]["textures"][0]["file"], "spot_texture.png");
  const Mesh& mesh = run->ingested.mesh;
  const PatchDag& dag = run->state.dag;
  int top = 0;
  for (const PatchNode& node : dag.nodes) top = std::max(top, node.level);
  ASSERT_GE(top, 2) << "Spot should give several levels with 1024-triangle cells";

  // Regions: a 3 x 3 x 3 grid over the bounding box; a triangle belongs to its centroid's cell
  // (coarse triangles straddle cells, so finer grids measure where centroids fall more than
  // colour: on a 4^3 grid the root's mean is 3.8 with this transfer, 6.2 with point colours).
  Vec3f lo = mesh.positions[0], hi = mesh.positions[0];
  for (const Vec3f& p : mesh.positions) {
    for (int k = 0; k < 3; ++k) {
      lo[std::size_t(k)] = std::min(lo[std::size_t(k)], p[std::size_t(k)]);
      hi[std::size_t(k)] = std::max(hi[std::size_t(k)], p[std::size_t(k)]);
    }
  }
  constexpr int kCells = 3;
  auto cellOf = [&](const Vec3f& a, const Vec3f& b, const Vec3f& c) {
    int cell = 0;
    for (int k = 0; k < 3; ++k) {
      const double centroid = (double(a[std::size_t(k)]) + b[std::size_t(k)] + c[std::size_t(k)]) / 3.0;
      const double f = (centroid - lo[std::size_t(k)]) / (double(hi[std::size_t(k)]) - lo[std::size_t(k)]);
      cell = cell * kCells + std::clamp(static_cast<int>(f * kCells), 0, kCells - 1);
    }
    return cell;
  };
  auto areaOf = [](const Vec3f& a, const Vec3f& b, const Vec3f& c) {
    const double ux = double(b[0]) - a[0], uy = double(b[1]) - a[1], uz = double(b[2]) - a[2];
    const double vx = double(c[0]) - a[0], vy = double(c[1]) - a[1], vz = double(c[2]) - a[2];
    const double x = uy * vz - uz * vy, y = uz * vx - ux * vz, z = ux * vy - uy * vx;
    return 0.5 * std::sqrt(x * x + y * y + z * z);
  };
  using Sums = std::map<int, std::array<double, 4>>;
  auto add = [](Sums& sums, int cell, double area, const Rgb& a, const Rgb& b, const Rgb& c) {
    auto& s = sums[cell];
    for (int k = 0; k < 3; ++k)
      s[std::size_t(k)] += area * (a[std::size_t(k)] + b[std::size_t(k)] + c[std::size_t(k)]) / 3.0;
    s[3] += area;
  };
  // The reference: the full-resolution colour (the texture transfer), per region.
  Sums full;
  for (const Triangle& t : mesh.triangles) {
    const Vec3f &a = mesh.positions[t[0]], &b = mesh.positions[t[1]], &c = mesh.positions[t[2]];
    add(full, cellOf(a, b, c), areaOf(a, b, c), linearOf(mesh.colors[t[0]]), linearOf(mesh.colors[t[1]]),
        linearOf(mesh.colors[t[2]]));
  }
  // Each level's whole surface (the union of its nodes' triangles), per region.
  std::vector<Sums> levels(std::size_t(top) + 1);
  for (const PatchNode& node : dag.nodes) {
    const VertexAttribute& a = colorAttribute(node);
    EXPECT_EQ(a.encoding["source"], "scan");
    for (std::size_t v = 0; v < node.vertexCount(); ++v) {
      ASSERT_EQ(a.data[v * 4 + 3], 255) << "scanner colour coverage";
      if (node.level == 0) {
        ASSERT_EQ((std::array<std::uint8_t, 3>{a.data[v * 4], a.data[v * 4 + 1], a.data[v * 4 + 2]}),
                  (std::array<std::uint8_t, 3>{mesh.colors[node.source_vertices[v]][0],
                                               mesh.colors[node.source_vertices[v]][1],
                                               mesh.colors[node.source_vertices[v]][2]}))
            << "finest nodes carry the full-resolution colour";
      }
    }
    for (const Triangle16& t : node.triangles) {
      const Vec3f &p = node.positions[t[0]], &q = node.positions[t[1]], &r = node.positions[t[2]];
      add(levels[std::size_t(node.level)], cellOf(p, q, r), areaOf(p, q, r), colorOf(a, t[0]), colorOf(a, t[1]),
          colorOf(a, t[2]));
    }
  }
  for (int level = 1; level <= top; ++level) {
    double worst = 0, total = 0, weight = 0;
    for (const auto& [cell, s] : levels[std::size_t(level)]) {
      const auto it = full.find(cell);
      if (it == full.end() || it->second[3] < 0.02 * s[3] || s[3] < 1e-4) continue;  // a sliver of the region
      const auto& f = it->second;
      const Rgb coarse{float(s[0] / s[3]), float(s[1] / s[3]), float(s[2] / s[3])};
      const Rgb reference{float(f[0] / f[3]), float(f[1] / f[3]), float(f[2] / f[3])};
      worst = std::max(worst, deltaE76(coarse, reference));
      total += s[3] * deltaE76(coarse, reference);
      weight += s[3];
    }
    ASSERT_GT(weight, 0);
    // Measured: mean 0.7 (level 1) to 2.5 (the 256-triangle root); worst region 2.2 to 5.8.
    EXPECT_LE(total / weight, 3.0) << "level " << level
                                   << ": area-weighted mean over regions of ΔE*ab against the full-resolution area "
                                      "mean (worst region "
                                   << worst << ")";
  }
}

TEST(ScanColorBake, SourceScanUsesTheScanEvenWithPhotosAndPhotosWithoutPhotosFails) {
  auto scan = bakeSpot(R"({"effects":{"color":{"source":"scan"}}})", true);
  EXPECT_EQ(scan->error, "");
  EXPECT_EQ(scan->metrics["source"], "scan");
  auto photos = bakeSpot(R"({"effects":{"color":{"source":"photos"}}})");
  EXPECT_NE(photos->error.find("effects.color.source \"photos\": the model has no photos"), std::string::npos)
      << photos->error;
}

// The coarse levels' scan colour (levelScanColors) against a brute-force reference of what
// scan_color.h says it is: each finest vertex under a coarse node goes to the nearest of the
// node's vertices (the lowest id among equally near ones, searched over all of them), if within
// that vertex's longest edge, weighted by a third of its incident area. Equal bytes at every
// vertex of every node, so the grid's shell search, its bounds and its coarser second table
// (used where the nearest vertex lies more than a cell away; the test checks that some lie more
// than two) drop nothing and find nothing else.
TEST(ScanColorLevels, CoarseColoursEqualABruteForceNearestVertexReference) {
  GenerateOptions generate;
  generate.kind = "relief";
  generate.triangles = 20000;
  auto mesh = generateMesh(generate);
  ASSERT_TRUE(mesh.isOk()) << mesh.status().toString();
  HierarchyOptions options;
  options.max_cell_triangles = 1024;  // several levels
  options.root_triangles = 256;
  auto built = buildPatchDag(*mesh, options);
  ASSERT_TRUE(built.isOk()) << built.status().toString();
  const PatchDag& dag = *built;
  ASSERT_TRUE(dag.has_colors);
  const std::vector<std::vector<Rgba8>> colors = levelScanColors(dag, 2);
  ASSERT_EQ(colors.size(), dag.nodes.size());

  const auto d2 = [](const Vec3f& a, const Vec3f& b) {
    const double x = double(a[0]) - b[0], y = double(a[1]) - b[1], z = double(a[2]) - b[2];
    return x * x + y * y + z * z;
  };
  std::size_t coarse_vertices = 0, coloured = 0, far_queries = 0;
  int top = 0;
  for (const PatchNode& node : dag.nodes) {
    top = std::max(top, node.level);
    ASSERT_EQ(colors[node.id].size(), node.vertexCount()) << "node " << node.id;
    std::vector<std::array<double, 4>> sum(node.vertexCount(), {0, 0, 0, 0});
    if (!node.children.empty()) {
      std::vector<double> area, longest;
      vertexAreas(node, area, longest);
      std::vector<double> sorted = longest;
      std::nth_element(sorted.begin(), sorted.begin() + std::ptrdiff_t(sorted.size() / 2), sorted.end());
      const double cell = sorted[sorted.size() / 2];
      // The areas and the finest nodes as levelScanColors takes them; the nearest vertex by brute force.
      for (std::uint32_t c : finestBelow(dag, node)) {
        const PatchNode& child = dag.nodes[c];
        std::vector<double> child_area, child_longest;
        vertexAreas(child, child_area, child_longest);
        for (std::size_t u = 0; u < child.vertexCount(); ++u) {
          if (child_area[u] <= 0) continue;
          std::uint32_t best = 0;
          for (std::uint32_t v = 1; v < node.vertexCount(); ++v) {
            if (d2(node.positions[v], child.positions[u]) < d2(node.positions[best], child.positions[u])) best = v;
          }
          const double distance = std::sqrt(d2(node.positions[best], child.positions[u]));
          if (distance > 2 * cell && distance <= longest[best]) ++far_queries;
          if (distance > longest[best]) continue;
          const Rgba8& col = child.colors[u];
          for (std::size_t ch = 0; ch < 3; ++ch) sum[best][ch] += child_area[u] * srgb8ToLinear(col[ch]);
          sum[best][3] += child_area[u];
        }
      }
    }
    for (std::size_t v = 0; v < node.vertexCount(); ++v) {
      Rgb linear{srgb8ToLinear(node.colors[v][0]), srgb8ToLinear(node.colors[v][1]), srgb8ToLinear(node.colors[v][2])};
      if (!node.children.empty()) ++coarse_vertices;
      if (sum[v][3] > 0) {
        ++coloured;
        for (std::size_t ch = 0; ch < 3; ++ch) linear[ch] = float(sum[v][ch] / sum[v][3]);
      }
      const Rgba8 expected{linearToSrgb8(linear[0]), linearToSrgb8(linear[1]), linearToSrgb8(linear[2]), 255};
      ASSERT_EQ(colors[node.id][v], expected) << "node " << node.id << " (level " << node.level << ") vertex " << v;
    }
  }
  EXPECT_GE(top, 2) << "the relief should give several levels";
  EXPECT_GT(coloured, coarse_vertices * 9 / 10) << "most coarse vertices take the finest surface's colour";
  EXPECT_GT(far_queries, 0u) << "no nearest vertex lay two cells away: the coarse table is untested";
}

}  // namespace
}  // namespace patina::bake::color
