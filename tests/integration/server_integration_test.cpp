// Issue 4, "Done when": a real patina-server on 127.0.0.1 (ephemeral port) supervising real
// patina-bake worker processes over real SQLite files.
#include <draco/compression/decode.h>
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "ingest/ingest.h"
#include "patina/catalog/catalog.h"
#include "server_harness.h"

namespace fs = std::filesystem;
using namespace patina::testing;
using nlohmann::json;

namespace {

const fs::path kIgea = fs::path(PATINA_SHARED_DATA) / "igea.ply";
const fs::path kBunny = fs::path(PATINA_SHARED_DATA) / "stanford-bunny.obj";
// Geometry only: the pipeline's ingest -> buildHierarchy -> encodePatches -> publish.
const json kPlainScene = {{"version", 1}, {"kind", "object"}, {"effects", json::object()}};

class ServerIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kIgea)) << "needs ../shared/data/igea.ply";
    auto catalog = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(catalog.isOk());
    staff_ = catalog.value()->createToken(patina::catalog::Role::kStaff, "test")->first;
  }

  void startServer(int workers, std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--workers",    std::to_string(workers),
                                     "--worker-arg", "--lease-ms",
                                     "--worker-arg", "1500",
                                     "--worker-arg", "--heartbeat-ms",
                                     "--worker-arg", "200",
                                     "--worker-arg", "--poll-ms",
                                     "--worker-arg", "100"};
    args.insert(args.end(), extra.begin(), extra.end());
    server_.start(dir_.path(), args);
  }

  std::map<std::string, std::string> auth() const { return {{"Authorization", "Bearer " + staff_}}; }

  std::int64_t createModel(const std::string& name) {
    auto r = httpRequest(server_.port(), http::verb::post, "/api/models",
                         json{{"name", name}, {"scene", kPlainScene}}.dump(),
                         {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/json"}});
    EXPECT_EQ(r.status, 201) << r.body;
    return r.json()["id"].get<std::int64_t>();
  }

  std::int64_t putMesh(std::int64_t model, const std::string& bytes, const std::string& filename) {
    auto r = httpRequest(server_.port(), http::verb::put,
                         "/api/models/" + std::to_string(model) + "/mesh?filename=" + filename, bytes,
                         {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/octet-stream"}});
    EXPECT_EQ(r.status, 202) << r.body;
    return r.json().value("job", std::int64_t{0});
  }

  TempDir dir_{"integration"};
  ServerProcess server_;
  std::string staff_;
};

struct DecodedChunk {
  std::uint64_t triangles = 0;
  std::string error;
};

// Decodes every patch of a chunk with Draco; checks each patch's triangle count against the index.
DecodedChunk decodeChunk(const json& node, const std::string& bytes) {
  DecodedChunk out;
  for (const auto& patch : node["patches"]) {
    std::uint64_t offset = patch["offset"], size = patch["size"];
    if (offset + size > bytes.size()) {
      out.error = "patch past the chunk end";
      return out;
    }
    draco::DecoderBuffer buffer;
    buffer.Init(bytes.data() + offset, size);
    draco::Decoder decoder;
    auto mesh = decoder.DecodeMeshFromBuffer(&buffer);
    if (!mesh.ok()) {
      out.error = mesh.status().error_msg_string();
      return out;
    }
    if (mesh.value()->num_faces() != patch["triangles"].get<std::uint64_t>()) {
      out.error = "patch triangle count differs from the index";
      return out;
    }
    out.triangles += mesh.value()->num_faces();
  }
  return out;
}

// The finest cut: every patch that points to the sink.
std::uint64_t finestCutTriangles(const json& index) {
  std::uint64_t n = 0;
  for (const auto& node : index["nodes"]) {
    for (const auto& p : node["patches"]) {
      if (p["child"].is_null()) n += p["triangles"].get<std::uint64_t>();
    }
  }
  return n;
}

int countFiles(const fs::path& dir) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

}  // namespace

TEST_F(ServerIntegrationTest, igeaByPutBakesAndEveryChunkDecodesOverHttpAndWebSocket) {
  startServer(1);
  std::int64_t model = createModel("igea");
  WsClient ws(server_.port(), staff_);
  std::int64_t job = putMesh(model, readFile(kIgea), "igea.ply");
  ws.send({{"type", "subscribe"}, {"job", job}});
  // Progress is pushed: the last pushed state is done.
  std::set<std::string> states;
  for (int i = 0; i < 500; ++i) {
    auto m = ws.read(std::chrono::milliseconds(60000));
    ASSERT_EQ(m.header["type"], "job") << m.header.dump();
    states.insert(m.header["job"]["state"].get<std::string>());
    if (m.header["job"]["state"] == "done" || m.header["job"]["state"] == "failed") break;
  }
  EXPECT_TRUE(states.count("done")) << "pushed states never reached done";
  json done = waitForJob(server_.port(), staff_, job);
  ASSERT_EQ(done["state"], "done") << done.dump();
  std::vector<std::string> stage_names;
  for (const auto& s : done["stages"]) stage_names.push_back(s["name"]);
  EXPECT_EQ(stage_names, (std::vector<std::string>{"ingest", "buildHierarchy", "encodePatches", "publish"}));

  auto m = httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model));
  ASSERT_EQ(m.json()["state"], "ready") << m.body;
  std::string index_url = m.json()["index"];
  auto index_res = httpRequest(server_.port(), http::verb::get, index_url);
  ASSERT_EQ(index_res.status, 200);
  json index = index_res.json();
  EXPECT_EQ(finestCutTriangles(index), 268686u);
  std::string base = index_url.substr(0, index_url.rfind('/') + 1);

  std::uint64_t decoded = 0;
  std::map<std::int64_t, std::string> http_chunks;
  for (const auto& node : index["nodes"]) {
    auto r = httpRequest(server_.port(), http::verb::get, base + node["url"].get<std::string>());
    ASSERT_EQ(r.status, 200);
    EXPECT_EQ(r.header("cache-control"), "public, max-age=31536000, immutable");
    EXPECT_EQ(r.body.size(), node["bytes"].get<std::size_t>());
    DecodedChunk d = decodeChunk(node, r.body);
    ASSERT_TRUE(d.error.empty()) << "node " << node["id"] << ": " << d.error;
    decoded += d.triangles;
    http_chunks[node["id"]] = r.body;
  }
  EXPECT_GE(decoded, 268686u);

  // The same chunks over the WebSocket, requested with priorities.
  std::int64_t id = 0;
  for (const auto& node : index["nodes"]) {
    ws.send({{"type", "request"},
             {"id", ++id},
             {"url", base + node["url"].get<std::string>()},
             {"priority", static_cast<double>(id)}});
  }
  std::map<std::int64_t, std::string> ws_chunks;
  while (ws_chunks.size() < index["nodes"].size()) {
    auto c = ws.read();
    if (!c.binary) continue;  // job updates may still arrive
    ASSERT_EQ(c.header["type"], "chunk");
    ws_chunks[c.header["id"].get<std::int64_t>()] = c.payload;
  }
  id = 0;
  for (const auto& node : index["nodes"]) {
    const std::string& bytes = ws_chunks[++id];
    EXPECT_EQ(bytes, http_chunks[node["id"]]) << "node " << node["id"];
    EXPECT_TRUE(decodeChunk(node, bytes).error.empty());
  }
  ws.close();
}

TEST_F(ServerIntegrationTest, igeaByResumableUploadInterruptedHalfwayResumesAndBakes) {
  startServer(1);
  std::int64_t model = createModel("igea-tus");
  std::string bytes = readFile(kIgea);
  auto tus = [&](std::map<std::string, std::string> h) {
    h["Authorization"] = "Bearer " + staff_;
    h["Tus-Resumable"] = "1.0.0";
    return h;
  };
  auto created =
      httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                  tus({{"Upload-Length", std::to_string(bytes.size())}, {"Upload-Metadata", "filename aWdlYS5wbHk="}}));
  ASSERT_EQ(created.status, 201) << created.body;
  std::string location = created.header("location");
  ASSERT_TRUE(location.starts_with("/api/uploads/"));

  // A PATCH announcing everything, cut off after half the bytes.
  std::size_t half = bytes.size() / 2;
  std::string raw = "PATCH " + location + " HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
                    "\r\nTus-Resumable: 1.0.0\r\nContent-Type: application/offset+octet-stream\r\nUpload-Offset: 0\r\n"
                    "Content-Length: " +
                    std::to_string(bytes.size()) + "\r\n\r\n" + bytes.substr(0, half);
  rawExchange(server_.port(), raw, std::chrono::milliseconds(300));
  std::int64_t offset = -1;
  for (int i = 0; i < 50 && offset != static_cast<std::int64_t>(half); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    auto head = httpRequest(server_.port(), http::verb::head, location, "", tus({}));
    ASSERT_EQ(head.status, 200);
    offset = std::stoll(head.header("upload-offset"));
  }
  ASSERT_EQ(offset, static_cast<std::int64_t>(half)) << "the stored half is kept";

  // Resuming from a wrong offset is a conflict; from the stored one it completes.
  auto wrong = httpRequest(server_.port(), http::verb::patch, location, bytes.substr(0, 10),
                           tus({{"Upload-Offset", "0"}, {"Content-Type", "application/offset+octet-stream"}}));
  EXPECT_EQ(wrong.status, 409);
  auto rest =
      httpRequest(server_.port(), http::verb::patch, location, bytes.substr(half),
                  tus({{"Upload-Offset", std::to_string(half)}, {"Content-Type", "application/offset+octet-stream"}}));
  ASSERT_EQ(rest.status, 204) << rest.body;
  EXPECT_EQ(rest.header("upload-offset"), std::to_string(bytes.size()));
  auto head = httpRequest(server_.port(), http::verb::head, location, "", tus({}));
  EXPECT_EQ(head.header("upload-offset"), std::to_string(bytes.size()));

  std::string upload_id = location.substr(std::string("/api/uploads/").size());
  auto attached = httpRequest(server_.port(), http::verb::post, "/api/models/" + std::to_string(model) + "/attach",
                              json{{"upload", upload_id}, {"as", "mesh"}}.dump(),
                              {{"Authorization", "Bearer " + staff_}, {"Content-Type", "application/json"}});
  ASSERT_EQ(attached.status, 202) << attached.body;
  EXPECT_EQ(attached.json()["upload"]["sha256"], patina::catalog::sha256Hex(bytes));
  json done = waitForJob(server_.port(), staff_, attached.json()["job"]);
  ASSERT_EQ(done["state"], "done") << done.dump();
  auto m = httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model));
  auto index = httpRequest(server_.port(), http::verb::get, m.json()["index"].get<std::string>()).json();
  EXPECT_EQ(finestCutTriangles(index), 268686u);
}

TEST_F(ServerIntegrationTest, sigkillWorkerMidBakeRetriesAndPublishesExactlyOneVersion) {
  startServer(1);
  std::int64_t model = createModel("igea-kill");
  std::int64_t job = putMesh(model, readFile(kIgea), "igea.ply");
  // Wait until the worker is inside the bake, then kill it.
  json state;
  for (int i = 0; i < 600; ++i) {
    state = httpRequest(server_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", auth()).json();
    if (state["state"] == "running" && !state["stage"].get<std::string>().empty()) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_EQ(state["state"], "running") << state.dump();
  ASSERT_NE(state["stage"], "publish");
  auto workers = server_.children();
  ASSERT_EQ(workers.size(), 1u);
  ASSERT_EQ(::kill(workers[0], SIGKILL), 0);
  json done = waitForJob(server_.port(), staff_, job);
  ASSERT_EQ(done["state"], "done") << done.dump();
  EXPECT_EQ(done["attempts"], 2);
  auto versions = patina::testsupport::openCatalogFor(dir_.path()).value()->listVersions(model);
  ASSERT_EQ(versions->size(), 1u);
  // One patina-model/2 version: its index.json, chunks.pack and the thumbnail rendered at publish.
  EXPECT_EQ(countFiles(dir_.path() / "models"), 3) << "exactly one published version's three files";
  EXPECT_TRUE(fs::exists(dir_.path() / versions->front().path));
  EXPECT_EQ(countFiles(dir_.path() / "staging"), 0) << "no orphan staging files";
  auto m = httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model)).json();
  EXPECT_EQ(m["version"], 1);
}

TEST_F(ServerIntegrationTest, sigkillServerMidUploadResumesFromItsOffsetAfterRestart) {
  startServer(0);
  // 12 MiB of incompressible bytes (a "scan" over a poor link).
  std::string bytes(12u << 20, '\0');
  std::mt19937_64 rng(4);
  for (std::size_t i = 0; i + 8 <= bytes.size(); i += 8) {
    std::uint64_t v = rng();
    std::memcpy(bytes.data() + i, &v, 8);
  }
  std::map<std::string, std::string> tus = {{"Authorization", "Bearer " + staff_}, {"Tus-Resumable", "1.0.0"}};
  auto with = [&](std::map<std::string, std::string> extra) {
    extra.insert(tus.begin(), tus.end());
    return extra;
  };
  auto created = httpRequest(server_.port(), http::verb::post, "/api/uploads", "",
                             with({{"Upload-Length", std::to_string(bytes.size())}}));
  ASSERT_EQ(created.status, 201);
  std::string location = created.header("location");
  // Send 9 MiB of the body, then kill the server while the PATCH is still open.
  std::size_t sent = 9u << 20;
  std::thread sender([&] {
    std::string raw =
        "PATCH " + location + " HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + staff_ +
        "\r\nTus-Resumable: 1.0.0\r\nContent-Type: application/offset+octet-stream\r\nUpload-Offset: 0\r\n"
        "Content-Length: " +
        std::to_string(bytes.size()) + "\r\n\r\n" + bytes.substr(0, sent);
    rawExchange(server_.port(), raw, std::chrono::milliseconds(3000));
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  server_.stop(SIGKILL);
  sender.join();
  server_.start(dir_.path(), {});
  auto head = httpRequest(server_.port(), http::verb::head, location, "", tus);
  ASSERT_EQ(head.status, 200);
  std::int64_t offset = std::stoll(head.header("upload-offset"));
  EXPECT_GE(offset, 4 << 20) << "offsets are recorded at least every 4 MiB";
  EXPECT_LE(offset, static_cast<std::int64_t>(sent));
  auto rest = httpRequest(
      server_.port(), http::verb::patch, location, bytes.substr(static_cast<std::size_t>(offset)),
      with({{"Upload-Offset", std::to_string(offset)}, {"Content-Type", "application/offset+octet-stream"}}));
  ASSERT_EQ(rest.status, 204) << rest.body;
  auto done = httpRequest(server_.port(), http::verb::head, location, "", tus);
  EXPECT_EQ(done.header("upload-offset"), std::to_string(bytes.size()));
  std::string sha = patina::catalog::sha256Hex(bytes);
  EXPECT_EQ(readFile(dir_.path() / "uploads" / sha), bytes);
}

TEST_F(ServerIntegrationTest, malformedMeshFailsWithTheIngestMessageAndThePreviousVersionKeepsServing) {
  startServer(1);
  std::int64_t model = createModel("bunny");
  json first = waitForJob(server_.port(), staff_, putMesh(model, readFile(kBunny), "bunny.obj"));
  ASSERT_EQ(first["state"], "done") << first.dump();
  std::string index_url =
      httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model)).json()["index"];

  const std::string nan_ply =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n";
  std::string truncated = readFile(kIgea).substr(0, 100000);
  for (const auto& [name, bytes] :
       std::vector<std::pair<std::string, std::string>>{{"nan.ply", nan_ply}, {"truncated.ply", truncated}}) {
    std::int64_t job = putMesh(model, bytes, name);
    json failed = waitForJob(server_.port(), staff_, job);
    ASSERT_EQ(failed["state"], "failed") << failed.dump();
    // The message is ingest's own, for the file as the user named it (no server path: the worker
    // strips its staging folder from what the job reports).
    auto expected = patina::bake::ingestMeshBytes(bytes, name);
    ASSERT_FALSE(expected.isOk());
    EXPECT_EQ(failed["error"], "ingest: " + expected.status().message()) << name;
    EXPECT_EQ(failed["attempts"], 1) << "bad input is not retried";
    auto m = httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model)).json();
    EXPECT_EQ(m["version"], 1);
    EXPECT_EQ(m["index"], index_url);
    EXPECT_EQ(httpRequest(server_.port(), http::verb::get, index_url).status, 200);
  }
  EXPECT_EQ(countFiles(dir_.path() / "models"), 3) << "the first version's index.json, chunks.pack and thumbnail only";
}

TEST_F(ServerIntegrationTest, cancellingARunningBakeStopsItWithoutPublishing) {
  startServer(1);
  std::int64_t model = createModel("igea-cancel");
  std::int64_t job = putMesh(model, readFile(kIgea), "igea.ply");
  json state;
  for (int i = 0; i < 600; ++i) {
    state = httpRequest(server_.port(), http::verb::get, "/api/jobs/" + std::to_string(job), "", auth()).json();
    if (state["state"] == "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(state["state"], "running") << state.dump();
  auto cancelled = httpRequest(server_.port(), http::verb::delete_, "/api/jobs/" + std::to_string(job), "", auth());
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(cancelled.json()["state"], "cancelled");
  auto again = httpRequest(server_.port(), http::verb::delete_, "/api/jobs/" + std::to_string(job), "", auth());
  EXPECT_EQ(again.status, 409);
  EXPECT_EQ(again.json()["error"]["message"], "job " + std::to_string(job) + " is already cancelled");
  // The worker notices at its next heartbeat, stops, and leaves nothing behind.
  for (int i = 0; i < 100 && countFiles(dir_.path() / "staging") > 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(countFiles(dir_.path() / "staging"), 0);
  EXPECT_EQ(countFiles(dir_.path() / "models"), 0);
  auto m = httpRequest(server_.port(), http::verb::get, "/api/models/" + std::to_string(model)).json();
  EXPECT_TRUE(m["version"].is_null());
  EXPECT_EQ(waitForJob(server_.port(), staff_, job)["state"], "cancelled");
}
