#pragma once
// Per-frame timing for `sightline track`: wall time, and the calling thread's CPU time (what a
// frame cost, without the time spent waiting for a core on a loaded machine).
#include <chrono>
#include <ctime>

namespace sightline::cli {

inline double ThreadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

inline double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace sightline::cli
