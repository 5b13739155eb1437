// glTF 2.0 / GLB input (issue 16): files written here by hand (a small builder of JSON + one
// binary buffer), a Draco GLB from the project's own exporter, and Spot converted OBJ -> GLB by
// Debian's Blender headless, each read through the real ingest.
#include "ingest/gltf_reader.h"

#include <cmath>
#include <cstdlib>
#include <map>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "color/color_space.h"
#include "color/photo_image.h"
#include "export/glb_writer.h"
#include "ingest/ingest.h"
#include "ingest_test_util.h"
#include "patina/protocol/scan_archive.h"

namespace patina::bake {
namespace {

using Json = nlohmann::json;
using protocol::StatusCode;
using testing::ScratchDir;
namespace fs = std::filesystem;

constexpr int kFloat = 5126, kU8 = 5121, kU16 = 5123, kU32 = 5125;

// A glTF document with one buffer, built view by view.
struct Gltf {
  Json doc = {{"asset", {{"version", "2.0"}}}};
  std::string bin;

  template <typename T>
  int view(const std::vector<T>& data) {
    while (bin.size() % 4 != 0) bin.push_back('\0');
    const std::size_t offset = bin.size();
    bin.append(reinterpret_cast<const char*>(data.data()), data.size() * sizeof(T));
    doc["bufferViews"].push_back({{"buffer", 0}, {"byteOffset", offset}, {"byteLength", data.size() * sizeof(T)}});
    return int(doc["bufferViews"].size()) - 1;
  }
  int accessor(int view, int component, std::size_t count, const char* type, bool normalized = false) {
    Json a = {{"bufferView", view}, {"componentType", component}, {"count", count}, {"type", type}};
    if (normalized) a["normalized"] = true;
    doc["accessors"].push_back(a);
    return int(doc["accessors"].size()) - 1;
  }
  int positions(const std::vector<float>& xyz) { return accessor(view(xyz), kFloat, xyz.size() / 3, "VEC3"); }
  // A mesh of one primitive per entry and a node drawing it; returns the node.
  int mesh(const std::vector<Json>& primitives, const Json& node_extra = Json::object()) {
    doc["meshes"].push_back({{"primitives", primitives}});
    Json node = node_extra;
    node["mesh"] = doc["meshes"].size() - 1;
    doc["nodes"].push_back(node);
    return int(doc["nodes"].size()) - 1;
  }
  void scene(const std::vector<int>& roots) {
    doc["scenes"] = Json::array({{{"nodes", roots}}});
    doc["scene"] = 0;
  }
  std::string glb() {
    Json d = doc;
    if (!bin.empty()) d["buffers"] = Json::array({{{"byteLength", bin.size()}}});
    std::string j = d.dump();
    while (j.size() % 4 != 0) j.push_back(' ');
    std::string b = bin;
    while (b.size() % 4 != 0) b.push_back('\0');
    std::string out = "glTF";
    auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
    u32(2);
    u32(std::uint32_t(12 + 8 + j.size() + (b.empty() ? 0 : 8 + b.size())));
    u32(std::uint32_t(j.size()));
    u32(0x4E4F534A);
    out += j;
    if (!b.empty()) {
      u32(std::uint32_t(b.size()));
      u32(0x004E4942);
      out += b;
    }
    return out;
  }
  // .gltf + .bin in `dir`; returns the .gltf.
  fs::path files(const ScratchDir& dir, const std::string& name, const std::string& bin_uri = "scan.bin") {
    Json d = doc;
    d["buffers"] = Json::array({{{"byteLength", bin.size()}, {"uri", bin_uri}}});
    dir.write("scan.bin", bin);
    return dir.write(name, d.dump(1));
  }
};

Json triangle(int position, int indices = -1, int mode = -1) {
  Json p = {{"attributes", {{"POSITION", position}}}};
  if (indices >= 0) p["indices"] = indices;
  if (mode >= 0) p["mode"] = mode;
  return p;
}

// With PATINA_GLTF_CORPUS set, every GLB a test ingests is also written there: how the fuzzer's
// seed corpus (tests/fuzz/corpus/gltf) was made.
protocol::StatusOr<IngestResult> ingestGlb(const std::string& bytes, const std::string& name = "scan.glb") {
  if (const char* corpus = std::getenv("PATINA_GLTF_CORPUS")) {
    static int n = 0;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::ofstream(fs::path(corpus) / (std::string(info->name()) + "-" + std::to_string(n++) + ".glb"), std::ios::binary)
        << bytes;
  }
  return ingestMeshBytes(bytes, name);
}

Vec3d world(const Mesh& m, std::uint32_t v) {
  return {m.origin[0] + m.positions[v][0], m.origin[1] + m.positions[v][1], m.origin[2] + m.positions[v][2]};
}

TEST(Gltf, readsAnIndexedGlbOfTwoTriangles) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
  const int i = g.accessor(g.view(std::vector<std::uint16_t>{0, 1, 2, 0, 2, 3}), kU16, 6, "SCALAR");
  g.scene({g.mesh({triangle(p, i)})});
  auto r = ingestGlb(g.glb());
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "glb");
  EXPECT_EQ(r->report.vertices, 4u);
  EXPECT_EQ(r->report.triangles, 2u);
  EXPECT_EQ(r->report.boundary_edges, 4u);
  EXPECT_FALSE(r->report.has_colors);
  EXPECT_EQ(r->report.bbox_max, (Vec3d{1, 1, 0}));
}

TEST(Gltf, composesNodeTransformsDownTheHierarchy) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  // parent: translation (10, 0, 0) by a column-major matrix; child: scale 2, rotation 90° about z.
  const int child = g.mesh({triangle(p)}, {{"scale", {2, 2, 2}}, {"rotation", {0, 0, std::sqrt(0.5), std::sqrt(0.5)}}});
  g.doc["nodes"].push_back({{"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 10, 0, 0, 1}}, {"children", {child}}});
  g.scene({int(g.doc["nodes"].size()) - 1});
  auto r = ingestGlb(g.glb());
  ASSERT_TRUE(r.isOk()) << r.status().message();
  const Mesh& m = r->mesh;
  ASSERT_EQ(m.triangles.size(), 1u);
  // (1,0,0) -> rotated (0,1,0) -> scaled (0,2,0) -> translated (10,2,0).
  const Vec3d b = world(m, m.triangles[0][1]);
  EXPECT_NEAR(b[0], 10, 1e-5);
  EXPECT_NEAR(b[1], 2, 1e-5);
  const Vec3d c = world(m, m.triangles[0][2]);
  EXPECT_NEAR(c[0], 8, 1e-5);
  EXPECT_NEAR(c[1], 0, 1e-5);
}

// z of the triangle's normal (counter-clockwise seen from +z is positive).
double normalZ(const Mesh& m, const Triangle& t) {
  const Vec3d a = world(m, t[0]), b = world(m, t[1]), c = world(m, t[2]);
  return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

TEST(Gltf, aMirroringTransformFlipsTheWinding) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int plain = g.mesh({triangle(p)}, {{"translation", {0, 0, 5}}});
  const int mirrored = g.mesh({triangle(p)}, {{"scale", {-1, 1, 1}}});
  g.scene({plain, mirrored});
  auto r = ingestGlb(g.glb());
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_EQ(r->mesh.triangles.size(), 2u);
  // The mirror x -> -x turns the triangle over; the flipped winding keeps it facing +z.
  EXPECT_GT(normalZ(r->mesh, r->mesh.triangles[0]), 0);
  EXPECT_GT(normalZ(r->mesh, r->mesh.triangles[1]), 0);
}

TEST(Gltf, mergesPrimitivesAndConvertsStripsAndFans) {
  Gltf g;
  const int quad = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0});
  const int fan = g.positions({0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1});
  const int i8 = g.accessor(g.view(std::vector<std::uint8_t>{0, 1, 2}), kU8, 3, "SCALAR");
  const int i32 = g.accessor(g.view(std::vector<std::uint32_t>{1, 3, 2}), kU32, 3, "SCALAR");
  g.doc["scene"] = 0;
  g.doc["scenes"] =
      Json::array({{{"nodes",
                     {g.mesh({triangle(quad, -1, 5), triangle(fan, -1, 6)}),
                      g.mesh({triangle(quad, i8), triangle(quad, i32)}, {{"translation", {0, 0, 2}}})}}}});
  auto r = ingestGlb(g.glb());
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 2u + 2u + 1u + 1u);
  EXPECT_EQ(r->report.vertices, 12u);
  for (const Triangle& t : r->mesh.triangles) EXPECT_GT(normalZ(r->mesh, t), 0);  // strips keep their winding
}

TEST(Gltf, refusesPointsAndLinesNamingThePrimitive) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  g.scene({g.mesh({triangle(p), triangle(p, -1, 1)})});
  auto r = ingestGlb(g.glb());
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), StatusCode::kUnsupported);
  EXPECT_EQ(r.status().message(),
            "scan.glb: meshes[0].primitives[1].mode: 1 (LINES): only triangles are read (TRIANGLES, TRIANGLE_STRIP, "
            "TRIANGLE_FAN)");
}

TEST(Gltf, noSceneDrawsEveryRootNodeOnce) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int child = g.mesh({triangle(p)}, {{"translation", {0, 0, 1}}});
  g.doc["nodes"].push_back({{"children", {child}}, {"mesh", 0}, {"translation", {0, 0, 3}}});
  auto r = ingestGlb(g.glb());
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, 2u);  // the root's own, and the child's (not also as a root)
  EXPECT_DOUBLE_EQ(r->report.bbox_max[2], 4.0);
}

TEST(Gltf, keepsColor0AsSrgbTimesTheBaseColorFactor) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int c = g.accessor(g.view(std::vector<std::uint8_t>{255, 0, 0, 255, 0, 255, 0, 255, 0, 0, 255, 255}), kU8, 3,
                           "VEC4", true);
  const int p2 = g.positions({0, 0, 1, 1, 0, 1, 0, 1, 1});
  const int cf = g.accessor(g.view(std::vector<float>{0.5f, 0.5f, 0.5f, 1, 1, 1, 0, 0, 0}), kFloat, 3, "VEC3");
  g.doc["materials"] = Json::array({{{"pbrMetallicRoughness", {{"baseColorFactor", {1, 0.5, 1, 1}}}}}});
  Json a = triangle(p), b = triangle(p2), plain = triangle(g.positions({0, 0, 2, 1, 0, 2, 0, 1, 2}));
  a["attributes"]["COLOR_0"] = c;
  b["attributes"]["COLOR_0"] = cf;
  b["material"] = 0;
  plain["material"] = 0;
  g.scene({g.mesh({a, b, plain})});
  auto r = ingestGlb(g.glb());
  ASSERT_TRUE(r.isOk()) << r.status().message();
  ASSERT_TRUE(r->report.has_colors);
  EXPECT_EQ(r->report.color_source, "vertex");
  const Mesh& m = r->mesh;
  EXPECT_EQ(m.colors[m.triangles[0][0]], (Rgba8{255, 0, 0, 255}));
  EXPECT_EQ(m.colors[m.triangles[0][2]], (Rgba8{0, 0, 255, 255}));
  // linear 0.5 -> sRGB 188; times the factor's 0.5 green -> linear 0.25 -> 137.
  EXPECT_EQ(m.colors[m.triangles[1][0]], (Rgba8{188, 137, 188, 255}));
  // no COLOR_0: the material's factor (linear 0.5 green -> 188).
  EXPECT_EQ(m.colors[m.triangles[2][1]], (Rgba8{255, 188, 255, 255}));
}

// A textured quad: TEXCOORD_0 over a 2x2 image whose left column is red and right is blue.
Gltf texturedQuad(const Json& image, const std::vector<double>& factor = {1, 1, 1, 1}) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0});
  const int uv =
      g.accessor(g.view(std::vector<float>{0.25f, 0.5f, 0.75f, 0.5f, 0.75f, 0.5f, 0.25f, 0.5f}), kFloat, 4, "VEC2");
  const int i = g.accessor(g.view(std::vector<std::uint16_t>{0, 1, 2, 0, 2, 3}), kU16, 6, "SCALAR");
  g.doc["images"] = Json::array({image});
  g.doc["textures"] = Json::array({{{"source", 0}}});
  g.doc["materials"] =
      Json::array({{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}, {"baseColorFactor", factor}}}}});
  Json prim = triangle(p, i);
  prim["attributes"]["TEXCOORD_0"] = uv;
  prim["material"] = 0;
  g.scene({g.mesh({prim})});
  return g;
}

void writeRedBlue(const fs::path& file) {
  color::PhotoImage img;
  img.width = img.height = 2;
  img.rgb = {1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 0, 1};
  ASSERT_TRUE(color::writePhoto(img, file).isOk());
}

TEST(Gltf, externalBaseColorTextureBecomesVertexColour) {
  ScratchDir dir;
  writeRedBlue(dir.path() / "tex.png");
  Gltf g = texturedQuad({{"uri", "tex.png"}});
  auto r = ingestMesh(g.files(dir, "scan.gltf"));
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.format, "gltf");
  EXPECT_EQ(r->report.color_source, "texture");
  EXPECT_EQ(r->report.texture["textures"][0]["file"], "tex.png");
  const Mesh& m = r->mesh;
  // u 0.25 samples the red column's centre, 0.75 the blue one's (the footprint blurs a little).
  EXPECT_GT(m.colors[0][0], m.colors[0][2] + 80);
  EXPECT_GT(m.colors[1][2], m.colors[1][0] + 80);
}

TEST(Gltf, embeddedTextureTimesTheFactor) {
  ScratchDir dir;
  writeRedBlue(dir.path() / "tex.png");
  std::ifstream in(dir.path() / "tex.png", std::ios::binary);
  const std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<Mesh> meshes;
  for (double factor : {1.0, 0.5}) {
    Gltf g = texturedQuad(Json::object(), {factor, 1, 1, 1});
    const int view = g.view(std::vector<char>(png.begin(), png.end()));
    g.doc["images"][0] = {{"bufferView", view}, {"mimeType", "image/png"}};
    auto r = ingestMesh(dir.write("scan.glb", g.glb()));
    ASSERT_TRUE(r.isOk()) << r.status().message();
    EXPECT_EQ(r->report.color_source, "texture");
    EXPECT_EQ(r->report.texture["textures"][0]["file"], "images[0] (embedded image/png)");
    meshes.push_back(r->mesh);
  }
  // The factor multiplies the texture's linear red and nothing else.
  const double ratio = color::srgb8ToLinear(meshes[1].colors[0][0]) / color::srgb8ToLinear(meshes[0].colors[0][0]);
  EXPECT_NEAR(ratio, 0.5, 0.03);
  EXPECT_EQ(meshes[1].colors[1][2], meshes[0].colors[1][2]);
}

TEST(Gltf, aZipOfGltfBinAndImageIsOneMesh) {
  ScratchDir dir;
  fs::create_directories(dir.path() / "in/textures");
  writeRedBlue(dir.path() / "in/textures/tex.png");
  Gltf g = texturedQuad({{"uri", "textures/tex.png"}});
  Json d = g.doc;
  d["buffers"] = Json::array({{{"byteLength", g.bin.size()}, {"uri", "scan.bin"}}});
  dir.write("in/scan.bin", g.bin);
  dir.write("in/scan.gltf", d.dump());
  const std::string zip =
      "cd '" + (dir.path() / "in").string() + "' && zip -q -r ../scan.zip scan.gltf scan.bin textures";
  ASSERT_EQ(std::system(zip.c_str()), 0);
  auto entries = protocol::unpackScanArchive(dir.path() / "scan.zip", "scan.zip", dir.path() / "out");
  ASSERT_TRUE(entries.isOk()) << entries.status().message();
  auto mesh = protocol::scanArchiveMesh(*entries, "scan.zip");
  ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
  EXPECT_EQ(*mesh, "scan.gltf");
  auto r = ingestMesh(dir.path() / "out" / *mesh);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.color_source, "texture");
  EXPECT_EQ(r->report.triangles, 2u);
}

TEST(Gltf, dracoGlbFromTheExporterIngestsToTheSameMesh) {
  CutMesh mesh;
  const int n = 12;
  for (int y = 0; y <= n; ++y) {
    for (int x = 0; x <= n; ++x) {
      mesh.positions.push_back({float(x), float(y), float(std::sin(x * 0.5) * std::cos(y * 0.5))});
      mesh.normals.push_back({0, 0, 1});
      mesh.colors.push_back({std::uint8_t(x * 20), std::uint8_t(y * 20), 128, 255});
    }
  }
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const std::uint32_t a = std::uint32_t(y * (n + 1) + x), b = a + 1, c = a + std::uint32_t(n + 1), d = c + 1;
      mesh.triangles.push_back({a, b, d});
      mesh.triangles.push_back({a, d, c});
    }
  }
  GlbFrame frame;
  frame.metres_per_unit = 1;
  frame.grid = {16, {0, 0, -1}, 16, 16.0 / 65535};
  auto glb = encodeGlb(mesh, frame, Json::object());
  ASSERT_TRUE(glb.isOk()) << glb.status().message();
  auto r = ingestGlb(glb->bytes);
  ASSERT_TRUE(r.isOk()) << r.status().message();
  EXPECT_EQ(r->report.triangles, mesh.triangles.size());
  EXPECT_EQ(r->report.vertices, mesh.positions.size());
  EXPECT_EQ(r->report.boundary_edges, 4u * n);
  ASSERT_TRUE(r->report.has_colors);
  // Every vertex is one of the mesh's, within the quantisation step, with its colour.
  for (std::size_t v = 0; v < r->mesh.positions.size(); ++v) {
    const Vec3d p = world(r->mesh, std::uint32_t(v));
    const int x = int(std::lround(p[0])), y = int(std::lround(p[1]));
    ASSERT_TRUE(x >= 0 && x <= n && y >= 0 && y <= n);
    const std::size_t k = std::size_t(y * (n + 1) + x);
    EXPECT_NEAR(p[0], mesh.positions[k][0], 1e-3);
    EXPECT_NEAR(p[2], mesh.positions[k][2], 1e-3);
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(r->mesh.colors[v][std::size_t(c)], mesh.colors[k][std::size_t(c)], 1);
  }
}

// --- bad input: each a clear error naming the file and the JSON path, nothing returned ---

void expectError(const protocol::StatusOr<IngestResult>& r, StatusCode code, const std::string& message) {
  ASSERT_FALSE(r.isOk());
  EXPECT_EQ(r.status().code(), code) << r.status().message();
  EXPECT_EQ(r.status().message(), message);
}

TEST(GltfBadInput, accessorBeyondItsBufferView) {
  Gltf g;
  const int v = g.view(std::vector<float>(9, 0.0f));
  const int p = g.accessor(v, kFloat, 4, "VEC3");  // 48 bytes from a 36-byte view
  g.scene({g.mesh({triangle(g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0})), triangle(p)})});
  expectError(ingestGlb(g.glb()), StatusCode::kInvalidArgument,
              "scan.glb: meshes[0].primitives[1].attributes.POSITION: accessor 0 reads bytes 0..48 of bufferView 0 "
              "(36 bytes)");
}

TEST(GltfBadInput, bufferViewBeyondItsBuffer) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  g.doc["bufferViews"][0]["byteLength"] = 400;
  g.scene({g.mesh({triangle(p)})});
  expectError(ingestGlb(g.glb()), StatusCode::kInvalidArgument,
              "scan.glb: bufferViews[0]: bytes 0..400 of buffer 0 (36 bytes)");
}

TEST(GltfBadInput, uriOutsideTheUpload) {
  ScratchDir dir;
  Gltf g;
  g.scene({g.mesh({triangle(g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}))})});
  expectError(ingestMesh(g.files(dir, "a.gltf", "../scan.bin")), StatusCode::kInvalidArgument,
              (dir.path() / "a.gltf").string() +
                  ": buffers[0].uri: '../scan.bin': outside the upload (names may not climb out of its folder)");
  expectError(ingestMesh(g.files(dir, "b.gltf", "/etc/passwd")), StatusCode::kInvalidArgument,
              (dir.path() / "b.gltf").string() +
                  ": buffers[0].uri: '/etc/passwd': an absolute path (the scan's files must be relative to it)");
  expectError(ingestMesh(g.files(dir, "c.gltf", "http://example.com/scan.bin")), StatusCode::kInvalidArgument,
              (dir.path() / "c.gltf").string() +
                  ": buffers[0].uri: 'http://example.com/scan.bin': a URL (only files inside the upload are read)");
  Gltf t = texturedQuad({{"uri", "..%2Fsecret.png"}});
  expectError(ingestMesh(t.files(dir, "d.gltf")), StatusCode::kInvalidArgument,
              (dir.path() / "d.gltf").string() +
                  ": images[0].uri: '../secret.png': outside the upload (names may not climb out of its folder)");
}

TEST(GltfBadInput, missingBufferAndImageFiles) {
  ScratchDir dir;
  Gltf g;
  g.scene({g.mesh({triangle(g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}))})});
  const fs::path a = g.files(dir, "a.gltf", "gone.bin");
  expectError(ingestMesh(a), StatusCode::kNotFound,
              a.string() + ": buffers[0].uri: buffer 'gone.bin': no such file in the upload");
  Gltf t = texturedQuad({{"uri", "gone.png"}});
  const fs::path b = t.files(dir, "b.gltf");
  expectError(ingestMesh(b), StatusCode::kNotFound,
              b.string() + ": images[0].uri: texture 'gone.png': no such file in the upload");
  // Bytes with no upload folder: an external buffer cannot be read.
  Json d = g.doc;
  d["buffers"] = Json::array({{{"byteLength", g.bin.size()}, {"uri", "scan.bin"}}});
  expectError(ingestMeshBytes(d.dump(), "m.gltf"), StatusCode::kInvalidArgument,
              "m.gltf: buffers[0].uri: 'scan.bin': an external buffer, and no upload folder to read it from");
}

TEST(GltfBadInput, unsupportedRequiredExtension) {
  Gltf g;
  g.scene({g.mesh({triangle(g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}))})});
  g.doc["extensionsRequired"] = {"KHR_draco_mesh_compression", "KHR_texture_transform"};
  expectError(ingestGlb(g.glb()), StatusCode::kUnsupported,
              "scan.glb: extensionsRequired[1]: 'KHR_texture_transform' is not supported (Patina reads "
              "KHR_draco_mesh_compression, KHR_mesh_quantization and KHR_materials_unlit)");
}

TEST(GltfBadInput, wrongMagicVersionAndTruncatedGlb) {
  Gltf g;
  g.scene({g.mesh({triangle(g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}))})});
  const std::string glb = g.glb();
  expectError(ingestGlb(glb.substr(0, glb.size() - 10)), StatusCode::kInvalidArgument,
              "scan.glb: truncated GLB: the header says " + std::to_string(glb.size()) + " bytes, the file has " +
                  std::to_string(glb.size() - 10));
  expectError(ingestGlb(glb.substr(0, 9)), StatusCode::kInvalidArgument,
              "scan.glb: truncated GLB: 9 bytes, shorter than the 12-byte header");
  std::string v1 = glb;
  v1[4] = 1;
  expectError(ingestGlb(v1), StatusCode::kUnsupported, "scan.glb: GLB version 1 (only glTF 2.0 is read)");
  std::string chunk = glb;
  chunk[12] = '\xff';  // JSON chunk longer than the file
  auto r = ingestGlb(chunk);
  ASSERT_FALSE(r.isOk());
  EXPECT_NE(r.status().message().find("scan.glb: truncated GLB: the JSON chunk says"), std::string::npos)
      << r.status().message();
  // Not glTF JSON at all.
  expectError(ingestMeshBytes("{\"asset\": 3}", "x.gltf"), StatusCode::kInvalidArgument,
              "x.gltf: asset.version: missing (not a glTF 2.0 file)");
  expectError(ingestMeshBytes("{ oops", "x.gltf"), StatusCode::kInvalidArgument,
              "x.gltf: not glTF (the file is not valid JSON)");
}

TEST(GltfBadInput, indexBeyondTheVertices) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int i = g.accessor(g.view(std::vector<std::uint16_t>{0, 1, 3}), kU16, 3, "SCALAR");
  g.scene({g.mesh({triangle(p, i)})});
  expectError(ingestGlb(g.glb()), StatusCode::kInvalidArgument,
              "scan.glb: meshes[0].primitives[0].indices: index 2 is 3, beyond the 3 vertices of POSITION");
}

TEST(GltfBadInput, nonFinitePositionsAndCycles) {
  Gltf g;
  const int p = g.positions({0, 0, 0, 1, NAN, 0, 0, 1, 0});
  g.scene({g.mesh({triangle(p)})});
  expectError(ingestGlb(g.glb()), StatusCode::kInvalidArgument,
              "scan.glb: meshes[0].primitives[0].attributes.POSITION: vertex 1: y is NaN");
  Gltf c;
  const int n = c.mesh({triangle(c.positions({0, 0, 0, 1, 0, 0, 0, 1, 0}))});
  c.doc["nodes"][n]["children"] = {n};
  c.scene({n});
  expectError(ingestGlb(c.glb()), StatusCode::kInvalidArgument,
              "scan.glb: nodes[0]: reached twice (the node hierarchy must be a tree)");
}

TEST(GltfBadInput, positionsWithoutABufferViewAndSparseAccessors) {
  Gltf g;
  g.doc["accessors"].push_back({{"componentType", kFloat}, {"count", 3000000000u}, {"type", "VEC3"}});
  g.scene({g.mesh({triangle(0)})});
  g.view(std::vector<float>{0});  // a buffer, so the GLB has its BIN chunk
  expectError(ingestGlb(g.glb()), StatusCode::kInvalidArgument,
              "scan.glb: meshes[0].primitives[0].attributes.POSITION: accessor 0 has no bufferView (every position "
              "would be 0)");
  Gltf s;
  const int p = s.positions({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const int idx = s.view(std::vector<std::uint32_t>{0});
  const int val = s.view(std::vector<float>{0, 0, 1});
  s.doc["accessors"][p]["sparse"] = {
      {"count", 1}, {"indices", {{"bufferView", idx}, {"componentType", kU32}}}, {"values", {{"bufferView", val}}}};
  s.scene({s.mesh({triangle(p)})});
  expectError(ingestGlb(s.glb()), StatusCode::kUnsupported,
              "scan.glb: meshes[0].primitives[0].attributes.POSITION: accessor 0 is sparse (not read)");
}

// --- Spot (OBJ + texture) converted to GLB by Blender, headless ---

// Debian 12's blender 3.4 still says np.bool, which NumPy 1.24 removed: given back first (as
// tests/export does). The OBJ names no material: the script gives it one with the texture.
const char* const kBlenderScript = R"(
import bpy, sys
import numpy
if not hasattr(numpy, 'bool'): numpy.bool = bool
obj, png, out = sys.argv[sys.argv.index('--') + 1:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.wm.obj_import(filepath=obj)
ob = [o for o in bpy.context.scene.objects if o.type == 'MESH'][0]
mat = bpy.data.materials.new('spot')
mat.use_nodes = True
bsdf = mat.node_tree.nodes['Principled BSDF']
tex = mat.node_tree.nodes.new('ShaderNodeTexImage')
tex.image = bpy.data.images.load(png)
mat.node_tree.links.new(tex.outputs['Color'], bsdf.inputs['Base Color'])
ob.data.materials.clear()
ob.data.materials.append(mat)
bpy.ops.export_scene.gltf(filepath=out, export_format='GLB', export_draco_mesh_compression_enable=False)
print('PATINA_DONE')
)";

TEST(GltfSpot, blenderGlbIngestsToTheObjsTrianglesAndColours) {
  const fs::path spot = fs::path(PATINA_SOURCE_DIR) / "../shared/data/spot";
  ASSERT_TRUE(fs::exists(spot / "spot_triangulated.obj")) << spot << " is missing (../shared/data)";
  ASSERT_EQ(std::system("command -v blender > /dev/null"), 0)
      << "Debian's blender is required (deploy/install-deps.sh)";
  ScratchDir dir;
  dir.write("convert.py", kBlenderScript);
  const fs::path glb = dir.path() / "spot.glb";
  const std::string cmd = "blender -b --factory-startup --python '" + (dir.path() / "convert.py").string() + "' -- '" +
                          (spot / "spot_triangulated.obj").string() + "' '" + (spot / "spot_texture.png").string() +
                          "' '" + glb.string() + "' > '" + (dir.path() / "blender.log").string() + "' 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  ASSERT_TRUE(fs::exists(glb)) << "Blender wrote no GLB";
  // The GLB holds its texture; its folder only the GLB (nothing to pick up beside it).
  auto from_glb = ingestMesh(glb);
  ASSERT_TRUE(from_glb.isOk()) << from_glb.status().message();
  auto from_obj = ingestMesh(spot / "spot_triangulated.obj");
  ASSERT_TRUE(from_obj.isOk()) << from_obj.status().message();
  EXPECT_EQ(from_glb->report.format, "glb");
  EXPECT_EQ(from_glb->report.color_source, "texture");
  EXPECT_EQ(from_glb->report.triangles, from_obj->report.triangles);
  EXPECT_EQ(from_glb->report.vertices, from_obj->report.vertices);  // seams merged back
  // Same colours: each OBJ vertex against the GLB vertex at its position (Blender turns y-up
  // into z-up on import and back on export, exactly).
  const Mesh& a = from_obj->mesh;
  const Mesh& b = from_glb->mesh;
  std::map<std::array<long, 3>, std::uint32_t> at;
  auto key = [](const Vec3d& p) {
    return std::array<long, 3>{std::lround(p[0] * 1e4), std::lround(p[1] * 1e4), std::lround(p[2] * 1e4)};
  };
  for (std::uint32_t v = 0; v < b.positions.size(); ++v) at[key(world(b, v))] = v;
  double sum = 0, worst = 0;
  std::size_t matched = 0;
  for (std::uint32_t v = 0; v < a.positions.size(); ++v) {
    auto it = at.find(key(world(a, v)));
    if (it == at.end()) continue;
    ++matched;
    auto lin = [](const Rgba8& c) {
      return color::Rgb{color::srgb8ToLinear(c[0]), color::srgb8ToLinear(c[1]), color::srgb8ToLinear(c[2])};
    };
    const double de = color::deltaE76(lin(a.colors[v]), lin(b.colors[it->second]));
    sum += de;
    worst = std::max(worst, de);
  }
  EXPECT_EQ(matched, a.positions.size());
  const double mean = sum / double(std::max<std::size_t>(matched, 1));
  std::printf("Spot OBJ vs Blender GLB: %llu triangles, %zu vertices matched, mean dE*ab %.3f, max %.3f\n",
              static_cast<unsigned long long>(from_glb->report.triangles), matched, mean, worst);
  EXPECT_LT(mean, 0.5);
}

}  // namespace
}  // namespace patina::bake
