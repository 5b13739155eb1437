// Issue 20 item 4: the streamed ingest of binary PLY (ingest/streamed_ply.h) gives exactly the
// in-memory ingest's mesh (positions, normals, colours, triangles), report and errors, and a
// geometry-only bake that routes the hierarchy from it publishes the in-memory path's bytes.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "generate/generate.h"
#include "hierarchy/hierarchy.h"
#include "hierarchy/patch_encoder.h"
#include "ingest/ingest.h"
#include "ingest/streamed_ply.h"
#include "pipeline.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using testsupport::readFile;

struct Scratch {
  fs::path dir;
  explicit Scratch(const std::string& name)
      : dir(fs::temp_directory_path() / ("patina_spillin_" + name + "_" + std::to_string(::getpid()))) {
    fs::remove_all(dir);
    fs::create_directories(dir / "spill");
    fs::create_directories(dir / "published");
  }
  ~Scratch() { fs::remove_all(dir); }
};

void writeFile(const fs::path& file, const std::string& bytes) {
  std::ofstream(file, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

fs::path writeRelief(const fs::path& dir, std::uint64_t triangles) {
  GenerateOptions g;
  g.kind = "relief";
  g.triangles = triangles;
  g.seed = 3;
  auto mesh = generateMesh(g);
  EXPECT_TRUE(mesh.isOk()) << mesh.status().message();
  fs::path file = dir / "relief.ply";
  EXPECT_TRUE(writePly(*mesh, file).isOk());
  return file;
}

template <typename T>
bool sameBytes(const T* a, const std::vector<T>& b, std::size_t n) {
  return n == b.size() && (n == 0 || std::memcmp(a, b.data(), n * sizeof(T)) == 0);
}

// The streamed ingest of `file` against ingestMesh + computeVertexNormals (what the ingest
// stage does): every array bit for bit, and the report but its times.
void expectSameAsInMemory(const fs::path& file, const fs::path& spill) {
  auto streamed = ingestStreamedPly(file, spill);
  ASSERT_TRUE(streamed.isOk()) << streamed.status().message();
  ASSERT_TRUE(streamed->mesh) << file << " was not streamed";
  auto memory = ingestMesh(file);
  ASSERT_TRUE(memory.isOk()) << memory.status().message();
  Mesh& m = memory->mesh;
  if (!m.hasNormals()) m.normals = computeVertexNormals(m);
  const MeshView v = streamed->mesh->view();
  EXPECT_EQ(v.origin, m.origin);
  EXPECT_TRUE(sameBytes(v.positions, m.positions, v.vertex_count));
  EXPECT_TRUE(sameBytes(v.normals, m.normals, v.vertex_count));
  if (m.hasColors()) {
    ASSERT_NE(v.colors, nullptr);
    EXPECT_TRUE(sameBytes(v.colors, m.colors, v.vertex_count));
  } else {
    EXPECT_EQ(v.colors, nullptr);
  }
  EXPECT_TRUE(sameBytes(v.triangles, m.triangles, v.triangle_count));
  nlohmann::json a = streamed->report.toJson(), b = memory->report.toJson();
  for (auto* j : {&a, &b}) {
    j->erase("parseSeconds");
    j->erase("seconds");
  }
  EXPECT_EQ(a, b);
}

TEST(StreamedIngest, givesTheInMemoryMeshAndReportOfAGeneratedRelief) {
  Scratch s("relief");
  expectSameAsInMemory(writeRelief(s.dir, 40000), s.dir / "spill");
  EXPECT_TRUE(fs::is_empty(s.dir / "spill"));  // the arrays' files never have a name
}

// Every repair and measure at once: far from the origin (double coordinates, the origin moved),
// file normals and colours, a face with a repeated index, one of zero area, an unreferenced
// vertex, a boundary and a non-manifold edge (three triangles on one edge).
TEST(StreamedIngest, repairsAndMeasuresAsTheInMemoryIngest) {
  Scratch s("repairs");
  Mesh mesh;
  mesh.origin = {250000.0, -180000.0, 4000.0};
  mesh.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.25f, 0.5f, 1}, {0, 0, 1}, {2, 2, 3}, {3, 3, 4}, {9, 9, 9}};
  mesh.normals.assign(mesh.positions.size(), Vec3f{0, 0, 1});
  mesh.normals[3] = {0.6f, 0, 0.8f};
  for (std::size_t i = 0; i < mesh.positions.size(); ++i)
    mesh.colors.push_back({static_cast<std::uint8_t>(i * 30), 7, 200, 255});
  // 0-1 shared by three triangles; 0 1 0 repeats an index; 4 5 6 lie on one line (zero area); 7
  // is used by none.
  mesh.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}, {0, 1, 0}, {4, 5, 6}, {2, 3, 4}};
  ASSERT_TRUE(writePly(mesh, s.dir / "repairs.ply").isOk());
  expectSameAsInMemory(s.dir / "repairs.ply", s.dir / "spill");
  auto report = ingestStreamedPly(s.dir / "repairs.ply", s.dir / "spill");
  ASSERT_TRUE(report.isOk());
  EXPECT_EQ(report->report.dropped_repeated_index, 1u);
  EXPECT_EQ(report->report.dropped_zero_area, 1u);
  EXPECT_EQ(report->report.unreferenced_vertices, 3u);  // 7, and 5 and 6 of the dropped face
  EXPECT_EQ(report->report.non_manifold_edges, 1u);

  // The same without normals: the area-weighted ones, computed in the stream.
  mesh.normals.clear();
  ASSERT_TRUE(writePly(mesh, s.dir / "no_normals.ply").isOk());
  expectSameAsInMemory(s.dir / "no_normals.ply", s.dir / "spill");
}

std::string header(int vertices, int faces, const std::string& index_type = "int") {
  return "ply\nformat binary_little_endian 1.0\nelement vertex " + std::to_string(vertices) +
         "\nproperty float x\nproperty float y\nproperty float z\nelement face " + std::to_string(faces) +
         "\nproperty list uchar " + index_type + " vertex_indices\nend_header\n";
}

std::string vertexBytes(const std::vector<Vec3f>& points) {
  return {reinterpret_cast<const char*>(points.data()), points.size() * sizeof(Vec3f)};
}

std::string face(const std::vector<std::int32_t>& v) {
  std::string out(1, static_cast<char>(v.size()));
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * 4);
  return out;
}

TEST(StreamedIngest, fanTriangulatesPolygons) {
  Scratch s("fan");
  const std::string quad = header(5, 2) + vertexBytes({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5f, 2, 1}}) +
                           face({0, 1, 2, 3}) + face({3, 2, 4});
  writeFile(s.dir / "quad.ply", quad);
  expectSameAsInMemory(s.dir / "quad.ply", s.dir / "spill");
}

// A malformed file: the in-memory reader's message, naming the file and the element, and
// nothing left in the spill folder.
void expectSameError(const fs::path& file, const fs::path& spill, const std::string& contains) {
  auto streamed = ingestStreamedPly(file, spill);
  auto memory = ingestMesh(file);
  ASSERT_FALSE(memory.isOk());
  ASSERT_FALSE(streamed.isOk()) << file << " was accepted";
  EXPECT_EQ(streamed.status().code(), memory.status().code());
  EXPECT_EQ(streamed.status().message(), memory.status().message());
  EXPECT_NE(streamed.status().message().find(contains), std::string::npos) << streamed.status().message();
  EXPECT_NE(streamed.status().message().find(file.string()), std::string::npos) << streamed.status().message();
  EXPECT_TRUE(fs::is_empty(spill));
}

TEST(StreamedIngest, malformedFilesGiveTheInMemoryErrorAndStoreNothing) {
  Scratch s("malformed");
  const fs::path spill = s.dir / "spill";
  const std::string points = vertexBytes({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}});
  const std::string good = header(4, 2) + points + face({0, 1, 2}) + face({1, 3, 2});
  // Truncated in the faces, and in the vertices.
  writeFile(s.dir / "cut_faces.ply", good.substr(0, good.size() - 6));
  expectSameError(s.dir / "cut_faces.ply", spill, "face 1: file truncated");
  writeFile(s.dir / "cut_vertices.ply", header(4, 2) + points.substr(0, 30));
  expectSameError(s.dir / "cut_vertices.ply", spill, "vertex 2: file truncated");
  // Index out of range, signed and unsigned.
  writeFile(s.dir / "index.ply", header(4, 2) + points + face({0, 1, 2}) + face({1, 4, 2}));
  expectSameError(s.dir / "index.ply", spill, "face 1: vertex index 4 out of range (4 vertices)");
  writeFile(s.dir / "negative.ply", header(4, 1) + points + face({0, -1, 2}));
  expectSameError(s.dir / "negative.ply", spill, "face 0: vertex index -1 out of range");
  writeFile(s.dir / "unsigned.ply", header(4, 1, "uint") + points + face({0, -1, 2}));
  expectSameError(s.dir / "unsigned.ply", spill, "face 0: vertex index 4294967295 out of range");
  // A NaN coordinate, a face of two vertices, data after the last element, all degenerate.
  const float nan = std::nanf("");
  writeFile(s.dir / "nan.ply",
            header(4, 1) + vertexBytes({{0, 0, 0}, {1, nan, 0}, {0, 1, 0}, {1, 1, 0}}) + face({0, 1, 2}));
  expectSameError(s.dir / "nan.ply", spill, "vertex 1: coordinate y is NaN");
  writeFile(s.dir / "two.ply", header(4, 1) + points + face({0, 1}));
  expectSameError(s.dir / "two.ply", spill, "face 0: 2 vertices");
  writeFile(s.dir / "extra.ply", good + "junk");
  expectSameError(s.dir / "extra.ply", spill, "bytes after the last element");
  writeFile(s.dir / "degenerate.ply", header(4, 1) + points + face({0, 0, 2}));
  expectSameError(s.dir / "degenerate.ply", spill, "no triangles (all 1 are degenerate");
}

TEST(StreamedIngest, leavesWhatItDoesNotTakeToTheInMemoryPath) {
  Scratch s("fallback");
  const std::string points = vertexBytes({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}});
  writeFile(s.dir / "ascii.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  std::string uv = header(3, 1);
  uv.insert(uv.find("element face"), "property float u\nproperty float v\n");
  writeFile(s.dir / "uv.ply",
            uv + vertexBytes({{0, 0, 0}, {0, 0, 1}, {0, 1, 0}, {0, 0, 0}, {0, 0, 0}}).substr(0, 60) + face({0, 1, 2}));
  writeFile(s.dir / "tri.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  std::string bad_header = header(3, 1);
  bad_header.replace(bad_header.find("property float y"), 16, "property float x");
  writeFile(s.dir / "twice.ply", bad_header + points + face({0, 1, 2}));
  for (const char* name : {"ascii.ply", "uv.ply", "tri.obj", "twice.ply"}) {
    auto streamed = ingestStreamedPly(s.dir / name, s.dir / "spill");
    ASSERT_TRUE(streamed.isOk()) << name << ": " << streamed.status().message();
    EXPECT_FALSE(streamed->mesh) << name << " was streamed";
  }
  // The in-memory path still names a bad header.
  EXPECT_NE(ingestMesh(s.dir / "twice.ply").status().message().find("given twice"), std::string::npos);
}

// A geometry-only bake (the streamed ingest and the hierarchy routed from its arrays) publishes
// every chunk and index entry of the in-memory path (Mesh in memory, DAG and chunks in memory).
TEST(StreamedIngest, aGeometryOnlyBakePublishesTheInMemoryPathsBytes) {
  Scratch s("bake");
  BakeInputs inputs;
  inputs.mesh = writeRelief(s.dir, 60000);
  auto scene = protocol::parseScene(R"({"version":1,"kind":"object","units":"mm","effects":{}})");
  ASSERT_TRUE(scene.isOk()) << scene.status().message();
  inputs.scene = *scene;
  inputs.out = s.dir / "published" / "v";
  BakeSettings settings;
  settings.hierarchy.max_cell_triangles = 2000;
  settings.hierarchy.root_triangles = 500;
  settings.threads = 2;
  auto reports = runBake(inputs, BakeObserver{}, settings);
  ASSERT_TRUE(reports.isOk()) << reports.status().message();
  ASSERT_EQ((*reports)[0].name, "ingest");
  EXPECT_EQ((*reports)[0].metrics.value("streamed", false), true) << (*reports)[0].metrics.dump();

  auto ingested = ingestMesh(inputs.mesh);
  ASSERT_TRUE(ingested.isOk());
  Mesh mesh = std::move(ingested->mesh);
  if (!mesh.hasNormals()) mesh.normals = computeVertexNormals(mesh);
  HierarchyOptions options = settings.hierarchy;
  options.threads = 2;
  auto dag = buildPatchDag(mesh, options);
  ASSERT_TRUE(dag.isOk());
  dag->has_colors = false;  // no colour effect: the scan's colours are not stored
  PatchEncoding encoding;
  encoding.threads = 1;
  auto model = encodePatchDag(*dag, encoding, "mm");
  ASSERT_TRUE(model.isOk()) << model.status().message();

  const auto published = nlohmann::json::parse(readFile(inputs.out / "index.json"));
  const std::string pack = readFile(inputs.out / "chunks.pack");
  ASSERT_EQ(published["nodes"].size(), model->chunks.size());
  EXPECT_EQ(published["grid"], model->index["grid"]);
  for (std::size_t id = 0; id < model->chunks.size(); ++id) {
    nlohmann::json node = published["nodes"][id];
    const std::size_t offset = node.at("offset").get<std::size_t>();
    node.erase("offset");
    EXPECT_EQ(node, model->index["nodes"][id]) << "node " << id;
    const std::string expected(model->chunks[id].begin(), model->chunks[id].end());
    EXPECT_TRUE(pack.substr(offset, expected.size()) == expected) << "chunk of node " << id << " differs";
  }
}

// With AO and SH traced by blocks from the node store (stageReads drops their mesh), the bake
// of a binary PLY is streamed too, and publishes the bytes of the in-memory path: the same
// relief given as an OBJ (shortest round-trip decimals, so the same floats), which the streamed
// reader does not take.
TEST(StreamedIngest, aBlockedAoBakeIsStreamedAndPublishesTheInMemoryPathsBytes) {
  Scratch s("ao");
  GenerateOptions g;
  g.kind = "relief";
  g.triangles = 20000;
  g.seed = 5;
  auto mesh = generateMesh(g);
  ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
  ASSERT_TRUE(writePly(*mesh, s.dir / "relief.ply").isOk());
  ASSERT_TRUE(writeObj(*mesh, s.dir / "relief.obj").isOk());
  auto scene = protocol::parseScene(
      R"({"version":1,"kind":"object","units":"mm","up":"+y","effects":{"ambientOcclusion":{"rays":16},)"
      R"("shOcclusion":{"order":1,"rays":16}}})");
  ASSERT_TRUE(scene.isOk()) << scene.status().message();
  BakeSettings settings;
  settings.hierarchy.max_cell_triangles = 2000;
  settings.hierarchy.root_triangles = 500;
  settings.lighting_blocks.block_triangles = 5000;  // several blocks, a halo and a far field
  settings.lighting_blocks.far_triangles = 2000;
  settings.threads = 2;
  std::map<std::string, std::string> published;
  for (const char* name : {"relief.ply", "relief.obj"}) {
    BakeInputs inputs;
    inputs.mesh = s.dir / name;
    inputs.scene = *scene;
    inputs.out = s.dir / "published" / name;
    auto reports = runBake(inputs, BakeObserver{}, settings);
    ASSERT_TRUE(reports.isOk()) << name << ": " << reports.status().message();
    ASSERT_EQ((*reports)[0].name, "ingest");
    EXPECT_EQ((*reports)[0].metrics.value("streamed", false), std::string(name) == "relief.ply")
        << name << ": " << (*reports)[0].metrics.dump();
    published[name] = readFile(inputs.out / "chunks.pack");
    ASSERT_FALSE(published[name].empty()) << name;
    auto index = nlohmann::json::parse(readFile(inputs.out / "index.json"));
    bool has_ao = false;
    for (const auto& a : index.at("attributes")) has_ao = has_ao || a.value("name", "") == "ao";
    EXPECT_TRUE(has_ao) << name << ": " << index.at("attributes").dump();
  }
  EXPECT_TRUE(published["relief.ply"] == published["relief.obj"]) << "the streamed bake's chunks differ";
}

}  // namespace
}  // namespace patina::bake
