// Issue 6 item 4 and issue 4 ("photos + cameras through the server"): a real patina-server with a
// real patina-bake worker bakes a generated relief from synthetic registered photos uploaded
// through the API; the colour quality report flags the biased photo; staff adjustments (weight,
// exclusion, correction) re-bake through PUT /api/models/{id}/color/images/{name} and every
// version records them.
#include <draco/compression/decode.h>
#include <gtest/gtest.h>

#include "camera_text.h"
#include "color/synthetic_photos.h"
#include "generate/generate.h"
#include "patina/catalog/catalog.h"
#include "patina/catalog/model_file.h"
#include "patina/protocol/camera.h"
#include "raycast/ray_scene.h"
#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

constexpr int kShots = 6;
// Every mask, so the occluded (stencil) and the blurred (focus) photos do not hide the biased one.
const json kColorScene = json::parse(
    R"({"version":1,"kind":"object","effects":{"color":{"masks":["angle","depth","border","stencil","focus"]}}})");

class ColorIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    // A small relief (~10K triangles) and six 200x150 photos: shot_1 biased, shot_2 out of
    // focus, shot_3 with an occluder (synthetic_photos.h).
    const auto relief = patina::bake::color::makeTexturedRelief(72);
    const patina::bake::RayScene scene(relief.mesh);
    const auto shots =
        patina::bake::color::orbitShots(relief.mesh, kShots, 200, 150, {0, 0, 1}, 50, 2.6, -0.03, 0.0, 3);
    auto rig = patina::bake::color::writePhotoSet(relief, scene, shots, photos_.path(), 2);
    ASSERT_TRUE(rig.isOk()) << rig.status().toString();
    ASSERT_TRUE(patina::bake::writePly(relief.mesh, photos_.path() / "relief.ply").isOk());
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
    viewer_ = catalog.value()->createToken(patina::catalog::Role::kViewer, "test")->first;
    // Rate limits off: a test uploads several scans (photos, cameras, mesh each) in a few seconds.
    server_.start(dir_.path(),
                  {"--workers", "1", "--worker-arg", "--poll-ms", "--worker-arg", "100", "--rate-per-minute", "0"});
  }

  std::map<std::string, std::string> auth(const std::string& content_type = "") const {
    std::map<std::string, std::string> h = {{"Authorization", "Bearer " + staff_}};
    if (!content_type.empty()) h["Content-Type"] = content_type;
    return h;
  }

  HttpResult request(http::verb method, const std::string& target, const std::string& body = "",
                     const std::map<std::string, std::string>& headers = {}) {
    return httpRequest(server_.port(), method, target, body, headers);
  }

  std::string modelUrl(std::int64_t model) const { return "/api/models/" + std::to_string(model); }

  std::int64_t createModel(const std::string& name) {
    auto r = request(http::verb::post, "/api/models", json{{"name", name}, {"scene", kColorScene}}.dump(),
                     auth("application/json"));
    EXPECT_EQ(r.status, 201) << r.body;
    return r.json().value("id", std::int64_t{0});
  }

  void putPhoto(std::int64_t model, const std::string& name, const fs::path& file) {
    auto r = request(http::verb::put, modelUrl(model) + "/photos/" + name, readFile(file), auth("image/png"));
    ASSERT_EQ(r.status, 201) << name << ": " << r.body;
  }

  // Photos and cameras (Patina JSON unless `cameras` is given, sent as `content_type`) through
  // the API, then the mesh (which queues the bake): the job id.
  std::int64_t uploadScan(std::int64_t model, const std::string& cameras_body = "",
                          const std::string& content_type = "application/json") {
    for (int i = 0; i < kShots; ++i) {
      const std::string name = "shot_" + std::to_string(i) + ".png";
      putPhoto(model, name, photos_.path() / name);
    }
    auto cameras =
        request(http::verb::put, modelUrl(model) + "/cameras",
                cameras_body.empty() ? readFile(photos_.path() / "cameras.json") : cameras_body, auth(content_type));
    EXPECT_EQ(cameras.status, 201) << cameras.body;
    last_registration_ = cameras.json().value("registration", json());
    auto mesh = request(http::verb::put, modelUrl(model) + "/mesh?filename=relief.ply",
                        readFile(photos_.path() / "relief.ply"), auth("application/octet-stream"));
    EXPECT_EQ(mesh.status, 202) << mesh.body;
    return mesh.json().value("job", std::int64_t{0});
  }

  json colorReport(std::int64_t model) {
    auto r = request(http::verb::get, modelUrl(model) + "/color");
    EXPECT_EQ(r.status, 200) << r.body;
    return r.json();
  }

  // PUT .../color/images/{name}: the response (status + JSON).
  HttpResult adjust(std::int64_t model, const std::string& name, const json& body) {
    return request(http::verb::put, modelUrl(model) + "/color/images/" + name, body.dump(), auth("application/json"));
  }

  // Adjusts a photo and waits for the re-bake; returns the finished job.
  json adjustAndBake(std::int64_t model, const std::string& name, const json& body) {
    auto r = adjust(model, name, body);
    EXPECT_EQ(r.status, 202) << r.body;
    json done = waitForJob(server_.port(), staff_, r.json().value("job", std::int64_t{0}), std::chrono::seconds(60));
    EXPECT_EQ(done["state"], "done") << done.dump();
    return done;
  }

  // The scene a published version was baked with (its model file's scene), found by the path the
  // catalog records for it.
  json versionScene(std::int64_t model, int version) {
    auto row = patina::testsupport::openCatalogFor(dir_.path()).value()->versionByNumber(model, version);
    EXPECT_TRUE(row.isOk()) << row.status().toString();
    if (!row.isOk()) return json();
    auto file = patina::catalog::ModelFile::open(dir_.path() / row->path);
    EXPECT_TRUE(file.isOk()) << file.status().toString();
    return file.isOk() ? json::parse((*file)->sceneJson()) : json();
  }

  TempDir dir_{"color-integration"};
  TempDir photos_{"color-photos"};
  ServerProcess server_;
  std::string staff_, viewer_;
  json last_registration_;
};

// A multipart/form-data body as `curl -F f=@sparse/0/NAME …` sends it: one part per file, the
// file name with the client's folder.
constexpr const char* kBoundary = "------------------------3f9a61c2d0e84b17";
std::string multipartBody(const std::vector<std::pair<std::string, std::string>>& files) {
  std::string body;
  for (const auto& [name, text] : files) {
    body.append("--").append(kBoundary).append("\r\nContent-Disposition: form-data; name=\"f\"; filename=\"sparse/0/");
    body.append(name).append("\"\r\nContent-Type: application/octet-stream\r\n\r\n").append(text).append("\r\n");
  }
  return body + "--" + kBoundary + "--\r\n";
}
const std::string kMultipart = std::string("multipart/form-data; boundary=") + kBoundary;

// Every node chunk of a model's current version, by node id.
std::vector<std::string> chunksOf(unsigned short port, const json& model) {
  const std::string index_url = model["index"];
  auto index_res = httpRequest(port, http::verb::get, index_url);
  EXPECT_EQ(index_res.status, 200);
  const std::string base = index_url.substr(0, index_url.rfind('/') + 1);
  std::vector<std::string> chunks;
  for (const json& node : index_res.json()["nodes"]) {
    auto r = httpRequest(port, http::verb::get, base + node["url"].get<std::string>());
    EXPECT_EQ(r.status, 200);
    chunks.push_back(r.body);
  }
  return chunks;
}

const json& imageEntry(const json& report, const std::string& photo) {
  static const json kNone;
  for (const json& image : report["images"]) {
    if (image.value("photo", "") == photo) return image;
  }
  ADD_FAILURE() << "no report entry for " << photo << " in " << report.dump();
  return kNone;
}

// Every patch of every node decodes with Draco and carries the colour attribute (RGB + coverage).
void expectChunksDecodeWithColour(unsigned short port, const json& model) {
  const std::string index_url = model["index"];
  auto index_res = httpRequest(port, http::verb::get, index_url);
  ASSERT_EQ(index_res.status, 200);
  const json index = index_res.json();
  int color_id = -1;
  bool declared_normalized = false;
  for (const json& a : index["attributes"]) {
    if (a["name"] != "color") continue;
    color_id = a["dracoId"];
    declared_normalized = a.value("normalized", false);
  }
  EXPECT_TRUE(declared_normalized) << index["attributes"].dump();
  ASSERT_GE(color_id, 0) << index["attributes"].dump();
  const std::string base = index_url.substr(0, index_url.rfind('/') + 1);
  std::uint64_t covered = 0, vertices = 0;
  for (const json& node : index["nodes"]) {
    auto r = httpRequest(port, http::verb::get, base + node["url"].get<std::string>());
    ASSERT_EQ(r.status, 200);
    for (const json& patch : node["patches"]) {
      const std::size_t offset = patch["offset"], size = patch["size"];
      ASSERT_LE(offset + size, r.body.size());
      draco::DecoderBuffer buffer;
      buffer.Init(r.body.data() + offset, size);
      draco::Decoder decoder;
      auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
      ASSERT_TRUE(mesh.ok()) << mesh.status().error_msg_string();
      EXPECT_EQ(mesh.value()->num_faces(), patch["triangles"].get<std::uint32_t>());
      const draco::PointAttribute* color = mesh.value()->GetAttributeByUniqueId(static_cast<std::uint32_t>(color_id));
      ASSERT_NE(color, nullptr) << "node " << node["id"] << " has no colour";
      ASSERT_EQ(color->num_components(), 4);
      // The chunk says what the index says (issue 17 item 6): a normalised COLOR attribute.
      EXPECT_EQ(color->attribute_type(), draco::GeometryAttribute::COLOR);
      EXPECT_EQ(color->normalized(), declared_normalized);
      for (draco::PointIndex p(0); p < mesh.value()->num_points(); ++p) {
        std::array<std::uint8_t, 4> rgbc{};
        color->GetMappedValue(p, rgbc.data());
        ++vertices;
        covered += rgbc[3] > 0;
      }
    }
  }
  EXPECT_GT(covered, vertices / 2) << "most vertices are seen by some photo";
}

}  // namespace

TEST_F(ColorIntegrationTest, photosAndCamerasBakeThroughTheApiAndStaffAdjustmentsRebakeOnlyColour) {
  const std::int64_t model = createModel("relief with photos");
  const std::int64_t job = uploadScan(model);
  json done = waitForJob(server_.port(), staff_, job, std::chrono::seconds(60));
  ASSERT_EQ(done["state"], "done") << done.dump();
  std::vector<std::string> stages;
  for (const json& s : done["stages"]) stages.push_back(s["name"]);
  EXPECT_EQ(stages, (std::vector<std::string>{"ingest", "buildHierarchy", "bakeColor", "encodePatches", "publish"}));

  auto m = request(http::verb::get, modelUrl(model));
  ASSERT_EQ(m.status, 200);
  const json model_json = m.json();
  bool has_color = false;
  for (const json& a : model_json["attributes"]) has_color = has_color || a["name"] == "color";
  EXPECT_TRUE(has_color) << model_json["attributes"].dump();
  expectChunksDecodeWithColour(server_.port(), m.json());

  // The report lists every photo in camera order, flags the biased one and proposes a correction.
  json report = colorReport(model);  // a public model: no token needed to read
  EXPECT_EQ(report["version"], 1);
  EXPECT_EQ(report["adjustments"], json::object());
  ASSERT_EQ(report["images"].size(), static_cast<std::size_t>(kShots)) << report.dump();
  for (int i = 0; i < kShots; ++i) {
    const json& image = report["images"][i];
    EXPECT_EQ(image["photo"], "shot_" + std::to_string(i) + ".png");
    EXPECT_EQ(image["image"], image["photo"]);
    EXPECT_GT(image["points"].get<std::uint64_t>(), 0u);
    EXPECT_EQ(image["weight"], 1.0);
    EXPECT_EQ(image["excluded"], false);
    EXPECT_TRUE(image["appliedCorrection"].is_null());
  }
  const json& biased = imageEntry(report, "shot_1.png");
  EXPECT_EQ(biased["flagged"], true) << biased.dump();
  ASSERT_TRUE(biased.contains("correction")) << biased.dump();
  EXPECT_NE(biased["correction"]["status"], "refused") << biased.dump();
  EXPECT_GT(biased["correction"]["conditionNumber"].get<double>(), 1.0);
  EXPECT_EQ(imageEntry(report, "shot_0.png")["flagged"], false);
  EXPECT_EQ(report["report"]["source"], "photos");
  EXPECT_FALSE(report["report"].contains("images"));

  // Refusals: unknown photo 404, invalid values 400 with the field named, no staff token 401/403.
  auto unknown = adjust(model, "nope.png", {{"weight", 0.5}});
  EXPECT_EQ(unknown.status, 404) << unknown.body;
  EXPECT_EQ(unknown.json()["error"]["message"], "photo 'nope.png' not found in model " + std::to_string(model));
  auto traversal = adjust(model, "%2e%2e", {{"weight", 0.5}});
  EXPECT_TRUE(traversal.status == 404 || traversal.status == 400) << traversal.status << " " << traversal.body;
  auto bad_weight = adjust(model, "shot_3.png", {{"weight", 0.3}});
  EXPECT_EQ(bad_weight.status, 400) << bad_weight.body;
  EXPECT_EQ(bad_weight.json()["error"]["message"],
            R"(scene.effects.color.images["shot_3.png"].weight: must be one of 1, 0.5, 0.25, got 0.3)");
  auto bad_field = adjust(model, "shot_3.png", {{"weigth", 0.5}});
  EXPECT_EQ(bad_field.status, 400);
  EXPECT_EQ(bad_field.json()["error"]["message"],
            "color.images.shot_3.png.weigth: unknown field (expected one of weight, excluded, correction)");
  auto bad_correction = adjust(model, "shot_3.png", {{"correction", "identity"}});
  EXPECT_EQ(bad_correction.status, 400);
  auto anonymous = request(http::verb::put, modelUrl(model) + "/color/images/shot_3.png", R"({"weight":0.5})",
                           {{"Content-Type", "application/json"}});
  EXPECT_EQ(anonymous.status, 401);
  auto viewer = request(http::verb::put, modelUrl(model) + "/color/images/shot_3.png", R"({"weight":0.5})",
                        {{"Content-Type", "application/json"}, {"Authorization", "Bearer " + viewer_}});
  EXPECT_EQ(viewer.status, 403);
  EXPECT_EQ(colorReport(model)["adjustments"], json::object()) << "refused requests change nothing";

  // x1/2 on one photo: a new version whose scene records it, and whose report shows the weight.
  json halved = adjustAndBake(model, "shot_3.png", {{"weight", 0.5}});
  // Only bakeColor re-ran: the hierarchy came from the worker's bake cache (its key does not
  // include the colour effect).
  for (const json& s : halved["stages"]) {
    if (s["name"] == "buildHierarchy") EXPECT_EQ(s["metrics"].value("reused", false), true) << s.dump();
    if (s["name"] == "bakeColor") EXPECT_EQ(s["metrics"].value("reused", false), false) << s.dump();
  }
  report = colorReport(model);
  EXPECT_EQ(report["version"], 2);
  EXPECT_EQ(report["adjustments"], json::parse(R"({"shot_3.png":{"weight":0.5}})"));
  EXPECT_EQ(versionScene(model, 2)["effects"]["color"]["images"], json::parse(R"({"shot_3.png":{"weight":0.5}})"));
  EXPECT_FALSE(versionScene(model, 1)["effects"]["color"].contains("images")) << "version 1 keeps its scene";
  const json& half = imageEntry(report, "shot_3.png");
  EXPECT_EQ(half["weight"], 0.5);
  EXPECT_EQ(half["weightScale"], 0.5);
  EXPECT_EQ(half["adjusted"], true);
  EXPECT_LE(half["maxWeight"].get<double>(), 0.5 + 1e-6);
  EXPECT_EQ(imageEntry(report, "shot_0.png")["weight"], 1.0);

  // Exclude another photo: it contributes to no vertex; the others see what they saw before.
  const json before = report;
  adjustAndBake(model, "shot_4.png", {{"excluded", true}});
  report = colorReport(model);
  EXPECT_EQ(report["version"], 3);
  EXPECT_EQ(report["adjustments"], json::parse(R"({"shot_3.png":{"weight":0.5},"shot_4.png":{"excluded":true}})"));
  EXPECT_EQ(versionScene(model, 3)["effects"]["color"]["images"], report["adjustments"]);
  const json& excluded = imageEntry(report, "shot_4.png");
  EXPECT_EQ(excluded["excluded"], true);
  EXPECT_EQ(excluded["points"], 0);
  EXPECT_EQ(excluded["weightScale"], 0.0);
  EXPECT_EQ(report["report"]["excludedPhotos"], 1);
  for (const std::string photo : {"shot_0.png", "shot_1.png", "shot_2.png", "shot_3.png", "shot_5.png"}) {
    EXPECT_EQ(imageEntry(report, photo)["points"], imageEntry(before, photo)["points"]) << photo;
  }
  auto m3 = request(http::verb::get, modelUrl(model));
  expectChunksDecodeWithColour(server_.port(), m3.json());

  // Apply the proposed correction to the biased photo: recorded and applied in the next version.
  json proposed = imageEntry(report, "shot_1.png")["correction"]["matrix"];
  adjustAndBake(model, "shot_1.png", {{"correction", "proposed"}});
  report = colorReport(model);
  EXPECT_EQ(report["version"], 4);
  EXPECT_EQ(imageEntry(report, "shot_1.png")["appliedCorrection"], proposed);
  json flat = json::array();
  for (const json& row : proposed) {
    for (const json& v : row) flat.push_back(v);
  }
  EXPECT_EQ(versionScene(model, 4)["effects"]["color"]["images"]["shot_1.png"]["correction"], flat);
  EXPECT_LT(imageEntry(report, "shot_1.png")["coherenceDeltaE"].get<double>(),
            imageEntry(before, "shot_1.png")["coherenceDeltaE"].get<double>())
      << "the corrected photo agrees better with the blend";

  // Undo everything: the scene's colour effect is what it was before any adjustment.
  adjust(model, "shot_1.png", {{"correction", nullptr}});
  adjust(model, "shot_3.png", {{"weight", 1}});
  auto last = adjust(model, "shot_4.png", {{"excluded", false}});
  ASSERT_EQ(last.status, 202) << last.body;
  EXPECT_EQ(last.json()["adjustment"], json::object());
  EXPECT_EQ(colorReport(model)["adjustments"], json::object());
  json undone = waitForJob(server_.port(), staff_, last.json()["job"].get<std::int64_t>(), std::chrono::seconds(60));
  EXPECT_EQ(undone["state"], "done") << undone.dump();
}

TEST_F(ColorIntegrationTest, aPhotoWithoutACameraFailsTheJobNamingItAndNoReportMeans409) {
  const std::int64_t model = createModel("relief with a stray photo");
  putPhoto(model, "stray.png", photos_.path() / "shot_0.png");
  putPhoto(model, "shot_0.png", photos_.path() / "shot_0.png");
  // Nothing baked yet: there is no report to adjust from.
  auto early = adjust(model, "shot_0.png", {{"weight", 0.5}});
  EXPECT_EQ(early.status, 409) << early.body;
  EXPECT_EQ(
      early.json()["error"]["message"],
      "model " + std::to_string(model) + " has no colour report yet (bake it with effects.color, photos and cameras)");
  json empty = colorReport(model);
  EXPECT_TRUE(empty["report"].is_null());
  EXPECT_EQ(empty["images"], json::array());

  const std::int64_t job = uploadScan(model);
  json failed = waitForJob(server_.port(), staff_, job, std::chrono::seconds(60));
  ASSERT_EQ(failed["state"], "failed") << failed.dump();
  EXPECT_EQ(
      failed["error"],
      "bakeColor: cameras.json: no camera for photo stray.png (every photo needs a camera with its file name as image)");
  auto m = request(http::verb::get, modelUrl(model));
  EXPECT_TRUE(m.json()["version"].is_null()) << "nothing was published";
}

// Issue 17: a COLMAP text model of the same cameras, uploaded through the API in its envelope,
// is parsed when it arrives (the answer lists the photos it names) and bakes the same chunks,
// colours included, as the Patina JSON; a malformed one is refused at upload naming the file
// and the line, with no server path.
TEST_F(ColorIntegrationTest, aColmapRegistrationUploadedThroughTheApiBakesWhatItsPatinaJsonBakes) {
  const std::int64_t from_json = createModel("relief, Patina JSON cameras");
  json done = waitForJob(server_.port(), staff_, uploadScan(from_json), std::chrono::seconds(60));
  ASSERT_EQ(done["state"], "done") << done.dump();

  auto rig = patina::protocol::parsePatinaCameras(readFile(photos_.path() / "cameras.json"));
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  const patina::testsupport::ColmapText colmap = patina::testsupport::writeColmapOpenCv(*rig);
  const json envelope = {{"colmap", {{"cameras.txt", colmap.cameras}, {"images.txt", colmap.images}}}};
  const std::int64_t from_colmap = createModel("relief, COLMAP cameras");
  // Refused at upload: a line of images.txt that is not a pose.
  const json broken = {
      {"colmap", {{"cameras.txt", colmap.cameras}, {"images.txt", "1 1 0 0 0 0 0 x 1 shot_0.png\n\n"}}}};
  auto refused = request(http::verb::put, modelUrl(from_colmap) + "/cameras", broken.dump(), auth("application/json"));
  EXPECT_EQ(refused.status, 400) << refused.body;
  const std::string message = refused.json()["error"]["message"];
  EXPECT_EQ(message.rfind("images.txt: line 1", 0), 0u) << message;
  EXPECT_EQ(message.find(dir_.path().string()), std::string::npos) << message;

  done = waitForJob(server_.port(), staff_, uploadScan(from_colmap, envelope.dump()), std::chrono::seconds(60));
  ASSERT_EQ(done["state"], "done") << done.dump();
  json names = json::array();
  for (int i = 0; i < kShots; ++i) names.push_back("shot_" + std::to_string(i) + ".png");
  EXPECT_EQ(last_registration_,
            (json{{"format", "colmap"},
                  {"cameras", kShots},
                  {"photos", {{"present", names}, {"missing", json::array()}, {"extra", json::array()}}}}));

  auto a = request(http::verb::get, modelUrl(from_json));
  auto b = request(http::verb::get, modelUrl(from_colmap));
  ASSERT_EQ(a.status, 200);
  ASSERT_EQ(b.status, 200);
  const std::vector<std::string> chunks_json = chunksOf(server_.port(), a.json());
  const std::vector<std::string> chunks_colmap = chunksOf(server_.port(), b.json());
  ASSERT_EQ(chunks_json.size(), chunks_colmap.size());
  for (std::size_t i = 0; i < chunks_json.size(); ++i) EXPECT_EQ(chunks_json[i], chunks_colmap[i]) << "node " << i;
}

// Issue 17: a whole COLMAP model (with its points3D.txt) and a Bundler pair, each sent as its own
// files in one multipart PUT, bake the same chunks, colours included, as the same cameras in
// Patina JSON; the answer lists the photos the registration names against those the model has;
// files in a wrong format are refused at upload naming the file and the line, and no message
// names a path on the server.
TEST_F(ColorIntegrationTest, colmapAndBundlerFilesSentAsMultipartBakeWhatTheirPatinaJsonBakes) {
  auto rig = patina::protocol::parsePatinaCameras(readFile(photos_.path() / "cameras.json"));
  ASSERT_TRUE(rig.isOk()) << rig.status().toString();
  // Bundler's camera has its principal point at the image centre: the same cameras, in each
  // format, are these (the photos were shot 3.5 px off it, which blurs both bakes alike).
  patina::protocol::CameraRig centred = *rig;
  for (patina::protocol::Camera& c : centred.cameras) {
    ASSERT_EQ(c.fx, c.fy);
    ASSERT_EQ(c.k3, 0.0);
    c.cx = c.width / 2.0;
    c.cy = c.height / 2.0;
  }
  const std::string centred_json = patina::protocol::cameraRigToJson(centred).dump();
  const patina::testsupport::BundlerText bundler = patina::testsupport::writeBundler(centred);
  const patina::testsupport::ColmapText colmap = patina::testsupport::writeColmapOpenCv(centred);
  std::string points3d = "# 3D point list with one line of data per point:\n";
  for (int i = 1; i <= 20000; ++i) points3d += std::to_string(i) + " 0.5 1.25 -3 200 180 170 0.75 1 12 3 40\n";

  json names = json::array();
  for (int i = 0; i < kShots; ++i) names.push_back("shot_" + std::to_string(i) + ".png");
  std::map<std::string, std::vector<std::string>> chunks;
  for (const std::string format : {"patina", "colmap", "bundler"}) {
    const std::int64_t model = createModel("relief, " + format + " cameras");
    std::string body = centred_json, type = "application/json";
    if (format == "colmap") {
      body =
          multipartBody({{"cameras.txt", colmap.cameras}, {"images.txt", colmap.images}, {"points3D.txt", points3d}});
      type = kMultipart;
    } else if (format == "bundler") {
      body = multipartBody({{"bundle.out", bundler.bundle}, {"list.txt", bundler.list}});
      type = kMultipart;
    }
    json done = waitForJob(server_.port(), staff_, uploadScan(model, body, type), std::chrono::seconds(60));
    ASSERT_EQ(done["state"], "done") << format << ": " << done.dump();
    EXPECT_EQ(last_registration_,
              (json{{"format", format},
                    {"cameras", kShots},
                    {"photos", {{"present", names}, {"missing", json::array()}, {"extra", json::array()}}}}))
        << format;
    auto m = request(http::verb::get, modelUrl(model));
    ASSERT_EQ(m.status, 200);
    expectChunksDecodeWithColour(server_.port(), m.json());
    chunks[format] = chunksOf(server_.port(), m.json());
  }
  ASSERT_EQ(chunks["colmap"].size(), chunks["patina"].size());
  ASSERT_EQ(chunks["bundler"].size(), chunks["patina"].size());
  for (std::size_t i = 0; i < chunks["patina"].size(); ++i) {
    EXPECT_EQ(chunks["colmap"][i], chunks["patina"][i]) << "COLMAP, node " << i;
    EXPECT_EQ(chunks["bundler"][i], chunks["patina"][i]) << "Bundler, node " << i;
  }

  // Refused at upload, naming the file and its line; the model keeps no registration.
  const std::int64_t model = createModel("relief, refused registrations");
  putPhoto(model, "shot_0.png", photos_.path() / "shot_0.png");
  putPhoto(model, "stray.png", photos_.path() / "shot_1.png");
  auto refusal = [&](const std::vector<std::pair<std::string, std::string>>& files) {
    auto r = request(http::verb::put, modelUrl(model) + "/cameras", multipartBody(files), auth(kMultipart));
    EXPECT_EQ(r.status, 400) << r.body;
    std::string message = r.json()["error"]["message"];
    EXPECT_EQ(message.find(dir_.path().string()), std::string::npos) << message;
    EXPECT_EQ(message.find("staging"), std::string::npos) << message;
    return message;
  };
  std::string bad_bundle = bundler.bundle;
  bad_bundle.replace(bad_bundle.find('\n', bad_bundle.find('\n') + 1) + 1, 0, "1000 0 zero\n");
  EXPECT_EQ(refusal({{"bundle.out", bad_bundle}, {"list.txt", bundler.list}})
                .rfind("bundle.out: camera 0 (shot_0.png): line 3: ", 0),
            0u);
  EXPECT_EQ(refusal({{"cameras.txt", "1 PINHOLE 200 150 90 90 100\n"}, {"images.txt", colmap.images}}),
            "cameras.txt: line 1: camera 1: model PINHOLE takes 4 parameters, got 3");
  EXPECT_EQ(
      refusal({{"images.txt", colmap.images}, {"list.txt", bundler.list}}).rfind("COLMAP and Bundler files mixed", 0),
      0u);
  EXPECT_EQ(refusal({{"cameras.txt", colmap.cameras}}).rfind("images.txt is missing (got cameras.txt)", 0), 0u);
  // One of the tool's files sent alone, as a plain body: the answer says how to send them.
  auto alone = request(http::verb::put, modelUrl(model) + "/cameras", colmap.cameras, auth("text/plain"));
  EXPECT_EQ(alone.status, 400) << alone.body;
  EXPECT_NE(alone.json()["error"]["message"].get<std::string>().find(
                "this looks like COLMAP's cameras.txt sent alone; send the tool's files together, as "
                "multipart/form-data parts"),
            std::string::npos)
      << alone.body;
  auto cut = request(http::verb::put, modelUrl(model) + "/cameras",
                     multipartBody({{"bundle.out", bundler.bundle}}).substr(0, 200), auth(kMultipart));
  EXPECT_EQ(cut.status, 400) << cut.body;
  EXPECT_EQ(cut.json()["error"]["message"],
            std::string("multipart body: part 1 is cut off (the body ends before the closing --") + kBoundary + "--)");
  auto no_boundary = request(http::verb::put, modelUrl(model) + "/cameras", "x", auth("multipart/form-data"));
  EXPECT_EQ(no_boundary.status, 400) << no_boundary.body;
  auto stored = patina::testsupport::openCatalogFor(dir_.path()).value()->model(model);
  ASSERT_TRUE(stored.isOk()) << stored.status().toString();
  EXPECT_FALSE(json::parse(stored->inputs_json).contains("cameras")) << "nothing was stored: " << stored->inputs_json;

  // Accepted: the photos it names that the model lacks, and those the model has that it does
  // not name (the colour bake would fail on them).
  auto accepted =
      request(http::verb::put, modelUrl(model) + "/cameras",
              multipartBody({{"bundle.out", bundler.bundle}, {"list.txt", bundler.list}}), auth(kMultipart));
  ASSERT_EQ(accepted.status, 201) << accepted.body;
  json missing = names;
  missing.erase(missing.begin());
  EXPECT_EQ(accepted.json()["registration"],
            (json{{"format", "bundler"},
                  {"cameras", kShots},
                  {"photos", {{"present", {"shot_0.png"}}, {"missing", missing}, {"extra", {"stray.png"}}}}}));
}
