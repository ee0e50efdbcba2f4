// Waiting on a bus socket, shared by the backends.
#pragma once

#include <poll.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <ctime>

namespace armloop::io {

// Real-time: one ppoll() (nanosecond timeout, no rounding to ms), no
// allocation. True when a receive() may return something: data, or a
// pending socket error that receive() will report.
inline bool wait_socket_readable(int fd, std::chrono::nanoseconds timeout) noexcept {
  const int64_t ns = std::max<int64_t>(timeout.count(), 0);
  const timespec limit{static_cast<time_t>(ns / 1'000'000'000), static_cast<long>(ns % 1'000'000'000)};
  pollfd request{fd, POLLIN, 0};
  return ::ppoll(&request, 1, &limit, nullptr) > 0 && (request.revents & (POLLIN | POLLERR)) != 0;
}

}  // namespace armloop::io
