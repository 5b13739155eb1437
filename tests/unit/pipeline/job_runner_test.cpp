// The job runner (worker/job_runner.h) when a job cannot be baked: its inputs are malformed, its
// mesh upload or a photo is missing, a stage throws, or the backend throws. Each time the job
// fails with a message naming the cause, the model keeps the version it had, and no staging
// files remain. A real catalog file, the real runner, the real pipeline (runBake, planStages).
#include "worker/job_runner.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <stdexcept>
#include <string>

#include "generate/generate.h"
#include "parallel_for.h"
#include "patina/catalog/catalog.h"
#include "patina/protocol/job_inputs.h"
#include "patina/protocol/scene.h"
#include "pipeline.h"
#include "test_files.h"

namespace patina::bake {
namespace {

namespace fs = std::filesystem;

constexpr const char* kScene = R"({"version":1,"kind":"object","units":"mm","effects":{}})";

// Every file of a published version (a patina-model/2 folder or a patina-model/1 file) by its
// path inside it, with its bytes.
std::map<std::string, std::string> versionFiles(const fs::path& version) {
  std::map<std::string, std::string> out;
  if (!fs::is_directory(version)) {
    if (fs::exists(version)) out[""] = testsupport::readFile(version);
    return out;
  }
  for (const auto& entry : fs::recursive_directory_iterator(version)) {
    if (entry.is_regular_file())
      out[fs::relative(entry.path(), version).string()] = testsupport::readFile(entry.path());
  }
  return out;
}

BakeBackend realBackend() {
  BakeBackend backend;
  backend.bake = [](const BakeInputs& inputs, const BakeObserver& observer) {
    BakeSettings settings;
    settings.threads = 2;
    return runBake(inputs, observer, settings);
  };
  backend.plan = [](const protocol::Scene& scene) { return planStages(scene); };
  return backend;
}

class JobRunnerFailureTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    data_ = fs::temp_directory_path() / ("patina_job_runner_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(data_);
    fs::create_directories(data_ / "uploads");
    auto opened = catalog::Catalog::open(data_ / "patina.sqlite");
    ASSERT_TRUE(opened.isOk()) << opened.status().toString();
    catalog_ = std::move(opened).value();
    options_.data_dir = data_;
    options_.worker_id = "test-worker";
    options_.exit_when_idle = true;

    auto mesh = generateMesh({"relief", 2000, 3});
    ASSERT_TRUE(mesh.isOk()) << mesh.status().toString();
    const fs::path ply = data_ / "relief.ply";
    ASSERT_TRUE(writePly(*mesh, ply).isOk());
    const std::string bytes = testsupport::readFile(ply);
    mesh_sha_ = catalog::sha256Hex(bytes);
    fs::rename(ply, data_ / "uploads" / mesh_sha_);

    auto model = catalog_->createModel("relief", kScene, true);
    ASSERT_TRUE(model.isOk()) << model.status().toString();
    model_ = model->id;
    // The version every failure below must leave current.
    const catalog::Job first = enqueue(inputsWithMesh().toJsonText());
    ASSERT_TRUE(runOne(realBackend()));
    auto done = catalog_->job(first.id);
    ASSERT_TRUE(done.isOk());
    ASSERT_EQ(done->state, catalog::JobState::kDone) << done->error;
    auto current = catalog_->model(model_);
    ASSERT_TRUE(current.isOk() && current->current_version.has_value());
    version_ = *current->current_version;
    auto version = catalog_->version(version_);
    ASSERT_TRUE(version.isOk());
    version_path_ = data_ / version->path;
    version_files_ = versionFiles(version_path_);
    ASSERT_FALSE(version_files_.empty());
  }

  void TearDown() override {
    failNextWorkerForTesting("");
    catalog_.reset();
    fs::remove_all(data_);
  }

  protocol::JobInputs inputsWithMesh() const {
    protocol::JobInputs inputs;
    inputs.mesh = protocol::UploadRef{mesh_sha_, std::nullopt, std::string("relief.ply")};
    auto scene = protocol::parseScene(kScene);
    inputs.scene = *scene;
    return inputs;
  }

  catalog::Job enqueue(const std::string& inputs_json) {
    auto job = catalog_->enqueueJob(model_, inputs_json, 1);
    EXPECT_TRUE(job.isOk()) << job.status().toString();
    return job.isOk() ? *job : catalog::Job{};
  }

  // Runs one job; false when none was claimed or the catalog failed.
  bool runOne(const BakeBackend& backend) {
    const std::atomic<bool> stop{false};
    auto ran = runNextJob(*catalog_, options_, backend, stop);
    EXPECT_TRUE(ran.isOk()) << ran.status().toString();
    return ran.isOk() && *ran;
  }

  // The job failed with `message`, the model still serves the first version's bytes, and the
  // staging folder holds nothing.
  void expectFailedCleanly(const catalog::Job& job, const std::string& message) {
    auto after = catalog_->job(job.id);
    ASSERT_TRUE(after.isOk());
    EXPECT_EQ(after->state, catalog::JobState::kFailed);
    EXPECT_EQ(after->error, message);
    EXPECT_FALSE(after->version_id.has_value());
    auto model = catalog_->model(model_);
    ASSERT_TRUE(model.isOk());
    EXPECT_EQ(model->current_version, std::optional<std::int64_t>(version_));
    EXPECT_EQ(versionFiles(version_path_), version_files_);
    auto versions = catalog_->listVersions(model_);
    ASSERT_TRUE(versions.isOk());
    EXPECT_EQ(versions->size(), 1u);
    const fs::path staging = data_ / "staging";
    if (fs::exists(staging)) {
      for (const auto& entry : fs::directory_iterator(staging)) ADD_FAILURE() << "left behind: " << entry.path();
    }
    for (const auto& entry : fs::directory_iterator(version_path_.parent_path())) {
      EXPECT_EQ(entry.path(), version_path_) << "a file beside the published version";
    }
  }

  fs::path data_;
  std::unique_ptr<catalog::Catalog> catalog_;
  WorkerOptions options_;
  std::string mesh_sha_;
  std::int64_t model_ = 0;
  std::int64_t version_ = 0;
  fs::path version_path_;
  std::map<std::string, std::string> version_files_;
};

TEST_F(JobRunnerFailureTest, malformedInputsFailTheJobNamingTheField) {
  const catalog::Job job = enqueue(R"({"mesh":{"sha256":"abc"}})");
  ASSERT_TRUE(runOne(realBackend()));
  expectFailedCleanly(job, "job " + std::to_string(job.id) +
                               ": inputs.mesh.sha256: must be a SHA-256 (64 lower-case hex digits), got \"abc\"");
}

TEST_F(JobRunnerFailureTest, inputsThatAreNotJsonFailTheJob) {
  const catalog::Job job = enqueue("{\"mesh\":");
  ASSERT_TRUE(runOne(realBackend()));
  expectFailedCleanly(job, "job " + std::to_string(job.id) + ": inputs: not valid JSON");
}

TEST_F(JobRunnerFailureTest, inputsWithoutAMeshFailTheJob) {
  const catalog::Job job = enqueue("{}");
  ASSERT_TRUE(runOne(realBackend()));
  expectFailedCleanly(job, "job " + std::to_string(job.id) + ": no mesh upload");
}

TEST_F(JobRunnerFailureTest, aMissingMeshUploadFailsTheJobNamingTheUpload) {
  protocol::JobInputs inputs = inputsWithMesh();
  const std::string gone(64, 'f');
  inputs.mesh->sha256 = gone;
  const catalog::Job job = enqueue(inputs.toJsonText());
  ASSERT_TRUE(runOne(realBackend()));
  expectFailedCleanly(job, "job " + std::to_string(job.id) + ": upload " + gone + " is missing");
}

TEST_F(JobRunnerFailureTest, aMissingPhotoFailsTheJobAndLeavesNoStagingFolder) {
  protocol::JobInputs inputs = inputsWithMesh();
  inputs.photos["IMG_1.jpg"] = std::string(64, 'e');
  const catalog::Job job = enqueue(inputs.toJsonText());
  ASSERT_TRUE(runOne(realBackend()));
  expectFailedCleanly(job, "job " + std::to_string(job.id) + ": photo IMG_1.jpg is missing");
}

// Issue 17: a bake that fails on a file the job staged names it as uploaded ("photos/…"), never
// by the worker's staging folder or DATA, which the user never saw.
TEST_F(JobRunnerFailureTest, aFailureNamesStagedFilesAsUploadedNotByTheWorkersPaths) {
  const std::string photo = "not really a PNG";
  const std::string cameras =
      R"({"version":1,"cameras":[{"image":"IMG_1.png","width":64,"height":48,"fx":60,"fy":60,"cx":32,"cy":24,)"
      R"("R":[[1,0,0],[0,1,0],[0,0,1]],"t":[0,0,50]}]})";
  for (const std::string* bytes : {&photo, &cameras}) {
    std::ofstream(data_ / "uploads" / catalog::sha256Hex(*bytes), std::ios::binary) << *bytes;
  }
  protocol::JobInputs inputs = inputsWithMesh();
  inputs.photos["IMG_1.png"] = catalog::sha256Hex(photo);
  inputs.cameras = protocol::UploadRef{catalog::sha256Hex(cameras), std::nullopt, std::string("cameras.json")};
  inputs.scene = *protocol::parseScene(R"({"version":1,"kind":"object","units":"mm","effects":{"color":{}}})");
  const catalog::Job job = enqueue(inputs.toJsonText());
  ASSERT_TRUE(runOne(realBackend()));
  auto after = catalog_->job(job.id);
  ASSERT_TRUE(after.isOk());
  ASSERT_EQ(after->state, catalog::JobState::kFailed);
  EXPECT_NE(after->error.find("photos/IMG_1.png: "), std::string::npos) << after->error;
  EXPECT_EQ(after->error.find(data_.string()), std::string::npos) << after->error;
  EXPECT_EQ(after->error.find("staging"), std::string::npos) << after->error;
  EXPECT_EQ(after->error.find("job" + std::to_string(job.id) + "/"), std::string::npos) << after->error;
}

TEST_F(JobRunnerFailureTest, aStageThatThrowsFailsTheJobWithTheStagesMessage) {
  BakeBackend backend = realBackend();
  bool armed = false;
  backend.bake = [&armed](const BakeInputs& inputs, const BakeObserver& observer) {
    BakeObserver arming = observer;
    arming.on_progress = [&armed, &observer](std::string_view stage, double fraction) {
      if (stage == "buildHierarchy" && !armed) {
        armed = true;
        failNextWorkerForTesting("worker thread of buildHierarchy failed");
      }
      observer.on_progress(stage, fraction);
    };
    BakeSettings settings;
    settings.threads = 2;
    settings.hierarchy.max_cell_triangles = 256;  // several cells: the build runs on 2 threads
    settings.hierarchy.root_triangles = 64;
    return runBake(inputs, arming, settings);
  };
  const catalog::Job job = enqueue(inputsWithMesh().toJsonText());
  ASSERT_TRUE(runOne(backend));
  ASSERT_TRUE(armed) << "buildHierarchy never ran";
  expectFailedCleanly(job, "buildHierarchy: worker thread of buildHierarchy failed");
}

TEST_F(JobRunnerFailureTest, aBackendThatThrowsFailsTheJobWithWhatItThrew) {
  BakeBackend backend = realBackend();
  backend.bake = [](const BakeInputs& inputs,
                    const BakeObserver& observer) -> protocol::StatusOr<std::vector<StageReport>> {
    observer.on_progress("ingest", 0.5);
    fs::create_directories(inputs.out);
    std::ofstream(inputs.out / "index.json") << "{\"half";  // what a crashing bake leaves behind
    throw std::runtime_error("disk on fire");
  };
  const catalog::Job job = enqueue(inputsWithMesh().toJsonText());
  ASSERT_TRUE(runOne(backend));
  expectFailedCleanly(job, "bake threw: disk on fire");
}

TEST_F(JobRunnerFailureTest, aStageErrorKeepsItsStatusMessage) {
  BakeBackend backend = realBackend();
  backend.bake = [](const BakeInputs&, const BakeObserver&) -> protocol::StatusOr<std::vector<StageReport>> {
    throw StageError(protocol::invalidArgument("relief.ply: vertex 3: coordinate is NaN"));
  };
  const catalog::Job job = enqueue(inputsWithMesh().toJsonText());
  ASSERT_TRUE(runOne(backend));
  expectFailedCleanly(job, "relief.ply: vertex 3: coordinate is NaN");
}

// Issue 11 item 5: the input files the planned stages declare (kStageTable `input_files`) reach
// the pipeline by name, from the job's inputs (JobInputs::files()), resolved under DATA; a job
// whose stages read none gets none, whatever its inputs name.
TEST_F(JobRunnerFailureTest, theDeclaredInputFilesOfThePlannedStagesAreResolvedUnderData) {
  std::map<std::string, fs::path> seen;
  BakeBackend backend = realBackend();
  backend.bake = [&seen](const BakeInputs& inputs,
                         const BakeObserver&) -> protocol::StatusOr<std::vector<StageReport>> {
    seen = inputs.files;
    return protocol::invalidArgument("seen");
  };
  protocol::JobInputs inputs = inputsWithMesh();
  auto version = catalog_->version(version_);
  ASSERT_TRUE(version.isOk());
  inputs.reference = protocol::ReferenceVersion{model_, version->number, version->path};
  auto deviation = protocol::parseScene(R"({"effects":{"deviation":{"reference":{"model":1},"maxDistance":1}}})");
  ASSERT_TRUE(deviation.isOk());
  inputs.scene = *deviation;
  const catalog::Job measured = enqueue(inputs.toJsonText());
  ASSERT_TRUE(runOne(backend));
  expectFailedCleanly(measured, "seen");
  EXPECT_EQ(seen, (std::map<std::string, fs::path>{{"reference", fs::absolute(data_ / version->path)}}));

  inputs.scene = *protocol::parseScene(kScene);
  const catalog::Job plain = enqueue(inputs.toJsonText());
  ASSERT_TRUE(runOne(backend));
  expectFailedCleanly(plain, "seen");
  EXPECT_TRUE(seen.empty()) << "no planned stage reads the reference";
}

}  // namespace
}  // namespace patina::bake
