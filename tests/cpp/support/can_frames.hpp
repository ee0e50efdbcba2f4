// Frame helpers shared by the tests that put CanFrames on a real bus.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <vector>

#include "armloop/io/can_bus.hpp"

namespace armloop::testing {

// An 11-bit (or extended) data frame carrying `data`.
inline io::CanFrame make_frame(uint32_t id, const std::vector<uint8_t>& data, bool extended = false) {
  io::CanFrame f;
  f.id = id;
  f.is_extended = extended;
  f.dlc = static_cast<uint8_t>(data.size());
  std::copy(data.begin(), data.end(), f.data.begin());
  return f;
}

// Every field of the two frames is equal.
inline bool same(const io::CanFrame& a, const io::CanFrame& b) {
  return a.id == b.id && a.dlc == b.dlc && a.is_extended == b.is_extended && a.is_remote == b.is_remote &&
         a.is_error == b.is_error && a.data == b.data;
}

// Waits up to `timeout` for the next frame; false when none came.
// Allocation-free, so no-allocation tests may use it inside their guard.
inline bool receive_within(io::CanBus& bus, io::CanFrame& out,
                           std::chrono::nanoseconds timeout = std::chrono::seconds(2)) noexcept {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (bus.receive(out) == io::ReceiveStatus::kFrame) return true;
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds(0)) return false;
    bus.wait_readable(left);
  }
}

}  // namespace armloop::testing
