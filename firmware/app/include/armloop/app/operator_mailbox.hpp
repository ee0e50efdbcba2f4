// Operator requests from the LCM thread to the real-time loop.
//
// The LCM thread post_*()s whenever a command arrives; the loop take()s once
// per tick. Requests of the same kind that arrive between two ticks collapse
// into one (an e-stop is an e-stop however often it is pressed).
//
// Real-time rules (take): noexcept, lock-free atomics only.
#pragma once

#include <atomic>
#include <cstdint>

#include "armloop/core/controller.hpp"

namespace armloop::app {

class OperatorMailbox {
 public:
  void post_estop() noexcept { flags_.fetch_or(kEstop, std::memory_order_release); }
  void post_start() noexcept { flags_.fetch_or(kStart, std::memory_order_release); }
  void post_stop() noexcept { flags_.fetch_or(kStop, std::memory_order_release); }
  void post_clear_faults() noexcept { flags_.fetch_or(kClearFaults, std::memory_order_release); }
  void post_select_trajectory(int32_t index) noexcept {
    select_trajectory_.store(index, std::memory_order_release);
  }
  void post_set_controller(int8_t controller) noexcept {
    set_controller_.store(controller, std::memory_order_release);
  }

  OperatorRequest take() noexcept {
    OperatorRequest request;
    const uint32_t flags = flags_.exchange(0, std::memory_order_acq_rel);
    request.estop = (flags & kEstop) != 0;
    request.start = (flags & kStart) != 0;
    request.stop = (flags & kStop) != 0;
    request.clear_faults = (flags & kClearFaults) != 0;
    request.select_trajectory = select_trajectory_.exchange(-1, std::memory_order_acq_rel);
    request.set_controller = set_controller_.exchange(-1, std::memory_order_acq_rel);
    return request;
  }

 private:
  static constexpr uint32_t kEstop = 1u << 0;
  static constexpr uint32_t kStart = 1u << 1;
  static constexpr uint32_t kStop = 1u << 2;
  static constexpr uint32_t kClearFaults = 1u << 3;

  std::atomic<uint32_t> flags_{0};
  std::atomic<int32_t> select_trajectory_{-1};
  std::atomic<int8_t> set_controller_{-1};
  static_assert(std::atomic<uint32_t>::is_always_lock_free);
  static_assert(std::atomic<int32_t>::is_always_lock_free);
  static_assert(std::atomic<int8_t>::is_always_lock_free);
};

}  // namespace armloop::app
