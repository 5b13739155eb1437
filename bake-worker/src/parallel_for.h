// parallelFor: the one thread pool of the bake (issue 12). Every stage's data-parallel loop runs
// through it, so every one shares its guarantees:
//  - an exception thrown by the body on any thread stops the handing out of chunks, every
//    thread is joined, and the first exception caught is rethrown on the calling thread (runBake
//    then fails the stage with its message; nothing calls std::terminate);
//  - chunks are fixed by `count` and `grain` alone, never by the thread count, so a body that
//    writes per item (or per chunk) gives the same result on 1 thread as on 16;
//  - `cancelled` is polled before every chunk, on every thread, and `progress` is reported from
//    the calling thread only (the thread running the stage, as BakeObserver promises).
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace patina::bake {

// The thread count a `threads` knob means: itself when > 0, else every hardware thread (>= 1).
int resolveThreads(int threads);

struct ParallelOptions {
  int threads = 0;        // 0 = every hardware thread; never more threads than chunks
  std::size_t grain = 1;  // items per chunk: chunk c = [c * grain, min(count, (c + 1) * grain))
  // Polled before each chunk, on every thread (so it must be thread-safe); true stops the loop.
  std::function<bool()> cancelled;
  // Called on the calling thread after one of its chunks, once at least `progress_every` chunks
  // finished since its last call, with the fraction of chunks finished; false stops the loop.
  std::function<bool(double)> progress;
  std::size_t progress_every = 1;
};

// One chunk of the loop: items [begin, end), run by thread `worker` (0 = the calling thread,
// below parallelWorkers()), for per-thread scratch space.
struct ParallelChunk {
  std::size_t begin = 0, end = 0;
  std::size_t worker = 0;
};

// How many threads parallelFor(count, options, ...) runs on (the calling thread included).
std::size_t parallelWorkers(std::size_t count, const ParallelOptions& options);

// Runs body(chunk) once for every chunk of [0, count), on parallelWorkers() threads, the calling
// thread being one of them. Returns true when every chunk ran, false when `cancelled` or
// `progress` stopped the loop (chunks not yet started then never run). Rethrows on the calling
// thread, after all threads joined, the first exception a body threw.
bool parallelFor(std::size_t count, const ParallelOptions& options,
                 const std::function<void(const ParallelChunk&)>& body);

// body(i) for every i in [0, count), one item per chunk, on up to `threads` threads (0 = all).
void parallelForEach(std::size_t count, int threads, const std::function<void(std::size_t)>& body);

// Test seam: the next worker thread (not the calling thread) that parallelFor starts throws
// std::runtime_error(message) before its first chunk, exactly once, as a body would. For tests
// that prove an exception on a worker thread of a stage fails the bake with its message. An
// empty message disarms it.
void failNextWorkerForTesting(std::string message);

}  // namespace patina::bake
