// Waiting on a bus socket, shared by the backends.
#pragma once

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>

namespace armloop::io {

namespace detail {
inline bool poll_readable(int fd, int64_t ns) noexcept {
  const timespec limit{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  pollfd request{fd, POLLIN, 0};
  return ::ppoll(&request, 1, &limit, nullptr) > 0 && (request.revents & (POLLIN | POLLERR)) != 0;
}
inline int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace detail

// Real-time: ppoll() (nanosecond timeout, no rounding to ms), no
// allocation. True when a receive() may return something: data, or a
// pending socket error that receive() will report.
//
// With busy_poll_ns > 0 it first polls without sleeping for up to that long:
// in lockstep two processes ping-pong every step, and waking a sleeping
// (virtual) CPU costs tens to hundreds of microseconds per hop, which would
// dominate the step time.
inline bool wait_socket_readable(int fd, std::chrono::nanoseconds timeout,
                                 int64_t busy_poll_ns = 0) noexcept {
  const int64_t ns = std::max<int64_t>(timeout.count(), 0);
  if (busy_poll_ns > 0) {
    const int64_t start = detail::monotonic_ns();
    const int64_t spin = std::min(busy_poll_ns, ns);
    do {
      if (detail::poll_readable(fd, 0)) return true;
    } while (detail::monotonic_ns() - start < spin);
    return detail::poll_readable(fd, ns - spin);
  }
  return detail::poll_readable(fd, ns);
}

}  // namespace armloop::io
