// LocalBlobStore on a real temporary directory (blobstore/include/patina/blobstore/blob_store.h).
#include "patina/blobstore/blob_store.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fstream>

namespace patina::blobstore {
namespace {

namespace fs = std::filesystem;

class BlobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("patina_blobs_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  // Every file under the root, temporaries included.
  std::vector<std::string> files() const {
    std::vector<std::string> out;
    for (const auto& e : fs::recursive_directory_iterator(root_))
      if (e.is_regular_file()) out.push_back(e.path().lexically_relative(root_).generic_string());
    std::sort(out.begin(), out.end());
    return out;
  }

  std::string read(BlobStore& store, const std::string& key) {
    auto reader = store.open(key);
    EXPECT_TRUE(reader.isOk()) << reader.status().message();
    if (!reader.isOk()) return {};
    return (*reader)->read(0, (*reader)->size()).value();
  }

  fs::path root_;
};

TEST_F(BlobStoreTest, putOpenStatListAndRemove) {
  LocalBlobStore store(root_);
  ASSERT_TRUE(store.putBytes("models/3/j7-aa/index.json", "{}").isOk());
  ASSERT_TRUE(store.putBytes("models/3/j7-aa/chunks.pack", "0123456789").isOk());
  ASSERT_TRUE(store.putBytes("uploads/abc", "mesh").isOk());
  EXPECT_EQ(read(store, "models/3/j7-aa/chunks.pack"), "0123456789");
  auto reader = store.open("models/3/j7-aa/chunks.pack").value();
  EXPECT_EQ(reader->size(), 10u);
  EXPECT_EQ(reader->read(3, 4).value(), "3456");
  EXPECT_GE(reader->localDescriptor(), 0);
  EXPECT_EQ(reader->read(8, 3).status().message(), "models/3/j7-aa/chunks.pack: bytes 8+3 pass the end (10 bytes)");
  EXPECT_EQ(store.stat("uploads/abc")->size, 4u);
  EXPECT_GT(store.stat("uploads/abc")->modified_ms, 0);

  std::vector<std::string> keys;
  const std::vector<BlobInfo> listed = store.list("models/").value();
  keys.reserve(listed.size());
  for (const BlobInfo& b : listed) keys.push_back(b.key);
  EXPECT_EQ(keys, (std::vector<std::string>{"models/3/j7-aa/chunks.pack", "models/3/j7-aa/index.json"}));
  EXPECT_EQ(store.list("models/3/j7-a").value().size(), 2u);  // a key prefix, not only a folder
  EXPECT_EQ(store.list("").value().size(), 3u);
  EXPECT_TRUE(store.list("nothing/here").value().empty());

  ASSERT_TRUE(store.remove("models/3/j7-aa/chunks.pack").isOk());
  ASSERT_TRUE(store.remove("models/3/j7-aa/index.json").isOk());
  EXPECT_TRUE(store.remove("models/3/j7-aa/index.json").isOk()) << "removing a missing blob is fine";
  EXPECT_EQ(store.open("models/3/j7-aa/index.json").status().code(), protocol::StatusCode::kNotFound);
  EXPECT_EQ(store.open("models/3/j7-aa/index.json").status().message(), "models/3/j7-aa/index.json: no such blob");
  EXPECT_FALSE(fs::exists(root_ / "models")) << "empty folders go with their last blob";
  EXPECT_EQ(files(), std::vector<std::string>{"uploads/abc"});
}

TEST_F(BlobStoreTest, aKeyIsVisibleOnlyOnceCommittedAndAnAbortLeavesNothing) {
  LocalBlobStore store(root_);
  ASSERT_TRUE(store.putBytes("k/blob", "old").isOk());
  auto old_reader = store.open("k/blob").value();
  auto writer = store.create("k/blob").value();
  ASSERT_TRUE(writer->write("new bytes", 9).isOk());
  EXPECT_EQ(read(store, "k/blob"), "old") << "not visible before commit";
  EXPECT_EQ(store.list("k/").value().size(), 1u) << "the temporary is not listed";
  ASSERT_TRUE(writer->commit().isOk());
  EXPECT_EQ(read(store, "k/blob"), "new bytes");
  EXPECT_EQ(old_reader->read(0, 3).value(), "old") << "an open reader keeps the bytes it opened";

  auto dropped = store.create("k/other").value();
  ASSERT_TRUE(dropped->write("partial", 7).isOk());
  dropped.reset();
  auto aborted = store.create("k/third").value();
  ASSERT_TRUE(aborted->write("partial", 7).isOk());
  aborted->abort();
  EXPECT_EQ(files(), std::vector<std::string>{"k/blob"});
}

TEST_F(BlobStoreTest, commitIfAbsentLetsExactlyOneWriterHaveAKey) {
  LocalBlobStore store(root_);
  auto first = store.create("models/1/2/chunks.pack").value();
  auto second = store.create("models/1/2/chunks.pack").value();
  ASSERT_TRUE(first->write("first", 5).isOk());
  ASSERT_TRUE(second->write("second", 6).isOk());
  ASSERT_TRUE(first->commitIfAbsent().isOk());
  auto lost = second->commitIfAbsent();
  EXPECT_EQ(lost.code(), protocol::StatusCode::kFailedPrecondition);
  EXPECT_EQ(lost.message(), "models/1/2/chunks.pack: already exists");
  EXPECT_EQ(read(store, "models/1/2/chunks.pack"), "first");
  const fs::path source = root_ / "source.bin";
  std::ofstream(source) << "from a file";
  EXPECT_EQ(store.putFile("models/1/2/chunks.pack", source, true).message(), "models/1/2/chunks.pack: already exists");
  ASSERT_TRUE(store.putFile("models/1/3/chunks.pack", source, true).isOk());
  EXPECT_EQ(read(store, "models/1/3/chunks.pack"), "from a file");
  fs::remove(source);
  EXPECT_EQ(files(), (std::vector<std::string>{"models/1/2/chunks.pack", "models/1/3/chunks.pack"}));
}

TEST_F(BlobStoreTest, malformedKeysAreRefusedNamingTheReason) {
  LocalBlobStore store(root_);
  EXPECT_EQ(store.create("").status().message(), "blob key '': is empty");
  EXPECT_EQ(store.create("../etc/passwd").status().message(),
            "blob key '../etc/passwd': has a segment that starts with '.'");
  EXPECT_EQ(store.create("/abs").status().message(), "blob key '/abs': has an empty segment");
  EXPECT_EQ(store.create("a//b").status().message(), "blob key 'a//b': has an empty segment");
  EXPECT_EQ(store.create("a/.tmp").status().message(), "blob key 'a/.tmp': has a segment that starts with '.'");
  EXPECT_EQ(store.open("a b").status().message(), "blob key 'a b': has a character other than A-Z a-z 0-9 . - _ ~ +");
  EXPECT_EQ(store.remove("a/").code(), protocol::StatusCode::kInvalidArgument);
  EXPECT_TRUE(files().empty());
}

TEST_F(BlobStoreTest, quotaFailsTheWriteThatWouldPassItAndFreesWhatItReserved) {
  ASSERT_TRUE(LocalBlobStore(root_).putBytes("existing", std::string(400, 'e')).isOk());
  LocalBlobStore store(root_, {.quota_bytes = 1000});
  EXPECT_EQ(store.usedBytes(), 400u) << "blobs already there count";
  auto writer = store.create("big").value();
  ASSERT_TRUE(writer->write(std::string(500, 'a').data(), 500).isOk());
  auto full = writer->write(std::string(200, 'a').data(), 200);
  EXPECT_EQ(full.code(), protocol::StatusCode::kResourceExhausted);
  EXPECT_EQ(full.message(), "big: the blob store's quota of 1000 bytes is full");
  writer->abort();
  EXPECT_EQ(store.usedBytes(), 400u);
  EXPECT_EQ(files(), std::vector<std::string>{"existing"});
  // Replacing a blob counts only the new bytes; removing frees them.
  ASSERT_TRUE(store.putBytes("existing", std::string(550, 'f')).isOk());
  EXPECT_EQ(store.usedBytes(), 550u);
  ASSERT_TRUE(store.remove("existing").isOk());
  EXPECT_EQ(store.usedBytes(), 0u);
}

// A real file size limit (RLIMIT_FSIZE, as a full disk would) in a child: the write fails with
// the system's reason, and nothing is left under the key.
TEST_F(BlobStoreTest, aWriteFailureOfTheFileSystemIsReportedAndLeavesNoBlob) {
  pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::signal(SIGXFSZ, SIG_IGN);
    struct rlimit limit {
      4096, 4096
    };
    ::setrlimit(RLIMIT_FSIZE, &limit);
    LocalBlobStore store(root_);
    auto st = store.putBytes("models/1/pack", std::string(10000, 'x'));
    std::ofstream(root_ / "result.txt") << st.message();
    ::_exit(st.code() == protocol::StatusCode::kResourceExhausted ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  std::ifstream in(root_ / "result.txt");
  std::string message((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << message;
  EXPECT_EQ(message, "models/1/pack: cannot write: File too large");
  fs::remove(root_ / "result.txt");
  EXPECT_TRUE(files().empty());
}

// A writer killed mid-blob (SIGKILL, no destructor runs) leaves only a hidden temporary: never
// the key, never listed.
TEST_F(BlobStoreTest, aWriterKilledMidBlobLeavesNoVisibleBlob) {
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    LocalBlobStore store(root_);
    auto writer = store.create("uploads/partial").value();
    (void)writer->write(std::string(5000, 'p').data(), 5000);
    char c = 1;
    (void)::write(ready[1], &c, 1);
    ::pause();
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  ::close(ready[0]);
  ::close(ready[1]);
  LocalBlobStore store(root_);
  EXPECT_EQ(store.open("uploads/partial").status().code(), protocol::StatusCode::kNotFound);
  EXPECT_TRUE(store.list("uploads/").value().empty());
  ASSERT_EQ(files().size(), 1u);
  EXPECT_TRUE(files()[0].starts_with("uploads/.partial.tmp-")) << files()[0];
}

// A pending blob (a tus upload): appended to by several writers one after another (another
// process, another server sharing the root), never listed or opened as a blob, truncated back to
// the acknowledged offset on resume, and committed under the key chosen at the end.
TEST_F(BlobStoreTest, aPendingBlobIsAppendedAcrossWritersAndCommittedUnderAKeyChosenAtTheEnd) {
  LocalBlobStore store(root_);
  ASSERT_TRUE(store.createPending("uploads/partial/u1").isOk());
  {
    auto writer = store.appendPending("uploads/partial/u1", 0).value();
    ASSERT_TRUE(writer->write("hello ", 6).isOk());
    ASSERT_TRUE(writer->write("wor", 3).isOk());
    ASSERT_TRUE(writer->sync().isOk());
    EXPECT_EQ(writer->size(), 9u);
  }
  EXPECT_TRUE(store.list("").value().empty()) << "a pending blob is not a blob";
  EXPECT_EQ(store.open("uploads/partial/u1").status().code(), protocol::StatusCode::kNotFound);
  ASSERT_EQ(store.listPending("uploads/").value().size(), 1u);
  EXPECT_EQ(store.listPending("uploads/").value()[0].key, "uploads/partial/u1");
  EXPECT_EQ(store.listPending("uploads/").value()[0].size, 9u);
  // Resumed by another store on the same root at the acknowledged offset 6: "wor" is dropped.
  LocalBlobStore other(root_);
  {
    auto writer = other.appendPending("uploads/partial/u1", 6).value();
    EXPECT_EQ(writer->size(), 6u);
    ASSERT_TRUE(writer->write("world", 5).isOk());
  }
  EXPECT_EQ(other.appendPending("uploads/partial/u1", 12).status().message(),
            "uploads/partial/u1: offset 12 passes the end (11 bytes)");
  EXPECT_EQ(other.appendPending("uploads/partial/nope", 0).status().message(),
            "uploads/partial/nope: no such pending blob");
  auto reader = other.openPending("uploads/partial/u1").value();
  EXPECT_EQ(reader->read(0, reader->size()).value(), "hello world");
  ASSERT_TRUE(other.commitPending("uploads/partial/u1", "uploads/abc").isOk());
  EXPECT_EQ(read(store, "uploads/abc"), "hello world");
  EXPECT_TRUE(store.listPending("").value().empty());
  EXPECT_EQ(store.commitPending("uploads/partial/u1", "uploads/abc").message(),
            "uploads/partial/u1: no such pending blob");
  EXPECT_EQ(files(), std::vector<std::string>{"uploads/abc"}) << "the pending tree goes with its last blob";
}

// The same content uploaded twice: the second commit keeps the stored blob (its bytes are the
// same) and makes it fresh again, so a sweep's grace period protects the upload being recorded.
TEST_F(BlobStoreTest, committingAPendingBlobOntoAnExistingKeyKeepsTheBlobAndRefreshesIt) {
  LocalBlobStore store(root_, {.quota_bytes = 1000});
  ASSERT_TRUE(store.putBytes("uploads/abc", "same").isOk());
  const struct timespec old_times[2] = {{1000, 0}, {1000, 0}};
  ASSERT_EQ(::utimensat(AT_FDCWD, (root_ / "uploads/abc").c_str(), old_times, 0), 0);
  EXPECT_EQ(store.stat("uploads/abc")->modified_ms, 1000000);
  ASSERT_TRUE(store.createPending("uploads/partial/u2").isOk());
  ASSERT_TRUE(store.appendPending("uploads/partial/u2", 0).value()->write("same", 4).isOk());
  EXPECT_EQ(store.usedBytes(), 8u);
  ASSERT_TRUE(store.commitPending("uploads/partial/u2", "uploads/abc").isOk());
  EXPECT_EQ(read(store, "uploads/abc"), "same");
  EXPECT_GT(store.stat("uploads/abc")->modified_ms, 1000000);
  EXPECT_EQ(store.usedBytes(), 4u);
  EXPECT_EQ(files(), std::vector<std::string>{"uploads/abc"});
}

// Pending writes count against the quota like any write; a removed pending blob frees them.
TEST_F(BlobStoreTest, pendingWritesCountAgainstTheQuota) {
  LocalBlobStore store(root_, {.quota_bytes = 100});
  ASSERT_TRUE(store.createPending("uploads/partial/u3").isOk());
  auto writer = store.appendPending("uploads/partial/u3", 0).value();
  ASSERT_TRUE(writer->write(std::string(80, 'a').data(), 80).isOk());
  auto full = writer->write(std::string(30, 'a').data(), 30);
  EXPECT_EQ(full.code(), protocol::StatusCode::kResourceExhausted);
  EXPECT_EQ(full.message(), "uploads/partial/u3: the blob store's quota of 100 bytes is full");
  EXPECT_EQ(store.usedBytes(), 80u);
  writer.reset();
  ASSERT_TRUE(store.appendPending("uploads/partial/u3", 50).isOk());
  EXPECT_EQ(store.usedBytes(), 50u) << "the dropped tail is freed";
  ASSERT_TRUE(store.removePending("uploads/partial/u3").isOk());
  EXPECT_TRUE(store.removePending("uploads/partial/u3").isOk()) << "removing a missing one is fine";
  EXPECT_EQ(store.usedBytes(), 0u);
  EXPECT_TRUE(files().empty());
}

// A killed writer's temporary is swept once older than the grace period, never before, and a
// pending blob (which outlives its writer by design) is not a temporary.
TEST_F(BlobStoreTest, sweepingAbandonedWritesRemovesOldTemporariesOnly) {
  LocalBlobStore store(root_);
  auto killed = store.create("cache/model1/hierarchy-aa.bin").value();
  ASSERT_TRUE(killed->write("x", 1).isOk());
  ASSERT_TRUE(store.createPending("uploads/partial/u4").isOk());
  ASSERT_TRUE(store.putBytes("uploads/abc", "kept").isOk());
  EXPECT_EQ(store.sweepAbandonedWrites(60000).value(), 0) << "young: perhaps a live writer's";
  EXPECT_EQ(files().size(), 3u);
  EXPECT_EQ(store.sweepAbandonedWrites(0).value(), 1);
  EXPECT_EQ(files(), (std::vector<std::string>{".pending/uploads/partial/u4", "uploads/abc"}));
  EXPECT_EQ(killed->commit().code(), protocol::StatusCode::kIoError) << "its temporary is gone";
}

}  // namespace
}  // namespace patina::blobstore
