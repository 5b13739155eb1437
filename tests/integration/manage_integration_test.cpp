// Issue 19 item 3, model management, through a real patina-server and real patina-bake workers
// (SQLite, and PostgreSQL as pg.*):
//  - PATCH /api/models/{id} renames and changes visibility (400 naming the member for a bad one);
//  - a private model is invisible to anonymous clients — GET /api/models/{id} answers 401
//    {"code": "private"} (so the viewer can offer to sign in), every data route (index, chunks,
//    pack, layout, hot spots, thumbnails) and a WebSocket chunk request answer as for a model
//    that does not exist (404), and the list leaves it out — while a viewer token reads all of
//    it; made public again, anonymous clients read it;
//  - DELETE /api/models/{id} removes its rows and files (versions, bake cache, uploads no other
//    model uses) and keeps an upload another model shares; the deleted model's id is never
//    given to a later model; a delete cut off between its transaction and its file removals
//    leaves files the orphan sweep removes;
//  - every published version has a thumbnail, a 256 x 256 PNG (read back with OpenImageIO) that
//    is not blank, served with an ETag (304 on a match) and, per version, immutable caching.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <thread>

#include "generate/generate.h"
#include "patina/blobstore/blob_store.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"
#include "test_catalog.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

class ManageIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk()) << catalog.status().toString();
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "curator")->first;
    viewer_ = catalog.value()->createToken(patina::catalog::Role::kViewer, "visitor")->first;
    server_.start(dir_.path());
  }

  // A PLY of a generated mesh, its bytes.
  std::string meshBytes(const std::string& kind, std::uint64_t triangles, std::uint64_t seed) {
    patina::bake::GenerateOptions options;
    options.kind = kind;
    options.triangles = triangles;
    options.seed = seed;
    auto mesh = patina::bake::generateMesh(options);
    EXPECT_TRUE(mesh.isOk()) << mesh.status().toString();
    const fs::path file = dir_.path() / (kind + std::to_string(seed) + ".ply");
    EXPECT_TRUE(patina::bake::writePly(*mesh, file).isOk());
    std::string bytes = readFile(file);
    fs::remove(file);
    return bytes;
  }

  HttpResult api(http::verb method, const std::string& target, const std::string& token = "",
                 const std::string& body = "", const std::string& type = "application/json",
                 std::map<std::string, std::string> headers = {}) {
    if (!token.empty()) headers["Authorization"] = "Bearer " + token;
    if (!body.empty()) headers["Content-Type"] = type;
    return httpRequest(server_.port(), method, target, body, headers);
  }

  // A model with `mesh` baked by one worker run; its id.
  std::int64_t bakedModel(const std::string& name, const std::string& mesh) {
    HttpResult created =
        api(http::verb::post, "/api/models", staff_,
            json{{"name", name}, {"scene", {{"version", 1}, {"kind", "object"}, {"effects", json::object()}}}}.dump());
    EXPECT_EQ(created.status, 201) << created.body;
    const std::int64_t id = created.json()["id"];
    HttpResult put = api(http::verb::put, modelPath(id) + "/mesh?filename=" + name + ".ply", staff_, mesh,
                         "application/octet-stream");
    EXPECT_EQ(put.status, 202) << put.body;
    const int status = patina::testsupport::runWorkerOnce(binaryPath("patina-bake"), dir_.path(), "");
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
    EXPECT_EQ(api(http::verb::get, modelPath(id), staff_).json()["state"], "ready");
    return id;
  }

  static std::string modelPath(std::int64_t id) { return "/api/models/" + std::to_string(id); }

  // Every regular file under DATA/<folder>, relative to DATA.
  std::set<std::string> filesUnder(const std::string& folder) const {
    std::set<std::string> out;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir_.path() / folder, ec);
         !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (it->is_regular_file()) out.insert(fs::relative(it->path(), dir_.path()).generic_string());
    }
    return out;
  }

  // The first chunk URL of the model's current index, with its base.
  std::string firstChunkUrl(std::int64_t id, const std::string& token) {
    json model = api(http::verb::get, modelPath(id), token).json();
    const std::string index_url = model["index"];
    json index = api(http::verb::get, index_url, token).json();
    const std::string base = index_url.substr(0, index_url.rfind('/') + 1);
    return base + index["nodes"][0]["url"].get<std::string>();
  }

  TempDir dir_{"manage"};
  ServerProcess server_;
  std::string staff_, viewer_;
};

TEST_F(ManageIntegrationTest, renameAndVisibilityAreCheckedAndAPrivateModelIsReadableOnlyWithAToken) {
  const std::int64_t id = bakedModel("minerva", meshBytes("blob", 3000, 1));
  const std::string index_url = api(http::verb::get, modelPath(id)).json()["index"];
  const std::string chunk_url = firstChunkUrl(id, "");
  const std::string pack_url = index_url.substr(0, index_url.rfind('/') + 1) + "chunks.pack";
  // Anonymous reads while public (they also fill the server's cache of immutable answers).
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(api(http::verb::get, index_url).status, 200);
    EXPECT_EQ(api(http::verb::get, chunk_url).status, 200);
  }
  EXPECT_EQ(api(http::verb::get, index_url).header("cache-control"), "public, max-age=31536000, immutable");

  // Bad bodies: 400 naming the member; the roles.
  HttpResult bad = api(http::verb::patch, modelPath(id), staff_, json{{"visibility", "secret"}}.dump());
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("model.visibility"), std::string::npos) << bad.body;
  bad = api(http::verb::patch, modelPath(id), staff_, json{{"name", ""}}.dump());
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("model.name"), std::string::npos) << bad.body;
  bad = api(http::verb::patch, modelPath(id), staff_, json{{"name", "a\nb"}}.dump());
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("control characters"), std::string::npos) << bad.body;
  bad = api(http::verb::patch, modelPath(id), staff_, json{{"name", std::string(201, 'x')}}.dump());
  EXPECT_EQ(bad.status, 400);
  bad = api(http::verb::patch, modelPath(id), staff_, json{{"owner", "me"}}.dump());
  EXPECT_EQ(bad.status, 400);
  EXPECT_NE(bad.body.find("model.owner"), std::string::npos) << bad.body;
  EXPECT_EQ(api(http::verb::patch, modelPath(id), staff_, "{}").status, 400);
  EXPECT_EQ(api(http::verb::patch, modelPath(id), viewer_, json{{"name", "x"}}.dump()).status, 403);
  EXPECT_EQ(api(http::verb::patch, modelPath(id), "", json{{"name", "x"}}.dump()).status, 401);
  EXPECT_EQ(api(http::verb::patch, modelPath(999999), staff_, json{{"name", "x"}}.dump()).status, 404);

  // Rename and make private in one PATCH.
  HttpResult patched = api(http::verb::patch, modelPath(id), staff_,
                           json{{"name", "Minerva (Arezzo)"}, {"visibility", "private"}}.dump());
  ASSERT_EQ(patched.status, 200) << patched.body;
  EXPECT_EQ(patched.json()["name"], "Minerva (Arezzo)");
  EXPECT_EQ(patched.json()["visibility"], "private");
  EXPECT_EQ(patched.json()["public"], false);
  EXPECT_EQ(patched.json()["version"], 1);

  // Anonymous: the model route says "private"; every data route answers as for no model at all.
  HttpResult hidden = api(http::verb::get, modelPath(id));
  EXPECT_EQ(hidden.status, 401);
  EXPECT_EQ(hidden.json()["error"]["code"], "private");
  EXPECT_EQ(hidden.body.find("Minerva"), std::string::npos) << "nothing about the model but that it is private";
  const std::string not_found = api(http::verb::get, modelPath(987654) + "/layout").json()["error"]["code"];
  for (const std::string& url :
       {index_url, chunk_url, pack_url, modelPath(id) + "/layout", modelPath(id) + "/hotspots",
        modelPath(id) + "/thumbnail.png", index_url.substr(0, index_url.rfind('/') + 1) + "thumbnail.png"}) {
    HttpResult r = api(http::verb::get, url);
    EXPECT_EQ(r.status, 404) << url << " " << r.body.substr(0, 200);
    EXPECT_EQ(r.json()["error"]["code"], not_found) << url;
    EXPECT_EQ(r.json()["error"]["message"], "model " + std::to_string(id) + " not found") << url;
  }
  json listed = api(http::verb::get, "/api/models").json()["models"];
  EXPECT_TRUE(std::none_of(listed.begin(), listed.end(), [&](const json& m) { return m["id"] == id; }));
  {
    WsClient ws(server_.port());
    ws.send({{"type", "request"}, {"id", 1}, {"url", chunk_url}, {"priority", 1.0}});
    auto m = ws.read();
    EXPECT_FALSE(m.binary);
    EXPECT_EQ(m.header["status"], 404) << m.header.dump();
  }

  // A viewer token reads everything, over HTTP and the WebSocket, privately cached.
  HttpResult seen = api(http::verb::get, modelPath(id), viewer_);
  EXPECT_EQ(seen.status, 200);
  EXPECT_EQ(seen.json()["name"], "Minerva (Arezzo)");
  HttpResult index = api(http::verb::get, index_url, viewer_);
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.header("cache-control"), "private, max-age=31536000, immutable");
  EXPECT_EQ(api(http::verb::get, chunk_url, viewer_).status, 200);
  EXPECT_EQ(api(http::verb::get, modelPath(id) + "/thumbnail.png", viewer_).status, 200);
  listed = api(http::verb::get, "/api/models", viewer_).json()["models"];
  EXPECT_TRUE(std::any_of(listed.begin(), listed.end(), [&](const json& m) { return m["id"] == id; }));
  {
    WsClient ws(server_.port(), viewer_);
    ws.send({{"type", "request"}, {"id", 1}, {"url", chunk_url}, {"priority", 1.0}});
    auto m = ws.read();
    EXPECT_TRUE(m.binary) << m.header.dump();
    EXPECT_EQ(m.header["type"], "chunk");
  }

  // Public again: anonymous clients read it.
  ASSERT_EQ(api(http::verb::patch, modelPath(id), staff_, json{{"visibility", "public"}}.dump()).status, 200);
  EXPECT_EQ(api(http::verb::get, modelPath(id)).status, 200);
  for (int i = 0; i < 2; ++i) EXPECT_EQ(api(http::verb::get, chunk_url).status, 200);

  // Made private by another server sharing the catalog (here: the catalog written directly):
  // this server, whose caches hold the model's open version and its anonymous answers, stops
  // serving them once it re-reads the model (kVisibilityRecheckMs, 1 s).
  auto catalog = patina::testsupport::openCatalogFor(dir_.path());
  ASSERT_TRUE(catalog.isOk());
  ASSERT_TRUE((*catalog)->updateModel(id, {.name = std::nullopt, .is_public = false}).isOk());
  int status = 200;
  for (int tries = 0; tries < 300 && status == 200; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    status = api(http::verb::get, chunk_url).status;
  }
  EXPECT_EQ(status, 404) << "another server's change reaches the caches";
  EXPECT_EQ(api(http::verb::get, index_url).status, 404);
}

TEST_F(ManageIntegrationTest, everyPublishedVersionHasAThumbnailThatIsAPngOfTheRightSizeAndNotBlank) {
  const std::int64_t id = bakedModel("relief", meshBytes("relief", 20000, 3));
  json model = api(http::verb::get, modelPath(id)).json();
  ASSERT_TRUE(model["thumbnail"].is_string()) << model.dump();
  EXPECT_EQ(model["thumbnail"], modelPath(id) + "/versions/1/thumbnail.png");
  HttpResult versioned = api(http::verb::get, model["thumbnail"]);
  ASSERT_EQ(versioned.status, 200) << versioned.body.substr(0, 200);
  EXPECT_EQ(versioned.header("content-type"), "image/png");
  EXPECT_EQ(versioned.header("cache-control"), "public, max-age=31536000, immutable");
  const std::string etag = versioned.header("etag");
  ASSERT_FALSE(etag.empty());
  EXPECT_EQ(api(http::verb::get, model["thumbnail"], "", "", "", {{"If-None-Match", etag}}).status, 304);
  HttpResult current = api(http::verb::get, modelPath(id) + "/thumbnail.png");
  ASSERT_EQ(current.status, 200);
  EXPECT_EQ(current.body, versioned.body);
  EXPECT_EQ(current.header("cache-control"), "public, no-cache");
  EXPECT_EQ(current.header("etag"), etag);
  EXPECT_EQ(api(http::verb::get, modelPath(id) + "/versions/7/thumbnail.png").status, 404);

  // Read back: 256 x 256, and a picture (the model in front of the background), not one colour.
  const char* keep = std::getenv("PATINA_TEST_KEEP_THUMBNAIL");  // a path to look at it
  const fs::path png = keep != nullptr ? fs::path(keep) : dir_.path() / "thumbnail.png";
  {
    std::ofstream out(png, std::ios::binary);
    out << versioned.body;
  }
  auto in = OIIO::ImageInput::open(png.string());
  ASSERT_TRUE(in) << OIIO::geterror();
  const OIIO::ImageSpec& spec = in->spec();
  EXPECT_EQ(spec.width, 256);
  EXPECT_EQ(spec.height, 256);
  std::vector<float> pixels(std::size_t(spec.width) * std::size_t(spec.height) * std::size_t(spec.nchannels));
  ASSERT_TRUE(in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, pixels.data()));
  in->close();
  double sum = 0, sum2 = 0;
  std::set<int> levels;
  for (float v : pixels) {
    sum += v;
    sum2 += double(v) * v;
    levels.insert(int(std::lround(v * 255)));
  }
  const double mean = sum / double(pixels.size());
  const double stddev = std::sqrt(std::max(0.0, sum2 / double(pixels.size()) - mean * mean));
  std::cout << "thumbnail: " << spec.nchannels << " channels, mean " << mean << ", stddev " << stddev << ", "
            << levels.size() << " levels\n";
  EXPECT_GT(stddev, 0.05);
  EXPECT_GT(levels.size(), 32u) << "shaded, not a flat silhouette";
}

TEST_F(ManageIntegrationTest, deletingAModelFreesItsFilesButKeepsAnUploadAnotherModelShares) {
  const std::string shared = meshBytes("blob", 3000, 5);
  const std::string own = meshBytes("blob", 3000, 6);
  const std::int64_t keep = bakedModel("keeper", shared);
  const std::int64_t gone = bakedModel("doomed", own);
  // The doomed model also gets the shared mesh's bytes, then its own again (its inputs name its
  // own; an earlier job of it names the shared one).
  HttpResult put =
      api(http::verb::put, modelPath(gone) + "/mesh?filename=shared.ply", staff_, shared, "application/octet-stream");
  ASSERT_EQ(put.status, 202) << put.body;
  ASSERT_EQ(patina::testsupport::runWorkerOnce(binaryPath("patina-bake"), dir_.path(), ""), 0);
  put = api(http::verb::put, modelPath(gone) + "/mesh?filename=own.ply", staff_, own, "application/octet-stream");
  ASSERT_EQ(put.status, 202) << put.body;
  ASSERT_EQ(patina::testsupport::runWorkerOnce(binaryPath("patina-bake"), dir_.path(), ""), 0);
  const std::string shared_sha = patina::catalog::sha256Hex(shared);
  const std::string own_sha = patina::catalog::sha256Hex(own);
  const std::string gone_models = "models/" + std::to_string(gone);
  ASSERT_EQ(filesUnder(gone_models).size(), 9u) << "three versions: index, pack, thumbnail each";
  ASSERT_FALSE(filesUnder("cache/model" + std::to_string(gone)).empty());
  ASSERT_TRUE(fs::exists(dir_.path() / "uploads" / own_sha));
  const std::string keep_chunk = firstChunkUrl(keep, "");
  const std::string gone_chunk = firstChunkUrl(gone, "");
  ASSERT_EQ(api(http::verb::get, gone_chunk).status, 200);  // open in the server's caches

  patina::blobstore::LocalBlobStore blobs(dir_.path());
  const std::string export_key = "exports/" + std::to_string(gone) + "/3/glb/cut-0.5.glb";
  ASSERT_TRUE(blobs.putBytes(export_key, "glTF").isOk());
  EXPECT_EQ(api(http::verb::delete_, modelPath(gone), viewer_).status, 403);
  EXPECT_EQ(api(http::verb::delete_, modelPath(gone)).status, 401);
  HttpResult deleted = api(http::verb::delete_, modelPath(gone), staff_);
  ASSERT_EQ(deleted.status, 204) << deleted.body;
  EXPECT_EQ(api(http::verb::delete_, modelPath(gone), staff_).status, 404);

  // Its rows and files are gone; the shared upload and the other model are untouched.
  EXPECT_EQ(api(http::verb::get, modelPath(gone), staff_).status, 404);
  EXPECT_EQ(api(http::verb::get, gone_chunk).status, 404);
  EXPECT_TRUE(filesUnder(gone_models).empty());
  EXPECT_TRUE(filesUnder("cache/model" + std::to_string(gone)).empty());
  EXPECT_TRUE(filesUnder("exports/" + std::to_string(gone)).empty());
  EXPECT_FALSE(fs::exists(dir_.path() / "uploads" / own_sha));
  EXPECT_TRUE(fs::exists(dir_.path() / "uploads" / shared_sha));
  EXPECT_EQ(readFile(dir_.path() / "uploads" / shared_sha), shared);
  auto catalog = patina::testsupport::openCatalogFor(dir_.path());
  ASSERT_TRUE(catalog.isOk());
  EXPECT_EQ((*catalog)->model(gone).status().code(), patina::protocol::StatusCode::kNotFound);
  EXPECT_TRUE((*catalog)->listVersions(gone)->empty());
  EXPECT_TRUE((*catalog)->listJobs(gone)->empty());
  EXPECT_EQ(api(http::verb::get, keep_chunk).status, 200);
  // The kept model re-bakes from the shared upload.
  ASSERT_EQ(api(http::verb::post, modelPath(keep) + "/bake", staff_).status, 202);
  ASSERT_EQ(patina::testsupport::runWorkerOnce(binaryPath("patina-bake"), dir_.path(), ""), 0);
  EXPECT_EQ(api(http::verb::get, modelPath(keep)).json()["version"], 2);
  // Nothing is left for the sweep: the delete removed it all.
  EXPECT_EQ((*catalog)->sweepOrphanFiles(dir_.path(), 0).value(), 0);

  // A later model never gets the deleted id.
  HttpResult next = api(http::verb::post, "/api/models", staff_,
                        json{{"name", "next"}, {"scene", {{"version", 1}, {"kind", "object"}}}}.dump());
  ASSERT_EQ(next.status, 201);
  EXPECT_GT(next.json()["id"].get<std::int64_t>(), gone);
}

TEST_F(ManageIntegrationTest, aDeleteCutOffAfterItsTransactionLeavesOnlyFilesTheSweepRemoves) {
  const std::int64_t id = bakedModel("interrupted", meshBytes("blob", 3000, 8));
  auto catalog = patina::testsupport::openCatalogFor(dir_.path());
  ASSERT_TRUE(catalog.isOk());
  // The one upload (its file name is its hash).
  const std::string sha = (*fs::directory_iterator(dir_.path() / "uploads")).path().filename().string();
  // An export of it (docs/export.md keys) and a hot-spot image, as the server would have stored them.
  patina::blobstore::LocalBlobStore blobs(dir_.path());
  const std::string export_key = "exports/" + std::to_string(id) + "/1/glb/cut-0.5.glb";
  const std::string image_key = "images/" + std::to_string(id) + "/" + std::string(64, 'a') + ".png";
  ASSERT_TRUE(blobs.putBytes(export_key, "glTF").isOk());
  ASSERT_TRUE(blobs.putBytes(image_key, "png").isOk());
  // The transaction alone (the server killed right after it): rows gone, files still there.
  auto deleted = (*catalog)->deleteModel(id);
  ASSERT_TRUE(deleted.isOk()) << deleted.status().toString();
  EXPECT_EQ(deleted->version_paths, std::vector<std::string>{"models/" + std::to_string(id) + "/1"});
  EXPECT_EQ(deleted->freed_uploads, std::vector<std::string>{sha});
  EXPECT_FALSE(filesUnder("models/" + std::to_string(id)).empty());
  EXPECT_FALSE(filesUnder("cache/model" + std::to_string(id)).empty());
  // No row names a missing file; the sweep removes what no row names.
  auto swept = (*catalog)->sweepOrphanFiles(dir_.path(), 0);
  ASSERT_TRUE(swept.isOk()) << swept.status().toString();
  EXPECT_GT(*swept, 0);
  EXPECT_TRUE(filesUnder("models/" + std::to_string(id)).empty());
  EXPECT_TRUE(filesUnder("cache/model" + std::to_string(id)).empty());
  EXPECT_FALSE(fs::exists(dir_.path() / "uploads" / sha));
  EXPECT_FALSE(fs::exists(dir_.path() / export_key));
  EXPECT_FALSE(fs::exists(dir_.path() / image_key));
  EXPECT_EQ(api(http::verb::get, modelPath(id)).status, 404);
}

}  // namespace
