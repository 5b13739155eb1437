// A scan uploaded as one ZIP (issue 16): PUT /api/models/{id}/mesh checks the archive when the
// body ends, with the worker's rules (protocol/scan_archive.h); a bad one is a 400 naming the
// entry and nothing is stored.
#include <zip.h>

#include "server_fixture.h"

namespace patina::testing {
namespace {

std::string zipBytes(const fs::path& dir, const std::vector<std::pair<std::string, std::string>>& entries) {
  const fs::path file = dir / "made.zip";
  int error = 0;
  zip_t* z = zip_open(file.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &error);
  EXPECT_NE(z, nullptr);
  for (const auto& [name, bytes] : entries) {
    zip_source_t* src = zip_source_buffer(z, bytes.data(), bytes.size(), 0);
    EXPECT_GE(zip_file_add(z, name.c_str(), src, ZIP_FL_ENC_UTF_8), 0) << name;
  }
  EXPECT_EQ(zip_close(z), 0);
  std::ifstream in(file, std::ios::binary);
  std::string out{std::istreambuf_iterator<char>(in), {}};
  fs::remove(file);
  return out;
}

class ScanUploadTest : public ServerFixture {};

TEST_F(ScanUploadTest, badArchivesAreRefusedNamingTheEntryAndNothingIsStored) {
  startServer();
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  const std::string zeros(std::size_t{32} << 20, '\0');
  struct Case {
    std::string bytes;
    std::string message;
  };
  const std::vector<Case> cases = {
      {zipBytes(dir_.path(), {{"scan.obj", obj}, {"../evil.png", "x"}}),
       "scan.zip: entry '../evil.png': a name climbing out of the archive"},
      {zipBytes(dir_.path(), {{"scan.obj", obj}, {"zeros.bin", zeros}}), "scan.zip: entry 'zeros.bin': "},
      {zipBytes(dir_.path(), {{"a.obj", obj}, {"b.obj", obj}}), "scan.zip: several meshes in the archive"},
  };
  for (const Case& c : cases) {
    auto r = httpRequest(server_.port(), http::verb::put, modelPath() + "/mesh?filename=scan.zip", c.bytes,
                         {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/zip"}});
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_NE(r.body.find(c.message), std::string::npos) << r.body;
    EXPECT_FALSE(fs::exists(dir_.path() / "uploads" / catalog::sha256Hex(c.bytes)))
        << "a refused archive is not stored";
  }
  const std::string good = zipBytes(dir_.path(), {{"scan/scan.obj", obj}, {"scan/notes.txt", "fine"}});
  auto r = httpRequest(server_.port(), http::verb::put, modelPath() + "/mesh?filename=scan.zip", good,
                       {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/zip"}});
  EXPECT_EQ(r.status, 202) << r.body;
  EXPECT_TRUE(fs::exists(dir_.path() / "uploads" / catalog::sha256Hex(good)));
}

// A ZIP that came by tus (stored as a plain upload: tus knows nothing of meshes) gets the same
// archive checks when it is attached as the mesh: a bad one is a 400 naming the entry, and it is
// not attached: no job, the model's inputs unchanged. A good one is attached and queued.
TEST_F(ScanUploadTest, aTusUploadedZipIsCheckedWhenAttachedAsTheMesh) {
  startServer();
  const std::string obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  auto tus = [&](const std::string& bytes) {
    auto created = httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                               {{"Authorization", "Bearer " + staff_},
                                {"Tus-Resumable", "1.0.0"},
                                {"Upload-Length", std::to_string(bytes.size())}});
    EXPECT_EQ(created.status, 201) << created.body;
    std::string id = created.json().value("id", std::string());
    auto patched = httpRequest(server_.port(), http::verb::patch, "/api/uploads/" + id, bytes,
                               {{"Authorization", "Bearer " + staff_},
                                {"Tus-Resumable", "1.0.0"},
                                {"Upload-Offset", "0"},
                                {"Content-Type", "application/offset+octet-stream"}});
    EXPECT_EQ(patched.status, 204) << patched.body;
    return id;
  };
  auto attach = [&](const std::string& upload) {
    return httpRequest(server_.port(), http::verb::post, modelPath() + "/attach",
                       nlohmann::json{{"upload", upload}, {"as", "mesh"}, {"filename", "scan.zip"}}.dump(),
                       {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/json"}});
  };
  auto openCatalog = [&] {
    auto opened = catalog::Catalog::open(dir_.path() / "patina.sqlite");
    EXPECT_TRUE(opened.isOk()) << opened.status().toString();
    return std::move(opened).value();
  };
  std::size_t jobs_before = 0;
  std::string inputs_before;
  {
    auto cat = openCatalog();
    jobs_before = cat->listJobs(model_)->size();
    inputs_before = cat->model(model_)->inputs_json;
  }
  const std::string zeros(std::size_t{32} << 20, '\0');
  const std::vector<std::pair<std::string, std::string>> bad = {
      {zipBytes(dir_.path(), {{"scan.obj", obj}, {"../evil.png", "x"}}),
       "scan.zip: entry '../evil.png': a name climbing out of the archive"},
      {zipBytes(dir_.path(), {{"scan.obj", obj}, {"/etc/evil.png", "x"}}), "scan.zip: entry '/etc/evil.png': "},
      {zipBytes(dir_.path(), {{"scan.obj", obj}, {"zeros.bin", zeros}}), "scan.zip: entry 'zeros.bin': "},
      {zipBytes(dir_.path(), {{"notes.txt", "no mesh"}}), "scan.zip: "},
  };
  for (const auto& [bytes, message] : bad) {
    const std::string upload = tus(bytes);
    auto r = attach(upload);
    EXPECT_EQ(r.status, 400) << r.body;
    EXPECT_NE(r.body.find(message), std::string::npos) << r.body;
    EXPECT_FALSE(r.json().contains("job")) << r.body;
  }
  {
    auto cat = openCatalog();
    EXPECT_EQ(cat->listJobs(model_)->size(), jobs_before) << "a refused archive queues no bake";
    EXPECT_EQ(cat->model(model_)->inputs_json, inputs_before) << "a refused archive is not attached";
  }
  const std::string good = zipBytes(dir_.path(), {{"scan/scan.obj", obj}, {"scan/notes.txt", "fine"}});
  auto r = attach(tus(good));
  EXPECT_EQ(r.status, 202) << r.body;
  EXPECT_TRUE(r.json().contains("job")) << r.body;
  auto cat = openCatalog();
  EXPECT_EQ(cat->listJobs(model_)->size(), jobs_before + 1);
  EXPECT_NE(cat->model(model_)->inputs_json.find(catalog::sha256Hex(good)), std::string::npos);
}

TEST_F(ScanUploadTest, scanFilesAreStoredByName) {
  startServer();
  const std::string mtl = "newmtl a\nmap_Kd tex.png\n";
  auto r = httpRequest(server_.port(), http::verb::put, modelPath() + "/scan-files/scan.mtl", mtl,
                       {{"Authorization", "Bearer " + staff_}, {"Content-Type", "text/plain"}});
  EXPECT_EQ(r.status, 201) << r.body;
  EXPECT_TRUE(fs::exists(dir_.path() / "uploads" / catalog::sha256Hex(mtl)));
  auto bad = httpRequest(server_.port(), http::verb::put, modelPath() + "/scan-files/..%2fx.png", "x",
                         {{"Authorization", "Bearer " + staff_}});
  EXPECT_EQ(bad.status, 400) << bad.body;
  auto viewer = httpRequest(server_.port(), http::verb::put, modelPath() + "/scan-files/a.png", "x",
                            {{"Authorization", "Bearer " + viewer_}});
  EXPECT_EQ(viewer.status, 403) << viewer.body;
}

}  // namespace
}  // namespace patina::testing
