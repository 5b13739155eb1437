#include "parallel_for.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

namespace patina::bake {
namespace {

std::mutex& injectedMutex() {
  static std::mutex mutex;
  return mutex;
}
std::atomic<bool> injected_armed{false};
std::string& injectedMessage() {
  static std::string message;
  return message;
}

// Throws the armed test failure, once.
void throwIfInjected() {
  if (!injected_armed.load(std::memory_order_relaxed)) return;
  std::string message;
  {
    std::lock_guard<std::mutex> lock(injectedMutex());
    if (!injected_armed.exchange(false)) return;
    message = std::move(injectedMessage());
  }
  throw std::runtime_error(message);
}

}  // namespace

int resolveThreads(int threads) {
  if (threads > 0) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

std::size_t parallelWorkers(std::size_t count, const ParallelOptions& options) {
  const std::size_t grain = std::max<std::size_t>(options.grain, 1);
  const std::size_t chunks = (count + grain - 1) / grain;
  return std::max<std::size_t>(1, std::min(static_cast<std::size_t>(resolveThreads(options.threads)), chunks));
}

bool parallelFor(std::size_t count, const ParallelOptions& options,
                 const std::function<void(const ParallelChunk&)>& body) {
  const std::size_t grain = std::max<std::size_t>(options.grain, 1);
  const std::size_t chunks = (count + grain - 1) / grain;
  const std::size_t workers = parallelWorkers(count, options);
  const std::size_t every = std::max<std::size_t>(options.progress_every, 1);
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> stopped{false};  // cancelled, or a body threw
  std::atomic<bool> cancelled{false};
  std::mutex failure_mutex;
  std::exception_ptr failure;
  auto work = [&](std::size_t worker) {
    try {
      if (worker > 0) throwIfInjected();
      std::size_t reported = 0;
      for (;;) {
        if (stopped.load(std::memory_order_relaxed)) return;
        if (options.cancelled && options.cancelled()) {
          cancelled = true;
          stopped = true;
          return;
        }
        const std::size_t c = next.fetch_add(1, std::memory_order_relaxed);
        if (c >= chunks) return;
        body({c * grain, std::min(count, (c + 1) * grain), worker});
        const std::size_t finished = done.fetch_add(1, std::memory_order_relaxed) + 1;
        if (worker == 0 && options.progress && finished - reported >= every) {
          reported = finished;
          if (!options.progress(double(finished) / double(chunks))) {
            cancelled = true;
            stopped = true;
            return;
          }
        }
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(failure_mutex);
      if (!failure) failure = std::current_exception();
      stopped = true;
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  try {
    for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work, w);
  } catch (...) {
    // No thread for the rest (std::system_error): the threads that started and this one
    // still finish every chunk.
  }
  work(0);
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  return !cancelled.load();
}

void parallelForEach(std::size_t count, int threads, const std::function<void(std::size_t)>& body) {
  ParallelOptions options;
  options.threads = threads;
  parallelFor(count, options, [&](const ParallelChunk& chunk) {
    for (std::size_t i = chunk.begin; i < chunk.end; ++i) body(i);
  });
}

void failNextWorkerForTesting(std::string message) {
  std::lock_guard<std::mutex> lock(injectedMutex());
  injected_armed = !message.empty();
  injectedMessage() = std::move(message);
}

}  // namespace patina::bake
