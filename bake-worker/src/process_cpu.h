// The process's CPU seconds so far (every thread, user + system): what the prints' bands and
// the benchmarks count, steadier than wall seconds on a shared machine.
#pragma once

#include <sys/resource.h>

namespace patina::bake {

inline double processCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

}  // namespace patina::bake
