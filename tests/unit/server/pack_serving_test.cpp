// patina-model/2 versions served by a real patina-server (issue 13 item 3): chunks and the pack
// from the pack file with sendfile, Range edge cases, byte-identity with the patina-model/1 chunks
// of the same model, the same strong ETags and immutable caching.
#include <fstream>

#include "server_fixture.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

// The fixture's model as a patina-model/2 folder: the same index with "format", "pack" and
// offsets, and both chunks back to back in chunks.pack (node 0 at 0, node 1 after it).
void writePackFolder(const fs::path& dir, const std::vector<std::string>& chunks) {
  patina::protocol::ModelIndex index;
  index.format = patina::protocol::kModelPackFormat;
  index.pack = patina::protocol::kModelPackChunksFile;
  index.attributes.push_back({"position", 0, "float32", 3, json::object()});
  index.roots = {0};
  std::uint64_t offset = 0;
  for (std::uint32_t id = 0; id < chunks.size(); ++id) {
    const bool last = id + 1 == chunks.size();
    patina::protocol::IndexNode node{
        id,
        static_cast<int>(chunks.size() - 1 - id),
        last ? 0.0 : 0.5,
        {0, 0, 0, 1},
        10,
        8,
        chunks[id].size(),
        "nodes/" + std::to_string(id),
        last ? std::vector<std::uint32_t>{} : std::vector<std::uint32_t>{id + 1},
        {{last ? std::nullopt : std::optional<std::uint32_t>(id + 1), 10, 0, chunks[id].size()}},
        offset};
    index.nodes.push_back(node);
    offset += chunks[id].size();
  }
  index.triangles = 10;
  fs::create_directories(dir);
  json doc = index.toJson();
  doc["scene"] = json::parse(R"({"version":1,"kind":"object","units":"mm","effects":{}})");
  std::ofstream(dir / "index.json", std::ios::binary) << doc.dump();
  std::ofstream pack(dir / "chunks.pack", std::ios::binary);
  for (const std::string& c : chunks) pack << c;
}

}  // namespace

class PackServingTest : public ServerFixture {
 protected:
  void SetUp() override {
    ServerFixture::SetUp();
    if (HasFatalFailure()) return;
    auto cat = patina::catalog::Catalog::open(dir_.path() / "patina.sqlite").value();
    // Version 2 of the fixture model: the same chunks, as patina-model/2.
    publish(*cat, model_, "same", {chunkBytes(0), chunkBytes(1)});
    // A model whose one chunk (9 MiB) is larger than a socket buffer, so sendfile must wait.
    auto big = cat->createModel("big", R"({"version":1,"kind":"object","units":"mm","effects":{}})", true);
    ASSERT_TRUE(big.isOk());
    big_ = big->id;
    std::string bytes(9u << 20, '\0');
    for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 131 + i / 4093) & 0xff);
    big_chunk_ = bytes;
    publish(*cat, big_, "big", {bytes});
    startServer();
  }

  void publish(patina::catalog::Catalog& cat, std::int64_t model, const std::string& name,
               const std::vector<std::string>& chunks) {
    auto job = cat.enqueueJob(model, "{}");
    ASSERT_TRUE(job.isOk());
    ASSERT_TRUE(cat.claimJob("fixture", 60000)->has_value());
    const fs::path staged = dir_.path() / "staging" / name;
    writePackFolder(staged, chunks);
    auto version = patina::catalog::publishStagedVersion(cat, job->id, "fixture", dir_.path(), staged, "[]");
    ASSERT_TRUE(version.isOk()) << version.status().toString();
    EXPECT_EQ(version->path, "models/" + std::to_string(model) + "/" + std::to_string(version->number));
  }

  std::string v1(const std::string& rest) const { return modelPath() + "/versions/1/" + rest; }
  std::string v2(const std::string& rest) const { return modelPath() + "/versions/2/" + rest; }

  std::int64_t big_ = 0;
  std::string big_chunk_;
};

TEST_F(PackServingTest, packVersionIsPublishedAsAFolderAStaticServerCanServe) {
  const fs::path folder = dir_.path() / "models" / std::to_string(model_) / "2";
  EXPECT_TRUE(fs::is_regular_file(folder / "index.json"));
  EXPECT_EQ(readFile(folder / "chunks.pack"), chunkBytes(0) + chunkBytes(1));
  auto index = get(v2("index.json"));
  ASSERT_EQ(index.status, 200) << index.body;
  EXPECT_EQ(index.body, readFile(folder / "index.json"));
  EXPECT_EQ(index.json()["format"], "patina-model/2");
  EXPECT_EQ(index.json()["pack"], "chunks.pack");
  EXPECT_EQ(index.json()["nodes"][1]["offset"], chunkBytes(0).size());
  EXPECT_EQ(get(modelPath()).json()["index"], v2("index.json"));
}

TEST_F(PackServingTest, packChunksAreByteIdenticalToPatinaModel1ChunksWithTheSameEtags) {
  for (int node : {0, 1}) {
    auto one = get(v1("nodes/" + std::to_string(node)));
    auto two = get(v2("nodes/" + std::to_string(node)));
    ASSERT_EQ(one.status, 200);
    ASSERT_EQ(two.status, 200) << two.body;
    EXPECT_TRUE(two.body == chunkBytes(node)) << "node " << node;
    EXPECT_TRUE(two.body == one.body) << "node " << node;
    EXPECT_EQ(two.header("etag"), one.header("etag"));
    EXPECT_EQ(two.header("etag"), "\"" + patina::catalog::sha256Hex(chunkBytes(node)) + "\"");
    EXPECT_EQ(two.header("cache-control"), "public, max-age=31536000, immutable");
    EXPECT_EQ(two.header("content-type"), "application/octet-stream");
    EXPECT_EQ(two.header("accept-ranges"), "bytes");
    EXPECT_EQ(get(v2("nodes/" + std::to_string(node)), {{"If-None-Match", two.header("etag")}}).status, 304);
  }
  EXPECT_EQ(get(v2("nodes/2")).status, 404);
}

TEST_F(PackServingTest, chunkRangesOfAPackVersionStayInsideTheChunk) {
  const std::string url = v2("nodes/1");
  const std::string bytes = chunkBytes(1);
  const std::string size = std::to_string(bytes.size());
  auto first = get(url, {{"Range", "bytes=0-0"}});
  EXPECT_EQ(first.status, 206);
  EXPECT_EQ(first.body, bytes.substr(0, 1));
  EXPECT_EQ(first.header("content-range"), "bytes 0-0/" + size);
  auto middle = get(url, {{"Range", "bytes=100-199"}});
  EXPECT_EQ(middle.body, bytes.substr(100, 100));
  EXPECT_EQ(middle.header("content-length"), "100");
  auto tail = get(url, {{"Range", "bytes=-10"}});
  EXPECT_EQ(tail.body, bytes.substr(bytes.size() - 10));
  EXPECT_EQ(tail.header("content-range"),
            "bytes " + std::to_string(bytes.size() - 10) + "-" + std::to_string(bytes.size() - 1) + "/" + size);
  // A last byte past the end is cut to the chunk, never reaching into the next node or the pack's end.
  auto past = get(url, {{"Range", "bytes=3990-999999"}});
  EXPECT_EQ(past.status, 206);
  EXPECT_EQ(past.body, bytes.substr(3990));
  auto open = get(url, {{"Range", "bytes=" + std::to_string(bytes.size() - 1) + "-"}});
  EXPECT_EQ(open.body, bytes.substr(bytes.size() - 1));
  auto unsatisfiable = get(url, {{"Range", "bytes=" + size + "-"}});
  EXPECT_EQ(unsatisfiable.status, 416);
  EXPECT_EQ(unsatisfiable.header("content-range"), "bytes */" + size);
  EXPECT_EQ(unsatisfiable.json()["error"]["message"], "range not satisfiable");
}

TEST_F(PackServingTest, packFileAnswersRangesLikeAStaticServer) {
  const std::string url = v2("chunks.pack");
  const std::string pack = chunkBytes(0) + chunkBytes(1);
  const std::string size = std::to_string(pack.size());
  auto whole = get(url);
  ASSERT_EQ(whole.status, 200) << whole.body;
  EXPECT_TRUE(whole.body == pack);
  EXPECT_EQ(whole.header("etag"), "\"" + patina::catalog::sha256Hex(pack) + "\"");
  EXPECT_EQ(whole.header("cache-control"), "public, max-age=31536000, immutable");
  EXPECT_EQ(whole.header("accept-ranges"), "bytes");
  // Node 1 read the way a client reads it from nginx: offset..offset+bytes-1.
  const std::string node1 = "bytes=" + std::to_string(chunkBytes(0).size()) + "-" + std::to_string(pack.size() - 1);
  auto chunk = get(url, {{"Range", node1}});
  EXPECT_EQ(chunk.status, 206);
  EXPECT_TRUE(chunk.body == chunkBytes(1));
  EXPECT_EQ(chunk.header("content-range"), node1.substr(6).insert(0, "bytes ") + "/" + size);
  // A range across the node boundary is just bytes of the file.
  auto across = get(url, {{"Range", "bytes=2990-3009"}});
  EXPECT_EQ(across.body, pack.substr(2990, 20));
  EXPECT_EQ(get(url, {{"Range", "bytes=-1"}}).body, pack.substr(pack.size() - 1));
  auto unsatisfiable = get(url, {{"Range", "bytes=" + size + "-" + size}});
  EXPECT_EQ(unsatisfiable.status, 416);
  EXPECT_EQ(unsatisfiable.header("content-range"), "bytes */" + size);
  EXPECT_EQ(get(url, {{"Range", "bytes=-0"}}).status, 416);
  // Several ranges, a reversed or a malformed one: the whole pack (RFC 9110 lets a server ignore Range).
  for (const char* range : {"bytes=0-1,5-6", "bytes=9-2", "bytes=x-y", "items=0-1"}) {
    auto full = get(url, {{"Range", range}});
    EXPECT_EQ(full.status, 200) << range;
    EXPECT_TRUE(full.body == pack) << range;
    EXPECT_EQ(full.header("content-range"), "") << range;
  }
  // If-Range with another ETag: the whole pack; with the pack's: the range.
  EXPECT_EQ(get(url, {{"Range", "bytes=0-9"}, {"If-Range", "\"other\""}}).status, 200);
  EXPECT_EQ(get(url, {{"Range", "bytes=0-9"}, {"If-Range", whole.header("etag")}}).status, 206);
  EXPECT_EQ(get(url, {{"If-None-Match", whole.header("etag")}}).status, 304);
  // HEAD: the length, no body.
  auto head = httpRequest(server_.port(), http::verb::head, url, "", {{"Range", "bytes=10-19"}});
  EXPECT_EQ(head.status, 206);
  EXPECT_EQ(head.header("content-length"), "10");
  EXPECT_EQ(head.body, "");
  // A patina-model/1 version has no pack.
  auto none = get(v1("chunks.pack"));
  EXPECT_EQ(none.status, 404);
  EXPECT_EQ(none.json()["error"]["message"], "version 1 is patina-model/1, which has no chunk pack");
}

TEST_F(PackServingTest, packLargerThanTheSocketBufferArrivesWholeAndInRanges) {
  const std::string base = "/api/models/" + std::to_string(big_) + "/versions/1/";
  auto whole = get(base + "chunks.pack");
  ASSERT_EQ(whole.status, 200);
  EXPECT_EQ(whole.body.size(), big_chunk_.size());
  EXPECT_TRUE(whole.body == big_chunk_);
  auto chunk = get(base + "nodes/0");
  EXPECT_TRUE(chunk.body == big_chunk_);
  auto part = get(base + "chunks.pack", {{"Range", "bytes=1000000-8999999"}});
  EXPECT_EQ(part.status, 206);
  EXPECT_TRUE(part.body == big_chunk_.substr(1000000, 8000000));
}

TEST_F(PackServingTest, keepAliveConnectionAnswersTheRequestAfterAFileBody) {
  const std::string target = v2("nodes/0");
  const std::string request = "GET " + target + " HTTP/1.1\r\nHost: x\r\nRange: bytes=0-4\r\n\r\n" + "GET " + target +
                              " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n";
  const std::string answer = rawExchange(server_.port(), request);
  const std::size_t second = answer.find("HTTP/1.1 200");
  ASSERT_NE(answer.find("HTTP/1.1 206"), std::string::npos) << answer.substr(0, 300);
  ASSERT_NE(second, std::string::npos) << answer.substr(0, 300);
  EXPECT_EQ(answer.substr(answer.find("\r\n\r\n") + 4, 5), chunkBytes(0).substr(0, 5));
  const std::size_t body = answer.find("\r\n\r\n", second) + 4;
  EXPECT_TRUE(answer.substr(body) == chunkBytes(0));
}
