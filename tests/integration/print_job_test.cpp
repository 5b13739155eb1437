// Technical prints through the API and a real worker (issue 14; DESIGN.md "Inspection tools"):
// a patina-server takes the calibration solid and the print requests, patina-bake worker
// children bake it and render the prints.
//  - POST /api/models/{id}/prints → 202 {"print":{"id","job"}}; the worker renders it; GET
//    /api/prints/{pid} lists the files' URLs, which serve the TIFF (1600 x 500 at 0.1 mm/px, read
//    back by OpenImageIO's iinfo), the sidecar and the section's SVG;
//  - bad input → 4xx naming the JSON path; style color on a version without colour → 409 naming
//    the attribute; a model with no published version → 409; a version that does not exist → 404;
//  - a worker killed mid-print (PATINA_FAILPOINT=print.afterBand, after its first band of tiles):
//    no print file exists, the job is retried by the next worker and completes.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>

#include <map>

#include "generate/generate.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"
#include "test_catalog.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

class PrintJobTest : public ::testing::Test {
 protected:
  void SetUp() override {
    {
      auto catalog = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite");
      ASSERT_TRUE(catalog.isOk());
      staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
    }
    patina::bake::GenerateOptions options;
    options.kind = "calibration";
    auto mesh = patina::bake::generateMesh(options);
    ASSERT_TRUE(mesh.isOk());
    ASSERT_TRUE(patina::bake::writePly(*mesh, dir_.path() / "calibration.ply").isOk());
    server_.start(dir_.path());
    model_ = createModel("calibration");
    auto put = api(http::verb::put, "/api/models/" + std::to_string(model_) + "/mesh?filename=calibration.ply",
                   readFile(dir_.path() / "calibration.ply"), "application/octet-stream");
    ASSERT_EQ(put.status, 202) << put.body;
    const int status = runWorker("");
    ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  }

  std::int64_t createModel(const std::string& name) {
    auto created =
        api(http::verb::post, "/api/models",
            json{{"name", name}, {"scene", {{"version", 1}, {"kind", "object"}, {"effects", json::object()}}}}.dump(),
            "application/json");
    EXPECT_EQ(created.status, 201) << created.body;
    return created.json()["id"];
  }

  HttpResult api(http::verb method, const std::string& target, const std::string& body = "",
                 const std::string& type = "") {
    std::map<std::string, std::string> headers = {{"Authorization", "Bearer " + staff_}};
    if (!type.empty()) headers.emplace("Content-Type", type);
    return httpRequest(server_.port(), method, target, body, headers);
  }

  HttpResult postPrint(const json& body, std::int64_t model = 0) {
    return api(http::verb::post, "/api/models/" + std::to_string(model == 0 ? model_ : model) + "/prints", body.dump(),
               "application/json");
  }

  // One `patina-bake --data DIR --exit-when-idle` worker to its end; the wait status.
  int runWorker(const std::string& failpoint) {
    return patina::testsupport::runWorkerOnce(binaryPath("patina-bake"), dir_.path(), failpoint);
  }

  // Every regular file under DATA/prints/, relative to DATA.
  std::vector<std::string> printFiles() const {
    std::vector<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::recursive_directory_iterator(dir_.path() / "prints", ec)) {
      if (e.is_regular_file()) out.push_back(e.path().lexically_relative(dir_.path()).generic_string());
    }
    std::sort(out.begin(), out.end());
    return out;
  }

  TempDir dir_{"print-job"};
  ServerProcess server_;
  std::string staff_;
  std::int64_t model_ = 0;
};

const json kFront = {{"view", "front"},
                     {"center", {75, 20, 10}},
                     {"extent", {160, 50}},
                     {"mmPerPixel", 0.1},
                     {"style", "lambert"},
                     {"scaleBar", true},
                     {"sections", json::array({{{"point", {130, 20, 18}}, {"normal", {0, 0, 1}}}})}};

TEST_F(PrintJobTest, aPrintIsRenderedByAWorkerAndItsFilesAreServed) {
  auto posted = postPrint(kFront);
  ASSERT_EQ(posted.status, 202) << posted.body;
  const std::int64_t pid = posted.json()["print"]["id"], job = posted.json()["print"]["job"];
  auto queued = api(http::verb::get, "/api/prints/" + std::to_string(pid));
  ASSERT_EQ(queued.status, 200) << queued.body;
  EXPECT_EQ(queued.json()["state"], "queued");
  EXPECT_TRUE(queued.json()["files"]["tiff"].is_null());
  const int status = runWorker("");
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  auto done = api(http::verb::get, "/api/prints/" + std::to_string(pid));
  ASSERT_EQ(done.status, 200) << done.body;
  const json print = done.json();
  EXPECT_EQ(print["state"], "done") << done.body;
  EXPECT_EQ(print["job"], job);
  EXPECT_EQ(print["model"], model_);
  EXPECT_EQ(print["version"], 1);
  EXPECT_EQ(print["request"]["style"], "lambert");
  const std::string base = "/api/prints/" + std::to_string(pid) + "/files/";
  EXPECT_EQ(print["files"]["tiff"], base + "print.tif");
  EXPECT_EQ(print["files"]["preview"], base + "preview.png");
  EXPECT_EQ(print["files"]["json"], base + "print.json");
  ASSERT_EQ(print["files"]["sections"].size(), 1u);
  auto tiff = api(http::verb::get, print["files"]["tiff"]);
  ASSERT_EQ(tiff.status, 200);
  const fs::path copy = dir_.path() / "served.tif";
  {
    std::ofstream out(copy, std::ios::binary);
    out << tiff.body;
  }
  FILE* pipe = ::popen(("iinfo -v " + copy.string() + " 2>&1").c_str(), "r");
  std::string iinfo;
  char buffer[512];
  while (pipe != nullptr && std::fgets(buffer, sizeof buffer, pipe) != nullptr) iinfo += buffer;
  if (pipe != nullptr) ::pclose(pipe);
  EXPECT_NE(iinfo.find("1600 x  500, 1 channel, uint8 tiff"), std::string::npos) << iinfo;
  EXPECT_NE(iinfo.find("XResolution: 100"), std::string::npos) << iinfo;
  auto sidecar = api(http::verb::get, print["files"]["json"]);
  ASSERT_EQ(sidecar.status, 200);
  EXPECT_EQ(sidecar.json()["model"]["version"], 1);
  EXPECT_EQ(sidecar.json()["scale"]["pixelsPerCentimetre"], 100.0);
  auto svg = api(http::verb::get, print["files"]["sections"][0]);
  ASSERT_EQ(svg.status, 200);
  EXPECT_NE(svg.body.find("<polygon points="), std::string::npos);
  EXPECT_EQ(api(http::verb::get, base + "other.tif").status, 404);
  // Immutable like a chunk: a strong ETag, 304 on If-None-Match, a Range as 206.
  const std::string etag = tiff.header("etag");
  ASSERT_FALSE(etag.empty());
  EXPECT_EQ(tiff.header("content-type"), "image/tiff");
  EXPECT_EQ(httpRequest(server_.port(), http::verb::get, print["files"]["tiff"], "",
                        {{"Authorization", "Bearer " + staff_}, {"If-None-Match", etag}})
                .status,
            304);
  auto head = httpRequest(server_.port(), http::verb::get, print["files"]["tiff"], "",
                          {{"Authorization", "Bearer " + staff_}, {"Range", "bytes=0-7"}});
  EXPECT_EQ(head.status, 206);
  EXPECT_EQ(head.body, tiff.body.substr(0, 8));
  // The job went through like a bake: done, with the print stage's record.
  auto record = api(http::verb::get, "/api/jobs/" + std::to_string(job));
  EXPECT_EQ(record.json()["state"], "done");
  EXPECT_EQ(record.json()["stages"][0]["name"], "print");
  EXPECT_FALSE(fs::exists(dir_.path() / "staging" / ("job" + std::to_string(job))));
}

TEST_F(PrintJobTest, badRequestsAreRefusedNamingTheField) {
  struct Case {
    json body;
    int status;
    std::string message;
  };
  json parallel = kFront;
  parallel["view"] = {{"direction", {0, 0, -1}}, {"up", {0, 0, 2}}};
  json huge = kFront;
  huge["extent"] = {5000, 10};
  json color = kFront;
  color["style"] = "color";
  json missing = kFront;
  missing["version"] = 7;
  json zero = kFront;
  zero["sections"][0]["normal"] = {0, 0, 0};
  json nan_direction = kFront;
  nan_direction["view"] = {{"direction", {0, "NaN", -1}}, {"up", {0, 1, 0}}};
  json extent = kFront;
  extent["extent"] = {0, 5};
  for (const Case& c : {
           Case{parallel, 400, "print.view.up: must not be parallel to print.view.direction"},
           Case{huge, 400, "print.extent: 50000 x 100 px at mmPerPixel 0.1 is more than 40000 px a side"},
           Case{color, 409, "print.style: color needs the model's color attribute, which version 1 does not have"},
           Case{missing, 404, "print.version: model " + std::to_string(model_) + " has no version 7"},
           Case{zero, 400, "print.sections[0].normal: must not be zero"},
           Case{nan_direction, 400, "print.view.direction[1]: must be a finite number, got \"NaN\""},
           Case{extent, 400, "print.extent[0]: must be a number > 0 (model units), got 0"},
       }) {
    auto r = postPrint(c.body);
    EXPECT_EQ(r.status, c.status) << r.body;
    EXPECT_EQ(r.json()["error"]["message"], c.message) << r.body;
  }
  const std::int64_t unbaked = createModel("unbaked");
  auto r = postPrint(kFront, unbaked);
  EXPECT_EQ(r.status, 409) << r.body;
  EXPECT_EQ(r.json()["error"]["message"],
            "model " + std::to_string(unbaked) + " has no published version to print (bake it first)");
  EXPECT_EQ(api(http::verb::get, "/api/prints/99").status, 404);
  EXPECT_TRUE(printFiles().empty());
}

TEST_F(PrintJobTest, aWorkerKilledMidPrintLeavesNoFilesAndTheRetryCompletes) {
  auto posted = postPrint(kFront);
  ASSERT_EQ(posted.status, 202) << posted.body;
  const std::int64_t pid = posted.json()["print"]["id"], job = posted.json()["print"]["job"];
  int status = runWorker("print.afterBand");
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  EXPECT_TRUE(printFiles().empty());
  auto mid = api(http::verb::get, "/api/prints/" + std::to_string(pid));
  EXPECT_EQ(mid.json()["state"], "running");
  EXPECT_TRUE(mid.json()["files"]["tiff"].is_null());
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));  // the dead worker's lease ends
  status = runWorker("");
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  auto record = api(http::verb::get, "/api/jobs/" + std::to_string(job));
  EXPECT_EQ(record.json()["state"], "done") << record.body;
  EXPECT_EQ(record.json()["attempts"], 2);
  const std::string prefix = "prints/" + std::to_string(pid) + "/";
  EXPECT_EQ(printFiles(), (std::vector<std::string>{prefix + "preview.png", prefix + "print.json", prefix + "print.tif",
                                                    prefix + "section-0.svg"}));
  EXPECT_FALSE(fs::exists(dir_.path() / "staging" / ("job" + std::to_string(job))));
}

}  // namespace
