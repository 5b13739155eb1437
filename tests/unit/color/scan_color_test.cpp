// Colour from the scan (issue 16 item 2, color/scan_color.h): Spot's texture transferred to
// its vertices, several materials and atlases, and the errors for textures that are missing,
// outside the upload or ambiguous.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "color/color_space.h"
#include "color/photo_image.h"
#include "color/scan_color.h"
#include "ingest/ingest.h"
#include "ingest/obj_reader.h"

namespace patina::bake::color {
namespace {

namespace fs = std::filesystem;

const fs::path kSpot = fs::path(PATINA_SOURCE_DIR) / "../shared/data/spot";

std::string readAll(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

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
  const std::string bytes = readAll(obj);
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

}  // namespace
}  // namespace patina::bake::color
