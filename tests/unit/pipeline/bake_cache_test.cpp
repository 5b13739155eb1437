// The bake cache (issue 7 "changing only ambientOcclusion.rays re-runs only that stage", issue 4
// "POST /bake reruns only what changed"): real bakes of a generated mesh into real cache files.
#include "bake_cache.h"

#include <draco/compression/decode.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "color/synthetic_photos.h"
#include "generate/generate.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr const char* kAoAndSh =
    R"({"version":1,"kind":"object","units":"mm","effects":{"ambientOcclusion":{"rays":16},"shOcclusion":{"order":1,"rays":16}}})";
constexpr const char* kAo32AndSh =
    R"({"version":1,"kind":"object","units":"mm","effects":{"ambientOcclusion":{"rays":32},"shOcclusion":{"order":1,"rays":16}}})";
constexpr const char* kAoOnly =
    R"({"version":1,"kind":"object","units":"mm","effects":{"ambientOcclusion":{"rays":16}}})";

// Every node's chunk and the index of a published model file.
struct Published {
  json index;
  std::vector<std::string> chunks;
};

Published readModel(const fs::path& file) {
  Published out;
  auto model = catalog::ModelFile::open(file);
  EXPECT_TRUE(model.isOk()) << model.status().message();
  if (!model.isOk()) return out;
  out.index = json::parse((*model)->indexJson());
  for (const auto& node : out.index["nodes"]) {
    auto chunk = (*model)->chunk(node["id"].get<std::int64_t>());
    EXPECT_TRUE(chunk.isOk());
    out.chunks.push_back(chunk.isOk() ? *chunk->bytes : std::string());
  }
  return out;
}

// Per patch, the set of (decoded position, attribute value) byte strings of attribute `name`:
// what a client gets for that attribute, independent of Draco's point order.
std::vector<std::set<std::string>> decodedAttribute(const Published& model, const std::string& name) {
  std::vector<std::set<std::string>> out;
  int id = -1;
  for (const auto& a : model.index["attributes"])
    if (a["name"] == name) id = a["dracoId"];
  EXPECT_GE(id, 0) << "no attribute " << name;
  if (id < 0) return out;
  for (const auto& node : model.index["nodes"]) {
    const std::string& chunk = model.chunks[node["id"].get<std::size_t>()];
    for (const auto& patch : node["patches"]) {
      draco::DecoderBuffer buffer;
      buffer.Init(chunk.data() + patch["offset"].get<std::size_t>(), patch["size"].get<std::size_t>());
      draco::Decoder decoder;
      auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
      EXPECT_TRUE(mesh.ok());
      if (!mesh.ok()) return out;
      const draco::PointAttribute* pos = mesh.value()->GetNamedAttribute(draco::GeometryAttribute::POSITION);
      const draco::PointAttribute* att = mesh.value()->GetAttributeByUniqueId(std::uint32_t(id));
      EXPECT_NE(att, nullptr);
      if (!att || !pos) return out;
      std::set<std::string> values;
      for (draco::PointIndex i(0); i < mesh.value()->num_points(); ++i) {
        std::string v(pos->byte_stride() + att->byte_stride(), '\0');
        pos->GetMappedValue(i, v.data());
        att->GetMappedValue(i, v.data() + pos->byte_stride());
        values.insert(v);
      }
      out.push_back(std::move(values));
    }
  }
  return out;
}

// The stats table of a model file: stage -> metrics.
std::map<std::string, json> statsOf(const fs::path& file) {
  std::map<std::string, json> out;
  sqlite3* db = nullptr;
  sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "SELECT stage, metrics FROM stats", -1, &s, nullptr);
  while (sqlite3_step(s) == SQLITE_ROW) {
    out[reinterpret_cast<const char*>(sqlite3_column_text(s, 0))] =
        json::parse(reinterpret_cast<const char*>(sqlite3_column_text(s, 1)));
  }
  sqlite3_finalize(s);
  sqlite3_close_v2(db);
  return out;
}

class BakeCacheTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("patina_bake_cache_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto mesh = generateMesh({"relief", 12000, 5});
    ASSERT_TRUE(mesh.isOk()) << mesh.status().message();
    mesh_ = *mesh;
    ASSERT_TRUE(writePly(mesh_, dir_ / "relief.ply").isOk());
  }
  void TearDown() override { fs::remove_all(dir_); }

  BakeInputs inputs(const char* scene_json, const std::string& out, bool cached = true) {
    BakeInputs in;
    in.mesh = dir_ / "relief.ply";
    in.out = dir_ / out;
    auto scene = protocol::parseScene(scene_json);
    EXPECT_TRUE(scene.isOk()) << scene.status().message();
    in.scene = *scene;
    if (cached) in.cache_dir = cache();
    return in;
  }
  fs::path cache() const { return dir_ / "cache"; }

  // stage -> reused, from the reports of a successful bake.
  static std::map<std::string, bool> reusedOf(const std::vector<StageReport>& reports) {
    std::map<std::string, bool> out;
    for (const StageReport& r : reports) out[r.name] = r.reused;
    return out;
  }
  static const StageReport& report(const std::vector<StageReport>& reports, const std::string& name) {
    for (const StageReport& r : reports)
      if (r.name == name) return r;
    throw std::runtime_error("no report " + name);
  }
  // Entry file name -> bytes.
  std::map<std::string, std::string> cacheFiles() const {
    std::map<std::string, std::string> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(cache(), ec))
      out[e.path().filename().string()] = testsupport::readFile(e.path());
    return out;
  }
  std::set<std::string> cacheStages() const {
    std::set<std::string> out;
    for (const auto& [name, bytes] : cacheFiles()) out.insert(name.substr(0, name.find('-')));
    return out;
  }
  fs::path entryOf(const std::string& stage) const {
    for (const auto& [name, bytes] : cacheFiles())
      if (name.starts_with(stage + "-")) return cache() / name;
    return {};
  }

  fs::path dir_;
  Mesh mesh_;
};

TEST_F(BakeCacheTest, changingOnlyAoRaysReusesTheHierarchyAndShAndRerunsOnlyAo) {
  auto first = runBake(inputs(kAoAndSh, "a.sqlite"), {});
  ASSERT_TRUE(first.isOk()) << first.status().message();
  for (const StageReport& r : *first) EXPECT_FALSE(r.reused) << r.name;
  EXPECT_EQ(cacheStages(),
            (std::set<std::string>{"ingest", "buildHierarchy", "bakeAmbientOcclusion", "bakeShOcclusion"}));

  auto second = runBake(inputs(kAo32AndSh, "b.sqlite"), {});
  ASSERT_TRUE(second.isOk()) << second.status().message();
  // Nor is the ingest re-run: AO and SH trace by blocks from the cached hierarchy's node store,
  // so no stage of the re-bake reads the full-resolution mesh.
  EXPECT_EQ(reusedOf(*second), (std::map<std::string, bool>{{"ingest", true},
                                                            {"buildHierarchy", true},
                                                            {"bakeAmbientOcclusion", false},
                                                            {"bakeShOcclusion", true},
                                                            {"encodePatches", false},
                                                            {"publish", false}}));
  // A reused stage reports the cached run's metrics (quality reports survive a re-bake).
  json sh_metrics = report(*second, "bakeShOcclusion").metrics;
  EXPECT_EQ(sh_metrics["reused"], true);
  sh_metrics.erase("reused");
  EXPECT_EQ(sh_metrics, report(*first, "bakeShOcclusion").metrics);
  EXPECT_EQ(report(*second, "bakeAmbientOcclusion").metrics["raysPerVertex"], 32);
  // ... and the model file's stats say so too.
  EXPECT_EQ(statsOf(dir_ / "b.sqlite")["buildHierarchy"]["reused"], true);
  EXPECT_FALSE(statsOf(dir_ / "b.sqlite")["bakeAmbientOcclusion"].contains("reused"));

  // A fresh bake of the new scene without any cache gives exactly the same bytes.
  auto fresh = runBake(inputs(kAo32AndSh, "fresh.sqlite", false), {});
  ASSERT_TRUE(fresh.isOk()) << fresh.status().message();
  const Published a = readModel(dir_ / "a.sqlite"), b = readModel(dir_ / "b.sqlite"),
                  f = readModel(dir_ / "fresh.sqlite");
  EXPECT_EQ(b.index, f.index);
  ASSERT_EQ(b.chunks.size(), f.chunks.size());
  for (std::size_t i = 0; i < b.chunks.size(); ++i) EXPECT_EQ(b.chunks[i], f.chunks[i]) << "node " << i;
  // SH is the first bake's; AO is the new rays' (and differs from the first bake's).
  EXPECT_EQ(decodedAttribute(b, "sh"), decodedAttribute(a, "sh"));
  EXPECT_EQ(decodedAttribute(b, "ao"), decodedAttribute(f, "ao"));
  EXPECT_NE(decodedAttribute(b, "ao"), decodedAttribute(a, "ao"));
  // The cache holds exactly this bake's set: the 16-ray AO entry is gone.
  EXPECT_EQ(cacheFiles().size(), 4u);
  EXPECT_EQ(cacheStages(),
            (std::set<std::string>{"ingest", "buildHierarchy", "bakeAmbientOcclusion", "bakeShOcclusion"}));
}

TEST_F(BakeCacheTest, anUnchangedRebakeSkipsIngestAndGivesTheSameFile) {
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "a.sqlite"), {}).isOk());
  auto again = runBake(inputs(kAoAndSh, "b.sqlite"), {});
  ASSERT_TRUE(again.isOk()) << again.status().message();
  EXPECT_EQ(reusedOf(*again), (std::map<std::string, bool>{{"ingest", true},
                                                           {"buildHierarchy", true},
                                                           {"bakeAmbientOcclusion", true},
                                                           {"bakeShOcclusion", true},
                                                           {"encodePatches", false},
                                                           {"publish", false}}));
  EXPECT_EQ(report(*again, "ingest").metrics["triangles"], mesh_.triangleCount());
  const Published a = readModel(dir_ / "a.sqlite"), b = readModel(dir_ / "b.sqlite");
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.chunks, b.chunks);
}

TEST_F(BakeCacheTest, changingOneVertexOfTheMeshReusesNothing) {
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "a.sqlite"), {}).isOk());
  Mesh moved = mesh_;
  moved.positions[moved.positions.size() / 2][2] += 0.01f;
  ASSERT_TRUE(writePly(moved, dir_ / "relief.ply").isOk());
  auto second = runBake(inputs(kAoAndSh, "b.sqlite"), {});
  ASSERT_TRUE(second.isOk()) << second.status().message();
  for (const StageReport& r : *second) EXPECT_FALSE(r.reused) << r.name;
  EXPECT_EQ(cacheFiles().size(), 4u);  // the old mesh's entries are gone
}

TEST_F(BakeCacheTest, aTruncatedEntryIsIgnoredAndItsStageReruns) {
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "a.sqlite"), {}).isOk());
  const fs::path sh = entryOf("bakeShOcclusion");
  ASSERT_FALSE(sh.empty());
  const auto full = fs::file_size(sh);
  fs::resize_file(sh, full / 2);
  auto second = runBake(inputs(kAoAndSh, "b.sqlite"), {});
  ASSERT_TRUE(second.isOk()) << second.status().message();
  const StageReport& r = report(*second, "bakeShOcclusion");
  EXPECT_FALSE(r.reused);
  EXPECT_EQ(r.metrics["cacheMiss"], sh.filename().string() + ": truncated (" + std::to_string(full / 2 - 56) + " of " +
                                        std::to_string(full - 56) + " payload bytes)");
  EXPECT_TRUE(report(*second, "bakeAmbientOcclusion").reused);
  EXPECT_EQ(readModel(dir_ / "a.sqlite").chunks, readModel(dir_ / "b.sqlite").chunks);
  // The entry was written again, whole: the next bake reuses it.
  auto third = runBake(inputs(kAoAndSh, "c.sqlite"), {});
  ASSERT_TRUE(third.isOk()) << third.status().message();
  EXPECT_TRUE(report(*third, "bakeShOcclusion").reused);
}

// A payload byte flipped passes the header check, so ingest is skipped at first: the failed
// load of the hierarchy then ingests the mesh after all and rebuilds it.
TEST_F(BakeCacheTest, aCorruptHierarchyEntryIsRebuiltFromAFreshIngest) {
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "a.sqlite"), {}).isOk());
  const fs::path h = entryOf("buildHierarchy");
  ASSERT_FALSE(h.empty());
  {
    std::fstream f(h, std::ios::in | std::ios::out | std::ios::binary);
    const auto middle = std::streamoff(fs::file_size(h) / 2);
    f.seekg(middle);
    const char byte = char(f.get());
    f.seekp(middle);
    f.put(char(byte ^ 0x5a));
  }
  auto second = runBake(inputs(kAoAndSh, "b.sqlite"), {});
  ASSERT_TRUE(second.isOk()) << second.status().message();
  EXPECT_EQ(reusedOf(*second)["ingest"], false);
  EXPECT_EQ(reusedOf(*second)["buildHierarchy"], false);
  EXPECT_EQ(report(*second, "buildHierarchy").metrics["cacheMiss"], h.filename().string() + ": checksum mismatch");
  EXPECT_EQ(report(*second, "ingest").metrics["triangles"], mesh_.triangleCount());
  EXPECT_EQ((*second)[0].name, "ingest");
  EXPECT_TRUE(report(*second, "bakeShOcclusion").reused);
  EXPECT_EQ(readModel(dir_ / "a.sqlite").chunks, readModel(dir_ / "b.sqlite").chunks);
}

TEST_F(BakeCacheTest, removingAnEffectDropsItsAttributeAndItsEntry) {
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "a.sqlite"), {}).isOk());
  auto second = runBake(inputs(kAoOnly, "b.sqlite"), {});
  ASSERT_TRUE(second.isOk()) << second.status().message();
  EXPECT_TRUE(report(*second, "bakeAmbientOcclusion").reused);
  std::set<std::string> names;
  const Published b = readModel(dir_ / "b.sqlite");
  for (const auto& a : b.index["attributes"]) names.insert(a["name"]);
  EXPECT_EQ(names, (std::set<std::string>{"position", "normal", "ao"}));
  EXPECT_EQ(cacheStages(), (std::set<std::string>{"ingest", "buildHierarchy", "bakeAmbientOcclusion"}));
}

TEST_F(BakeCacheTest, aFailingBakeLeavesTheCacheAsItWas) {
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "a.sqlite"), {}).isOk());
  const auto before = cacheFiles();
  BakeInputs failing = inputs(kAo32AndSh, "no/such/folder/b.sqlite");
  auto second = runBake(failing, {});
  ASSERT_FALSE(second.isOk());
  EXPECT_EQ(second.status().message(), "publish: " + failing.out.string() + ": folder does not exist");
  EXPECT_EQ(cacheFiles(), before);  // no new AO entry, no temporaries, the old ones intact
}

TEST_F(BakeCacheTest, anUnwritableCacheNeverFailsTheBake) {
  std::ofstream(dir_ / "cache") << "a file where the folder should be";
  auto baked = runBake(inputs(kAoOnly, "a.sqlite"), {});
  ASSERT_TRUE(baked.isOk()) << baked.status().message();
  const StageReport& r = report(*baked, "bakeAmbientOcclusion");
  EXPECT_FALSE(r.reused);
  ASSERT_TRUE(r.metrics.contains("cacheWriteError"));
  EXPECT_TRUE(r.metrics["cacheWriteError"].get<std::string>().starts_with(cache().string() + ": ")) << r.metrics;
  EXPECT_TRUE(catalog::ModelFile::open(dir_ / "a.sqlite").isOk());
}

// Reuse is only sound if the stages give the same bytes whatever the thread count.
TEST_F(BakeCacheTest, hierarchyAoAndShAreTheSameBytesOnOneAndTwoThreads) {
  BakeSettings one, two;
  one.threads = 1;
  two.threads = 2;
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "one.sqlite", false), {}, one).isOk());
  ASSERT_TRUE(runBake(inputs(kAoAndSh, "two.sqlite", false), {}, two).isOk());
  const Published a = readModel(dir_ / "one.sqlite"), b = readModel(dir_ / "two.sqlite");
  EXPECT_EQ(a.index, b.index);
  EXPECT_EQ(a.chunks, b.chunks);
}

TEST_F(BakeCacheTest, theBakeCommandTakesACacheFolderAndPrintsWhatItReused) {
  std::ofstream(dir_ / "scene.json") << kAoOnly;
  const std::vector<std::string> args = {
      "--mesh", (dir_ / "relief.ply").string(), "--scene", (dir_ / "scene.json").string(),
      "--out",  (dir_ / "cli.sqlite").string(), "--cache", cache().string(),
      "--quiet"};
  auto run = [&] {
    std::ostringstream captured;
    std::streambuf* saved = std::cout.rdbuf(captured.rdbuf());
    const int rc = runBakeCommand(args);
    std::cout.rdbuf(saved);
    EXPECT_EQ(rc, kExitOk);
    return json::parse(captured.str());
  };
  EXPECT_EQ(run()["stages"][1]["reused"], false);
  const json second = run();
  EXPECT_EQ(second["stages"][1]["name"], "buildHierarchy");
  EXPECT_EQ(second["stages"][1]["reused"], true);
  EXPECT_EQ(second["stages"][2]["reused"], true);
  EXPECT_EQ(second["stages"][3]["reused"], false);  // encodePatches always runs
}

// Issue 6: after staff change one photo's weight (effects.color.images) only bakeColor reruns,
// and its result is a fresh bake's; undoing the change gives the first bake's bytes back.
TEST_F(BakeCacheTest, aPhotoWeightChangeRerunsOnlyBakeColor) {
  const color::TexturedMesh relief = color::makeTexturedRelief(60);
  {
    RayScene scene(relief.mesh);
    auto shots = color::orbitShots(relief.mesh, 4, 160, 120, {0, 0, 1}, 50, 2.6, -0.03, 0.0, 3);
    auto rig = color::writePhotoSet(relief, scene, shots, dir_ / "photos", 2);
    ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  }
  ASSERT_TRUE(writePly(relief.mesh, dir_ / "relief.ply").isOk());
  const std::string plain =
      R"({"version":1,"kind":"object","units":"mm","effects":{"color":{},"ambientOcclusion":{"rays":8}}})";
  const std::string halved =
      R"({"version":1,"kind":"object","units":"mm","effects":{"color":{"images":{"shot_1.png":{"weight":0.5}}},"ambientOcclusion":{"rays":8}}})";
  auto withPhotos = [&](const std::string& scene, const std::string& out, bool cached) {
    BakeInputs in = inputs(scene.c_str(), out, cached);
    in.photos_dir = dir_ / "photos";
    in.cameras = dir_ / "photos" / "cameras.json";
    return in;
  };
  auto first = runBake(withPhotos(plain, "a.sqlite", true), {});
  ASSERT_TRUE(first.isOk()) << first.status().message();
  EXPECT_EQ(report(*first, "bakeColor").metrics["source"], "photos");
  auto second = runBake(withPhotos(halved, "b.sqlite", true), {});
  ASSERT_TRUE(second.isOk()) << second.status().message();
  // The colour maps by blocks (issue 20 item 3) and AO traces by blocks: no stage reads the
  // mesh, so the ingest is reused too.
  EXPECT_EQ(reusedOf(*second), (std::map<std::string, bool>{{"ingest", true},
                                                            {"buildHierarchy", true},
                                                            {"bakeColor", false},
                                                            {"bakeAmbientOcclusion", true},
                                                            {"encodePatches", false},
                                                            {"publish", false}}));
  auto fresh = runBake(withPhotos(halved, "fresh.sqlite", false), {});
  ASSERT_TRUE(fresh.isOk()) << fresh.status().message();
  const Published a = readModel(dir_ / "a.sqlite"), b = readModel(dir_ / "b.sqlite"),
                  f = readModel(dir_ / "fresh.sqlite");
  EXPECT_EQ(b.chunks, f.chunks);
  EXPECT_NE(decodedAttribute(b, "color"), decodedAttribute(a, "color"));
  EXPECT_EQ(decodedAttribute(b, "ao"), decodedAttribute(a, "ao"));
  // Undo: the weight goes back to 1, the canonical JSON is the first bake's again.
  auto undone = runBake(withPhotos(plain, "c.sqlite", true), {});
  ASSERT_TRUE(undone.isOk()) << undone.status().message();
  EXPECT_FALSE(report(*undone, "bakeColor").reused);  // the first bake's entry was evicted
  EXPECT_TRUE(report(*undone, "bakeAmbientOcclusion").reused);
  EXPECT_EQ(readModel(dir_ / "c.sqlite").chunks, a.chunks);
}

// Issue 11 item 5: a stage's named input file joins its key by its bytes. bakeDeviation reads
// "reference"; the same bytes under another path are reused, other bytes under the same path
// re-run only bakeDeviation.
TEST_F(BakeCacheTest, bakeDeviationIsKeyedOnTheBytesOfItsReferenceNotOnItsPath) {
  constexpr const char* kDeviation =
      R"({"version":1,"kind":"object","units":"mm","effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})";
  ASSERT_TRUE(runBake(inputs(R"({"effects":{}})", "refA", false), {}).isOk());
  auto measured = [&](const std::string& out, const fs::path& reference) {
    BakeInputs in = inputs(kDeviation, out);
    in.files["reference"] = reference;
    return runBake(in, {});
  };
  auto first = measured("a", dir_ / "refA");
  ASSERT_TRUE(first.isOk()) << first.status().message();
  EXPECT_FALSE(report(*first, "bakeDeviation").reused);
  EXPECT_EQ(cacheStages(), (std::set<std::string>{"ingest", "buildHierarchy", "bakeDeviation"}));

  fs::copy(dir_ / "refA", dir_ / "refCopy", fs::copy_options::recursive);
  auto copied = measured("b", dir_ / "refCopy");
  ASSERT_TRUE(copied.isOk()) << copied.status().message();
  EXPECT_TRUE(report(*copied, "bakeDeviation").reused) << "the same bytes elsewhere are the same reference";
  EXPECT_EQ(readModel(dir_ / "b").chunks, readModel(dir_ / "a").chunks);

  // The reference republished from a moved mesh under the same name.
  Mesh moved = mesh_;
  moved.positions[moved.positions.size() / 2][2] += 0.5f;
  ASSERT_TRUE(writePly(moved, dir_ / "moved.ply").isOk());
  BakeInputs reference = inputs(R"({"effects":{}})", "refA", false);
  reference.mesh = dir_ / "moved.ply";
  ASSERT_TRUE(runBake(reference, {}).isOk());
  auto changed = measured("c", dir_ / "refA");
  ASSERT_TRUE(changed.isOk()) << changed.status().message();
  EXPECT_EQ(reusedOf(*changed), (std::map<std::string, bool>{{"ingest", false},
                                                             {"buildHierarchy", true},
                                                             {"bakeDeviation", false},
                                                             {"encodePatches", false},
                                                             {"publish", false}}));
}

// A folder hashes by its files' relative names and bytes, wherever it is; a file by its bytes.
TEST(BakeCacheHashes, aFolderHashesByItsFilesNamesAndBytes) {
  const fs::path dir = fs::temp_directory_path() / ("patina_bake_cache_hashes_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "a" / "sub");
  std::ofstream(dir / "a" / "index.json") << "{}";
  std::ofstream(dir / "a" / "sub" / "chunks.pack") << "bytes";
  fs::copy(dir / "a", dir / "b", fs::copy_options::recursive);
  auto a = pathSha256(dir / "a");
  ASSERT_TRUE(a.isOk()) << a.status().message();
  EXPECT_EQ(a->size(), 64u);
  EXPECT_EQ(*pathSha256(dir / "b"), *a);
  std::ofstream(dir / "b" / "sub" / "chunks.pack") << "bytez";
  EXPECT_NE(*pathSha256(dir / "b"), *a);
  fs::remove_all(dir / "b");
  fs::copy(dir / "a", dir / "b", fs::copy_options::recursive);
  fs::rename(dir / "b" / "index.json", dir / "b" / "index2.json");
  EXPECT_NE(*pathSha256(dir / "b"), *a) << "a renamed file is another folder";
  EXPECT_EQ(*pathSha256(dir / "a" / "index.json"), *fileSha256(dir / "a" / "index.json"));
  EXPECT_EQ(pathSha256(dir / "none").status().message(), (dir / "none").string() + ": no such file");
  fs::remove_all(dir);
}

TEST(BakeCacheEntries, aHierarchyRoundTripsBitForBit) {
  auto mesh = generateMesh({"grid", 20000, 2});
  ASSERT_TRUE(mesh.isOk());
  HierarchyOptions options;
  options.max_cell_triangles = 2048;
  options.root_triangles = 1024;
  auto dag = buildPatchDag(*mesh, options);
  ASSERT_TRUE(dag.isOk());
  ASSERT_GT(dag->nodes.size(), 3u);
  dag->nodes[1].attributes.push_back(
      {"ao", AttributeType::kUint8, 1, std::vector<std::uint8_t>(dag->nodes[1].vertexCount(), 7), {{"scale", 0.5}}});
  const json metrics = {{"nodes", dag->nodes.size()}};
  const std::vector<std::uint8_t> bytes = encodeHierarchyEntry(metrics, *dag);
  json back_metrics;
  PatchDag back;
  ASSERT_TRUE(decodeHierarchyEntry(bytes, back_metrics, back).isOk());
  EXPECT_EQ(back_metrics, metrics);
  EXPECT_EQ(encodeHierarchyEntry(back_metrics, back), bytes);
  EXPECT_EQ(back.nodes[1].attributes[0].encoding, json({{"scale", 0.5}}));
  // Every prefix is rejected with a message, never read past its end.
  for (std::size_t cut : {std::size_t(0), std::size_t(9), bytes.size() / 3, bytes.size() - 1}) {
    PatchDag partial;
    json m;
    EXPECT_FALSE(decodeHierarchyEntry(std::span(bytes.data(), cut), m, partial).isOk()) << cut;
  }
}

TEST(BakeCacheEntries, stageEntriesAreRefusedForAnotherHierarchy) {
  PatchDag dag;
  dag.nodes.resize(2);
  dag.nodes[0].positions.resize(3);
  dag.nodes[1].positions.resize(5);
  StageOutputs outputs;
  outputs.node_attributes = {{{"ao", AttributeType::kUint8, 1, std::vector<std::uint8_t>(3, 1), json::object()}},
                             {{"ao", AttributeType::kUint8, 1, std::vector<std::uint8_t>(5, 2), json::object()}}};
  outputs.index_extensions = {{"sky", {{"order", 2}}}};
  const auto bytes = encodeStageEntry({{"mean", 0.5}}, outputs);
  json metrics;
  StageOutputs back;
  ASSERT_TRUE(decodeStageEntry(bytes, dag, metrics, back).isOk());
  EXPECT_EQ(back.node_attributes[1][0].data, std::vector<std::uint8_t>(5, 2));
  EXPECT_EQ(back.index_extensions, outputs.index_extensions);
  dag.nodes[1].positions.resize(4);
  EXPECT_EQ(decodeStageEntry(bytes, dag, metrics, back).message(),
            "stage entry: node 1: attribute ao does not fit the node");
  dag.nodes.resize(1);
  EXPECT_EQ(decodeStageEntry(bytes, dag, metrics, back).message(), "stage entry: 2 nodes, the hierarchy has 1");
}

TEST(BakeCacheFiles, anEntryIsInvisibleUntilCommitAndAbandonLeavesNothing) {
  const fs::path dir = fs::temp_directory_path() / ("patina_bake_cache_files_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const std::vector<std::uint8_t> payload = {1, 2, 3, 4};
  {
    BakeCache cache(dir);
    ASSERT_TRUE(cache.stage("bakeAmbientOcclusion", "k1", payload).isOk());
    EXPECT_EQ(cache.read("bakeAmbientOcclusion", "k1").status().message(), "absent");
    cache.abandon();
  }
  EXPECT_TRUE(fs::is_empty(dir));
  {
    BakeCache cache(dir);
    ASSERT_TRUE(cache.stage("bakeAmbientOcclusion", "k1", payload).isOk());
    EXPECT_EQ(cache.commit(), 0);
    EXPECT_EQ(*cache.read("bakeAmbientOcclusion", "k1"), payload);
    std::ofstream(dir / "bakeAmbientOcclusion-old.bin") << "stale";
    std::ofstream(dir / "README") << "not ours";
  }
  {
    BakeCache cache(dir);  // uses nothing: commit deletes every entry but leaves other files
    EXPECT_EQ(cache.commit(), 2);
    EXPECT_EQ(fs::exists(dir / "README"), true);
    std::ofstream(dir / "x-k.bin") << "PATINACB";
    EXPECT_EQ(cache.read("x", "k").status().message(), "x-k.bin: truncated (8 of 56 header bytes)");
    std::ofstream(dir / "y-k.bin") << std::string(64, 'z');
    EXPECT_EQ(cache.read("y", "k").status().message(), "y-k.bin: not a bake cache entry");
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace patina::bake
