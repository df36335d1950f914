// CPU-time clocks for per-stage timing and benchmarks: unlike wall time they do not count the
// time other processes take on a busy machine. The lowest floor, so every module can use them.
#pragma once

#include <time.h>

namespace vins::factors {

/// CPU time consumed by the calling thread so far [ms].
inline double thread_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

/// CPU time consumed by the whole process (all threads) so far [ms].
inline double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

}  // namespace vins::factors
