// CLOCK_MONOTONIC helpers for the loop: a clock read and an absolute sleep.
// Both are vDSO / single system calls, allowed in the tick.
#pragma once

#include <time.h>

#include <cerrno>
#include <cstdint>

namespace armloop::app {

inline int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns`, resuming
// after signals (TIMER_ABSTIME makes the resume exact).
inline void sleep_until_ns(int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace armloop::app
