// bake::parallelFor, the bake's one thread pool: exceptions on any thread reach the caller after
// every thread joined, cancellation stops it, and the chunks do not depend on the thread count.
#include "parallel_for.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

namespace patina::bake {
namespace {

TEST(ParallelFor, runsEveryItemOnceInChunksFixedByTheGrain) {
  for (const int threads : {1, 2, 3, 8}) {
    ParallelOptions options;
    options.threads = threads;
    options.grain = 7;
    std::vector<int> seen(100, 0);
    std::mutex mutex;
    std::set<std::pair<std::size_t, std::size_t>> chunks;
    ASSERT_TRUE(parallelFor(100, options, [&](const ParallelChunk& c) {
      for (std::size_t i = c.begin; i < c.end; ++i) ++seen[i];
      std::lock_guard<std::mutex> lock(mutex);
      chunks.insert({c.begin, c.end});
      EXPECT_LT(c.worker, parallelWorkers(100, options));
    }));
    for (int s : seen) EXPECT_EQ(s, 1) << threads << " threads";
    std::set<std::pair<std::size_t, std::size_t>> expected;
    for (std::size_t b = 0; b < 100; b += 7) expected.insert({b, std::min<std::size_t>(100, b + 7)});
    EXPECT_EQ(chunks, expected) << threads << " threads";
  }
}

TEST(ParallelFor, neverRunsMoreThreadsThanChunks) {
  ParallelOptions options;
  options.threads = 16;
  options.grain = 10;
  EXPECT_EQ(parallelWorkers(25, options), 3u);
  EXPECT_EQ(parallelWorkers(0, options), 1u);
  options.threads = 2;
  EXPECT_EQ(parallelWorkers(1000, options), 2u);
  EXPECT_EQ(resolveThreads(5), 5);
  EXPECT_GE(resolveThreads(0), 1);
}

TEST(ParallelFor, anExceptionOnAWorkerThreadIsRethrownOnTheCallerAfterAllThreadsJoined) {
  const std::thread::id caller = std::this_thread::get_id();
  ParallelOptions options;
  options.threads = 4;
  std::atomic<int> running{0}, finished_after_throw{0};
  std::atomic<bool> thrown{false};
  try {
    parallelFor(4000, options, [&](const ParallelChunk& c) {
      ++running;
      if (std::this_thread::get_id() != caller && !thrown.exchange(true)) {
        --running;
        throw std::runtime_error("chunk " + std::to_string(c.begin) + " failed");
      }
      std::this_thread::sleep_for(std::chrono::microseconds(50));
      if (thrown) ++finished_after_throw;
      --running;
    });
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_EQ(std::string(e.what()).rfind("chunk ", 0), 0u) << e.what();
  }
  EXPECT_TRUE(thrown);
  EXPECT_EQ(running, 0) << "a body still ran after parallelFor returned";
  // Chunks stop being handed out once the worker that threw has caught its exception: the
  // others finish the chunks they hold and whatever they took while the thrower was between its
  // throw and the catch. That window is a few chunks on an idle machine (<= 3) but has no bound
  // under load (6 were seen in a CI run), so the test asserts that the loop stopped far from
  // its end (4,000 chunks of 50 us), not a scheduling-dependent count.
  EXPECT_LT(finished_after_throw, 1000);
}

TEST(ParallelFor, anExceptionOnTheCallingThreadStopsTheOthersToo) {
  ParallelOptions options;
  options.threads = 3;
  std::atomic<int> ran{0};
  EXPECT_THROW(parallelFor(2000, options,
                           [&](const ParallelChunk& c) {
                             ++ran;
                             if (c.worker == 0) throw std::logic_error("caller");
                             std::this_thread::sleep_for(std::chrono::microseconds(50));
                           }),
               std::logic_error);
  EXPECT_LT(ran, 2000);
}

TEST(ParallelFor, cancellationStopsHandingOutChunksAndReturnsFalse) {
  ParallelOptions options;
  options.threads = 2;
  std::atomic<int> ran{0};
  options.cancelled = [&] { return ran.load() >= 10; };
  EXPECT_FALSE(parallelFor(1000, options, [&](const ParallelChunk&) { ++ran; }));
  EXPECT_GE(ran, 10);
  EXPECT_LE(ran, 12);  // at most one chunk in flight per thread when it was seen
}

TEST(ParallelFor, progressIsReportedOnTheCallingThreadAndFalseCancels) {
  const std::thread::id caller = std::this_thread::get_id();
  ParallelOptions options;
  options.threads = 4;
  options.progress_every = 5;
  std::vector<double> fractions;
  options.progress = [&](double f) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    fractions.push_back(f);
    return true;
  };
  ASSERT_TRUE(parallelFor(200, options, [](const ParallelChunk&) {}));
  for (std::size_t i = 1; i < fractions.size(); ++i) EXPECT_GT(fractions[i], fractions[i - 1]);
  for (double f : fractions) EXPECT_LE(f, 1.0);

  options.progress = [](double f) { return f < 0.1; };
  std::atomic<int> ran{0};
  EXPECT_FALSE(parallelFor(1000, options, [&](const ParallelChunk&) {
    ++ran;
    std::this_thread::sleep_for(std::chrono::microseconds(20));
  }));
  EXPECT_LT(ran, 1000);
}

TEST(ParallelFor, sumsPerChunkAreTheSameOnOneAndEightThreads) {
  // Per-chunk partial sums combined in chunk order: the float result is bit-identical.
  std::vector<float> values(100000);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = 1.0f / float(i + 1);
  auto sum = [&](int threads) {
    ParallelOptions options;
    options.threads = threads;
    options.grain = 333;
    std::vector<float> partial((values.size() + 332) / 333, 0.0f);
    parallelFor(values.size(), options, [&](const ParallelChunk& c) {
      float s = 0;
      for (std::size_t i = c.begin; i < c.end; ++i) s += values[i];
      partial[c.begin / 333] = s;
    });
    float total = 0;
    for (float p : partial) total += p;
    return total;
  };
  EXPECT_EQ(sum(1), sum(8));
}

TEST(ParallelFor, theTestSeamFailsTheNextWorkerThreadOnce) {
  failNextWorkerForTesting("injected");
  ParallelOptions one;
  one.threads = 1;  // no worker thread: the seam stays armed
  EXPECT_TRUE(parallelFor(10, one, [](const ParallelChunk&) {}));
  ParallelOptions two;
  two.threads = 2;
  try {
    parallelFor(10, two, [](const ParallelChunk&) {});
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "injected");
  }
  EXPECT_TRUE(parallelFor(10, two, [](const ParallelChunk&) {}));
}

TEST(ParallelForEach, visitsEveryIndexAndPropagatesTheFirstException) {
  std::vector<std::atomic<int>> seen(50);
  parallelForEach(50, 3, [&](std::size_t i) { ++seen[i]; });
  for (auto& s : seen) EXPECT_EQ(s.load(), 1);
  EXPECT_THROW(parallelForEach(50, 3,
                               [](std::size_t i) {
                                 if (i == 17) throw std::out_of_range("17");
                               }),
               std::out_of_range);
}

}  // namespace
}  // namespace patina::bake
