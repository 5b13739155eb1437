// A patina-server process over a data directory holding one published model, written here as a
// real patina-model/1 file (docs/architecture.md) and published through the catalog's own
// publishVersion (the worker's path), so these tests need no bake.
#pragma once

#include <gtest/gtest.h>
#include <sqlite3.h>

#include "patina/catalog/catalog.h"
#include "patina/protocol/model_file_format.h"
#include "patina/protocol/model_index.h"
#include "server_harness.h"

namespace patina::testing {

class ServerFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    auto opened = catalog::Catalog::open(dir_.path() / "patina.sqlite");
    ASSERT_TRUE(opened.isOk()) << opened.status().toString();
    auto& cat = *opened.value();
    staff_ = cat.createToken(catalog::Role::kStaff, "staff")->first;
    viewer_ = cat.createToken(catalog::Role::kViewer, "viewer")->first;
    admin_ = cat.createToken(catalog::Role::kAdmin, "admin")->first;
    auto model = cat.createModel("fixture", R"({"version":1,"kind":"object","units":"mm","effects":{}})", true);
    ASSERT_TRUE(model.isOk());
    model_ = model->id;
    auto job = cat.enqueueJob(model_, "{}");
    ASSERT_TRUE(cat.claimJob("fixture", 60000)->has_value());
    fs::create_directories(dir_.path() / "staging");
    fs::path staged = dir_.path() / "staging" / "fixture.sqlite";
    writeModelFile(staged);
    auto version = patina::catalog::publishStagedVersion(cat, job->id, "fixture", dir_.path(), staged, "[]");
    ASSERT_TRUE(version.isOk()) << version.status().toString();
    auto hidden = cat.createModel("hidden", R"({"version":1,"kind":"object","units":"mm","effects":{}})", false);
    hidden_ = hidden->id;
    fs::create_directories(dir_.path() / "web" / "assets");
    std::ofstream(dir_.path() / "web" / "index.html") << "<!doctype html><title>patina</title>";
    std::ofstream(dir_.path() / "web" / "assets" / "app-1.js") << "export const x = 1;";
    std::ofstream(dir_.path() / "web" / "draco.wasm") << std::string("\0asm", 4);
    std::ofstream(dir_.path() / "secret.txt") << "outside the web root";
  }

  void startServer(const std::vector<std::string>& extra = {}) { server_.start(dir_.path(), extra); }

  // Chunk bytes of the fixture: node 0 (root), node 1; another `salt` gives other bytes of the
  // same sizes (a later version of the same model).
  static std::string chunkBytes(int node, int salt = 0) {
    std::string s;
    for (int i = 0; i < 3000 + node * 1000; ++i) s += static_cast<char>((i * 31 + node + salt * 7) & 0xff);
    return s;
  }

  void writeModelFile(const fs::path& file, int salt = 0) {
    // A root (node 0) refined by node 1, which points to the sink (protocol/model_index.h).
    protocol::ModelIndex model_index;
    model_index.attributes.push_back({"position", 0, "float32", 3, nlohmann::json::object()});
    model_index.roots = {0};
    model_index.triangles = 40 + salt;
    model_index.nodes.push_back({0,
                                 1,
                                 0.5,
                                 {0, 0, 0, 1},
                                 10,
                                 8,
                                 chunkBytes(0).size(),
                                 "nodes/0",
                                 {1},
                                 {{1, 10, 0, chunkBytes(0).size()}},
                                 std::nullopt});
    model_index.nodes.push_back({1,
                                 0,
                                 0.0,
                                 {0, 0, 0, 1},
                                 40,
                                 30,
                                 chunkBytes(1).size(),
                                 "nodes/1",
                                 {},
                                 {{std::nullopt, 40, 0, chunkBytes(1).size()}},
                                 std::nullopt});
    nlohmann::json index = model_index.toJson();
    // Pad the index so it is worth compressing.
    index["padding"] = std::string(4000, ' ');
    sqlite3* db = nullptr;
    sqlite3_open(file.c_str(), &db);
    sqlite3_exec(db, protocol::kModelFileSchemaSql, nullptr, nullptr, nullptr);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO meta VALUES (?, ?)", -1, &s, nullptr);
    for (auto [k, v] :
         std::vector<std::pair<std::string, std::string>>{{protocol::kModelMetaFormat, protocol::kModelFileFormat},
                                                          {protocol::kModelMetaIndex, index.dump()},
                                                          {protocol::kModelMetaScene, "{}"}}) {
      sqlite3_bind_text(s, 1, k.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 2, v.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_step(s);
      sqlite3_reset(s);
    }
    sqlite3_finalize(s);
    sqlite3_prepare_v2(db, "INSERT INTO nodes VALUES (?, ?, ?)", -1, &s, nullptr);
    for (int node : {0, 1}) {
      std::string bytes = chunkBytes(node, salt);
      sqlite3_bind_int(s, 1, node);
      sqlite3_bind_blob(s, 2, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
      std::string sha = catalog::sha256Hex(bytes);
      sqlite3_bind_text(s, 3, sha.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_step(s);
      sqlite3_reset(s);
    }
    sqlite3_finalize(s);
    sqlite3_close(db);
  }

  std::map<std::string, std::string> as(const std::string& token, std::map<std::string, std::string> h = {}) const {
    h["Authorization"] = "Bearer " + token;
    return h;
  }
  std::map<std::string, std::string> staffJson() const { return as(staff_, {{"Content-Type", "application/json"}}); }
  std::string modelPath() const { return "/api/models/" + std::to_string(model_); }
  HttpResult get(const std::string& target, const std::map<std::string, std::string>& h = {}) {
    return httpRequest(server_.port(), http::verb::get, target, "", h);
  }

  TempDir dir_{"server-http"};
  ServerProcess server_;
  std::string staff_, viewer_, admin_;
  std::int64_t model_ = 0;
  std::int64_t hidden_ = 0;
};

}  // namespace patina::testing
