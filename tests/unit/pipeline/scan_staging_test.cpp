// Issue 16: a scan uploaded file by file (PUT /api/models/{id}/scan-files/{name}: its material
// library and textures, the job's inputs.scanFiles) is staged by the worker in the job's private
// scratch folder, the mesh beside its files under the names they were uploaded with, where ingest
// resolves the names the mesh gives; the folder is gone when the job ends. A scan file that is
// not in the store, a texture the library names but nobody uploaded, and a scan file under the
// mesh's own name each fail the job with a message naming the file (never the worker's paths).
// A real catalog file, the real runner and the real pipeline (runBake, planStages).
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "color/photo_image.h"
#include "patina/catalog/catalog.h"
#include "patina/protocol/job_inputs.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"
#include "test_files.h"
#include "worker/job_runner.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

constexpr const char* kScanScene =
    R"({"version":1,"kind":"object","units":"mm","effects":{"color":{"source":"scan"}}})";

// An 8 x 8 grid of quads in z = 0 with texture coordinates, material `skin` from scan.mtl.
std::string gridObj() {
  std::ostringstream o;
  o << "mtllib scan.mtl\n";
  constexpr int kSide = 8;
  for (int y = 0; y <= kSide; ++y) {
    for (int x = 0; x <= kSide; ++x)
      o << "v " << x << ' ' << y << " 0\nvt " << double(x) / kSide << ' ' << double(y) / kSide << '\n';
  }
  o << "usemtl skin\n";
  for (int y = 0; y < kSide; ++y) {
    for (int x = 0; x < kSide; ++x) {
      const int a = y * (kSide + 1) + x + 1, b = a + 1, c = a + kSide + 1, d = c + 1;
      o << "f " << a << '/' << a << ' ' << b << '/' << b << ' ' << d << '/' << d << '\n';
      o << "f " << a << '/' << a << ' ' << d << '/' << d << ' ' << c << '/' << c << '\n';
    }
  }
  return o.str();
}

class ScanStagingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    data_ = fs::temp_directory_path() / ("patina_scan_staging_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(data_);
    fs::create_directories(data_ / "uploads");
    auto opened = catalog::Catalog::open(data_ / "patina.sqlite");
    ASSERT_TRUE(opened.isOk()) << opened.status().toString();
    catalog_ = std::move(opened).value();
    options_.data_dir = data_;
    options_.worker_id = "test-worker";
    options_.exit_when_idle = true;
    auto model = catalog_->createModel("scan", kScanScene, true);
    ASSERT_TRUE(model.isOk()) << model.status().toString();
    model_ = model->id;
    obj_ = gridObj();
    mtl_ = "newmtl skin\nKd 1 1 1\nmap_Kd tex.png\n";
    color::PhotoImage image;
    image.width = image.height = 8;
    for (int i = 0; i < 64; ++i) image.rgb.insert(image.rgb.end(), {0.0f, 0.5f, 1.0f});
    const fs::path png = data_ / "tex.png";
    ASSERT_TRUE(color::writePhoto(image, png).isOk());
    png_ = testsupport::readFile(png);
    fs::remove(png);
  }

  void TearDown() override {
    catalog_.reset();
    fs::remove_all(data_);
  }

  // Stores `bytes` as the upload uploads/<sha256>, as the server does; returns the hash.
  std::string store(const std::string& bytes) {
    std::string sha = catalog::sha256Hex(bytes);
    std::ofstream(data_ / "uploads" / sha, std::ios::binary) << bytes;
    return sha;
  }

  protocol::JobInputs inputs(const std::map<std::string, std::string>& scan_files) {
    protocol::JobInputs in;
    in.mesh = protocol::UploadRef{store(obj_), std::nullopt, std::string("scan.obj")};
    in.scene = *protocol::parseScene(kScanScene);
    in.scan_files = scan_files;
    return in;
  }

  catalog::Job run(const protocol::JobInputs& in, const BakeBackend& backend) {
    auto job = catalog_->enqueueJob(model_, in.toJsonText(), 1);
    EXPECT_TRUE(job.isOk()) << job.status().toString();
    const std::atomic<bool> stop{false};
    auto ran = runNextJob(*catalog_, options_, backend, stop);
    EXPECT_TRUE(ran.isOk() && *ran) << ran.status().toString();
    auto after = catalog_->job(job->id);
    EXPECT_TRUE(after.isOk());
    return *after;
  }

  static BakeBackend realBackend() {
    BakeBackend backend;
    backend.bake = [](const BakeInputs& in, const BakeObserver& observer) {
      BakeSettings settings;
      settings.threads = 2;
      return runBake(in, observer, settings);
    };
    backend.plan = [](const protocol::Scene& scene) { return planStages(scene); };
    return backend;
  }

  // The job failed with exactly `message` (no local path in it) and left no scratch folder.
  void expectFailed(const catalog::Job& job, const std::string& message) {
    EXPECT_EQ(job.state, catalog::JobState::kFailed);
    EXPECT_EQ(job.error, message);
    EXPECT_EQ(job.error.find(data_.string()), std::string::npos) << job.error;
    EXPECT_EQ(job.error.find("staging"), std::string::npos) << job.error;
    EXPECT_FALSE(catalog_->model(model_)->current_version.has_value());
    if (fs::exists(data_ / "staging")) {
      for (const auto& entry : fs::directory_iterator(data_ / "staging"))
        ADD_FAILURE() << "left behind: " << entry.path();
    }
  }

  fs::path data_;
  std::unique_ptr<catalog::Catalog> catalog_;
  WorkerOptions options_;
  std::int64_t model_ = 0;
  std::string obj_, mtl_, png_;
};

TEST_F(ScanStagingTest, namedScanFilesAreStagedBesideTheMeshInTheJobsPrivateFolder) {
  const protocol::JobInputs in = inputs({{"scan.mtl", store(mtl_)}, {"tex.png", store(png_)}});
  // What the pipeline is given, seen from inside the bake: the folder the mesh is in and its files.
  fs::path mesh;
  std::map<std::string, std::string> staged;
  std::vector<StageReport> reports;
  BakeBackend backend = realBackend();
  backend.bake = [&](const BakeInputs& bake_inputs, const BakeObserver& observer) {
    mesh = bake_inputs.mesh;
    for (const auto& entry : fs::directory_iterator(mesh.parent_path())) {
      staged[entry.path().filename().string()] = testsupport::readFile(entry.path());
    }
    auto result = realBackend().bake(bake_inputs, observer);
    if (result.isOk()) reports = *result;
    return result;
  };
  const catalog::Job job = run(in, backend);
  ASSERT_EQ(job.state, catalog::JobState::kDone) << job.error;
  // the job's own scratch folder (staging/job<id>/), in a folder of the scan's files only
  const fs::path scratch = stagingDir(job, options_);
  EXPECT_EQ(scratch, data_ / "staging" / ("job" + std::to_string(job.id)));
  EXPECT_EQ(mesh, scratch / "scan" / "scan.obj");
  const std::map<std::string, std::string> want = {{"scan.obj", obj_}, {"scan.mtl", mtl_}, {"tex.png", png_}};
  EXPECT_EQ(staged, want) << "the mesh beside its scan files, under their uploaded names, with their bytes";
  EXPECT_FALSE(fs::exists(scratch)) << "the scratch folder is removed when the job ends";
  // ingest found the library and its texture there, and the colour stage used it
  const StageReport* ingest = nullptr;
  const StageReport* color = nullptr;
  for (const StageReport& r : reports) {
    if (r.name == "ingest") ingest = &r;
    if (r.name == "bakeColor") color = &r;
  }
  ASSERT_NE(ingest, nullptr);
  EXPECT_EQ(ingest->metrics["colorSource"], "texture") << ingest->metrics.dump();
  ASSERT_EQ(ingest->metrics["texture"]["textures"].size(), 1u);
  EXPECT_EQ(ingest->metrics["texture"]["textures"][0]["file"], "tex.png");
  EXPECT_EQ(ingest->metrics["texture"]["texturedVertices"], 81);
  ASSERT_NE(color, nullptr);
  EXPECT_EQ(color->metrics["source"], "scan") << color->metrics.dump();
  EXPECT_TRUE(catalog_->model(model_)->current_version.has_value());
}

TEST_F(ScanStagingTest, aScanFileMissingFromTheStoreFailsTheJobNamingIt) {
  protocol::JobInputs in = inputs({{"scan.mtl", store(mtl_)}, {"tex.png", std::string(64, 'e')}});
  const catalog::Job job = run(in, realBackend());
  expectFailed(job, "job " + std::to_string(job.id) + ": scan file tex.png is missing");
}

TEST_F(ScanStagingTest, aTextureTheLibraryNamesButNobodyUploadedFailsTheJobNamingIt) {
  const catalog::Job job = run(inputs({{"scan.mtl", store(mtl_)}}), realBackend());
  EXPECT_NE(job.error.find("scan.mtl: line 3: map_Kd 'tex.png': no such file in the upload"), std::string::npos)
      << job.error;
  EXPECT_EQ(job.state, catalog::JobState::kFailed);
  EXPECT_EQ(job.error.find(data_.string()), std::string::npos) << job.error;
  EXPECT_FALSE(catalog_->model(model_)->current_version.has_value());
}

TEST_F(ScanStagingTest, aScanFileUnderTheMeshsNameFailsTheJobNamingIt) {
  const catalog::Job job = run(inputs({{"scan.obj", store("v 0 0 0\n")}, {"scan.mtl", store(mtl_)}}), realBackend());
  expectFailed(job, "job " + std::to_string(job.id) +
                        ": scan file scan.obj has the mesh's file name (the mesh is uploaded as the mesh, not as "
                        "one of its scan files)");
}

}  // namespace
}  // namespace patina::bake
