// WebSocket chunk requests under back-pressure (issue 4, item 4: "request chunks by URL with a
// priority, cancel requests no longer needed; bounded per-connection send queue"), against a
// real patina-server on 127.0.0.1 serving a real patina-model/1 file published through the
// catalog. The client sets a small receive buffer and reads nothing while it sends, so the
// server's send path is saturated and its queue, not the socket, decides what goes next.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <set>

#include "patina/catalog/catalog.h"
#include "patina/protocol/model_file_format.h"
#include "patina/protocol/model_index.h"
#include "server_harness.h"

using namespace patina::testing;
using nlohmann::json;

namespace {

constexpr int kNodes = 64;
constexpr std::size_t kChunkBytes = 256 * 1024;  // 64 x 256 KB: far more than the socket buffers
constexpr int kClientReceiveBuffer = 64 * 1024;

// The bytes of node `node`: distinct per node, so a mixed-up reply is caught.
std::string chunkBytes(int node) {
  std::string s(kChunkBytes, '\0');
  for (std::size_t i = 0; i < s.size(); ++i)
    s[i] = static_cast<char>((i * 131 + static_cast<std::size_t>(node) * 7919) >> 3);
  s[0] = static_cast<char>(node);
  return s;
}

class WsPriorityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto opened = patina::testsupport::openCatalogFor(dir_.path());
    ASSERT_TRUE(opened.isOk()) << opened.status().toString();
    auto& cat = *opened.value();
    auto model = cat.createModel("priorities", R"({"version":1,"kind":"object","units":"mm","effects":{}})", true);
    ASSERT_TRUE(model.isOk());
    model_ = model->id;
    auto job = cat.enqueueJob(model_, "{}");
    ASSERT_TRUE(cat.claimJob("test", 60000)->has_value());
    fs::create_directories(dir_.path() / "staging");
    fs::path staged = dir_.path() / "staging" / "priorities.sqlite";
    writeModelFile(staged);
    auto version = patina::catalog::publishStagedVersion(cat, job->id, "test", dir_.path(), staged, "[]");
    ASSERT_TRUE(version.isOk()) << version.status().toString();
    server_.start(dir_.path());
  }

  // A patina-model/1 file (docs/architecture.md) with kNodes flat nodes of kChunkBytes each.
  static void writeModelFile(const fs::path& file) {
    patina::protocol::ModelIndex model_index;  // protocol/model_index.h
    model_index.attributes.push_back({"position", 0, "float32", 3, json::object()});
    model_index.roots = {0};
    model_index.triangles = kNodes;
    for (int n = 0; n < kNodes; ++n) {
      model_index.nodes.push_back({static_cast<std::uint32_t>(n),
                                   0,
                                   0.0,
                                   {0, 0, 0, 1},
                                   1,
                                   3,
                                   kChunkBytes,
                                   "nodes/" + std::to_string(n),
                                   {},
                                   {{std::nullopt, 1, 0, kChunkBytes}},
                                   std::nullopt});
    }
    const json index = model_index.toJson();
    sqlite3* db = nullptr;
    sqlite3_open(file.c_str(), &db);
    sqlite3_exec(db, patina::protocol::kModelFileSchemaSql, nullptr, nullptr, nullptr);
    sqlite3_stmt* s = nullptr;
    sqlite3_prepare_v2(db, "INSERT INTO meta VALUES (?, ?)", -1, &s, nullptr);
    for (auto [k, v] : std::vector<std::pair<std::string, std::string>>{
             {patina::protocol::kModelMetaFormat, patina::protocol::kModelFileFormat},
             {patina::protocol::kModelMetaIndex, index.dump()},
             {patina::protocol::kModelMetaScene, "{}"}}) {
      sqlite3_bind_text(s, 1, k.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 2, v.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_step(s);
      sqlite3_reset(s);
    }
    sqlite3_finalize(s);
    sqlite3_prepare_v2(db, "INSERT INTO nodes VALUES (?, ?, ?)", -1, &s, nullptr);
    for (int n = 0; n < kNodes; ++n) {
      std::string bytes = chunkBytes(n);
      std::string sha = patina::catalog::sha256Hex(bytes);
      sqlite3_bind_int(s, 1, n);
      sqlite3_bind_blob(s, 2, bytes.data(), static_cast<int>(bytes.size()), SQLITE_TRANSIENT);
      sqlite3_bind_text(s, 3, sha.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_step(s);
      sqlite3_reset(s);
    }
    sqlite3_finalize(s);
    sqlite3_close(db);
  }

  std::string nodeUrl(int node) const {
    return "/api/models/" + std::to_string(model_) + "/versions/1/nodes/" + std::to_string(node);
  }
  static json request(int id, std::string url, double priority) {
    return {{"type", "request"}, {"id", id}, {"url", std::move(url)}, {"priority", priority}};
  }
  // Every node once, read back: afterwards all chunks sit in the server's version cache, so
  // RSS measured later shows queues, not the cache filling up.
  void warmCache() {
    WsClient ws(server_.port());
    for (int n = 0; n < kNodes; ++n) ws.send(request(n + 1, nodeUrl(n), 0));
    for (int n = 0; n < kNodes; ++n) ASSERT_TRUE(ws.read().binary);
    ws.close();
  }

  TempDir dir_{"ws-priority"};
  ServerProcess server_;
  std::int64_t model_ = 0;
};

struct Sent {
  int id;
  int node;
  double priority;
};

}  // namespace

TEST_F(WsPriorityTest, higherPrioritiesAreSentFirstAndCancelledRequestsNeverWhileTheQueueIsSaturated) {
  WsClient ws(server_.port(), "", kClientReceiveBuffer);
  // 1. Blockers: 48 x 256 KB at priority 0, more than the socket buffers hold (about 4 MB on
  //    loopback with the client's small window), so most of them wait in the server's queue.
  std::vector<Sent> blockers;
  for (int id = 1; id <= 48; ++id) blockers.push_back({id, id - 1, 0});
  for (const Sent& r : blockers) ws.send(request(r.id, nodeUrl(r.node), r.priority));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // 2. While they wait: 80 requests with mixed priorities (ties, fractions, zero, negative),
  //    then cancels of some of them, of two waiting blockers and of an id never sent.
  std::vector<Sent> mixed;
  mixed.reserve(80);
  const double priorities[] = {5, 1, 9, 2.5, 0, -3, 7, 5, 1, 9, -1, 3};
  for (int i = 0; i < 80; ++i) mixed.push_back({101 + i, (i * 5) % kNodes, priorities[(i * 7) % 12]});
  for (const Sent& r : mixed) ws.send(request(r.id, nodeUrl(r.node), r.priority));
  std::set<int> cancelled = {47, 48};
  for (const Sent& r : mixed) {
    if (r.id % 7 == 0) cancelled.insert(r.id);
  }
  for (int id : cancelled) ws.send({{"type", "cancel"}, {"id", id}});
  ws.send({{"type", "cancel"}, {"id", 9999}});
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  // 3. Read everything that is not cancelled.
  std::map<int, int> node_of;
  for (const Sent& r : blockers) node_of[r.id] = r.node;
  for (const Sent& r : mixed) node_of[r.id] = r.node;
  std::size_t expected_count = blockers.size() + mixed.size() - cancelled.size();
  std::vector<int> order;
  for (std::size_t i = 0; i < expected_count; ++i) {
    auto m = ws.read();
    ASSERT_TRUE(m.binary) << "unexpected text message " << m.header.dump();
    ASSERT_EQ(m.header["type"], "chunk");
    int id = m.header["id"].get<int>();
    ASSERT_TRUE(node_of.count(id)) << "reply for unknown id " << id;
    EXPECT_EQ(m.payload, chunkBytes(node_of[id])) << "id " << id;
    EXPECT_EQ(m.header["bytes"], kChunkBytes);
    order.push_back(id);
  }

  // The blockers that went out before the mixed requests arrived lead, in FIFO order (all
  // priority 0). From then on the queue decides: priority descending, FIFO among equals, so the
  // waiting blockers (priority 0, older) go after every positive mixed request and before the
  // mixed requests of priority 0, which come before the negative ones.
  std::size_t lead = 0;
  while (lead < order.size() && order[lead] == static_cast<int>(lead) + 1 && order[lead] <= 48) ++lead;
  ASSERT_GE(lead, 1u);
  EXPECT_LE(lead, 30u) << "the socket took most blockers: the queue was never saturated";
  struct Key {
    double priority;
    int sequence;
    int id;
  };
  std::vector<Key> waiting;
  int sequence = 0;
  for (const Sent& r : blockers) {
    if (r.id > static_cast<int>(lead) && !cancelled.count(r.id)) waiting.push_back({r.priority, sequence, r.id});
    ++sequence;
  }
  for (const Sent& r : mixed) {
    if (!cancelled.count(r.id)) waiting.push_back({r.priority, sequence, r.id});
    ++sequence;
  }
  std::stable_sort(waiting.begin(), waiting.end(), [](const Key& a, const Key& b) {
    return a.priority != b.priority ? a.priority > b.priority : a.sequence < b.sequence;
  });
  std::vector<int> expected_rest;
  expected_rest.reserve(waiting.size());
  for (const Key& k : waiting) expected_rest.push_back(k.id);
  std::vector<int> rest(order.begin() + static_cast<std::ptrdiff_t>(lead), order.end());
  EXPECT_EQ(rest, expected_rest);
  for (int id : order) EXPECT_FALSE(cancelled.count(id)) << "cancelled request " << id << " was sent";

  // Nothing else is on the way: a fresh request is the very next reply.
  ws.send(request(500, nodeUrl(3), 0));
  auto last = ws.read();
  EXPECT_EQ(last.header["id"], 500);
  ws.close();
}

TEST_F(WsPriorityTest, sendQueueStaysBoundedWhileTheClientDoesNotRead) {
  warmCache();
  long baseline = server_.rssKb();
  WsClient ws(server_.port(), "", kClientReceiveBuffer);
  // 4,000 waiting requests of 256 KB each: 1 GB if the server queued the bytes to send.
  for (int id = 1; id <= 4000; ++id) ws.send(request(id, nodeUrl(id % kNodes), id % 13));
  // 400 more: past the 4,096 a connection may have waiting, each is answered with a 429.
  for (int id = 4001; id <= 4400; ++id) ws.send(request(id, nodeUrl(0), 1));
  long peak = 0;
  for (int i = 0; i < 10; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    peak = std::max(peak, server_.rssKb());
  }
  std::cout << "server RSS: " << baseline << " kB with every chunk cached, " << peak
            << " kB with 4,400 requests (1.1 GB of chunks) waiting on a client that reads nothing\n";
  EXPECT_LT(peak - baseline, 32 * 1024) << "baseline " << baseline << " kB, peak " << peak << " kB";

  // Reading now: what the socket buffers held, then the refusals (errors overtake waiting
  // chunks), then chunks again. The refused are exactly the newest requests: the 4,096 oldest
  // still waiting were kept (S of them had already left the queue, so 4,400 - 4,096 - S).
  int chunks_before = 0;
  std::vector<int> refused;
  for (;;) {
    auto m = ws.read();
    if (m.binary) {
      if (!refused.empty()) break;
      ++chunks_before;
      continue;
    }
    ASSERT_EQ(m.header["type"], "error") << m.header.dump();
    EXPECT_EQ(m.header["status"], 429);
    EXPECT_EQ(m.header["message"], "too many pending requests");
    refused.push_back(m.header["id"].get<int>());
  }
  EXPECT_LE(chunks_before, 40) << "only what the socket buffers held comes before the refusals";
  ASSERT_GE(refused.size(), 264u);
  EXPECT_EQ(static_cast<int>(refused.size()), 304 - chunks_before)
      << "every request that had left the queue was one of the chunks read before the refusals";
  for (std::size_t i = 0; i < refused.size(); ++i) {
    EXPECT_EQ(refused[i], 4401 - static_cast<int>(refused.size()) + static_cast<int>(i));
  }
  ws.close();
}

TEST_F(WsPriorityTest, aClientThatFloodsWithoutReadingIsDisconnectedNotBuffered) {
  warmCache();
  long baseline = server_.rssKb();
  WsClient ws(server_.port(), "", kClientReceiveBuffer);
  // 4,096 requests fill the queue; each of the next 5,000 gets a 429 reply that must wait too,
  // until 4,096 replies wait: then the server drops the connection rather than buffer more.
  try {
    for (int id = 1; id <= 9096; ++id) ws.send(request(id, nodeUrl(id % kNodes), 0));
  } catch (const std::exception&) {
    // the server may drop the connection before the last requests are written
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  long peak = server_.rssKb();
  EXPECT_LT(peak - baseline, 32 * 1024) << "baseline " << baseline << " kB, peak " << peak << " kB";
  int messages = 0;
  while (messages < 200 && ws.tryRead(std::chrono::milliseconds(3000))) ++messages;  // buffered, then the end
  EXPECT_LT(messages, 100) << "the server should have closed the connection";
  // The server itself is fine and serves the next client.
  WsClient next(server_.port());
  next.send(request(1, nodeUrl(5), 0));
  auto m = next.read();
  EXPECT_EQ(m.payload, chunkBytes(5));
  next.close();
}
