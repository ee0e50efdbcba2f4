// Single-producer single-consumer ring buffer: how telemetry leaves the
// real-time loop. The loop push()es, the publisher thread pop()s; neither
// ever waits for the other.
//
// Real-time rules (push): noexcept, no allocation (storage is allocated once
// in the constructor), no locks, wait-free. A full queue drops the record and
// counts it; the loop is never held up by a slow consumer.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace armloop::app {

template <typename T>
class SpscQueue {
  static_assert(std::is_trivially_copyable_v<T>, "records are copied as plain data");

 public:
  // Capacity is rounded up to a power of two (set-up: allocates, may throw).
  explicit SpscQueue(size_t min_capacity) {
    if (min_capacity == 0) throw std::invalid_argument("SpscQueue: capacity must be > 0");
    // Beyond the largest power of two the doubling below would wrap to 0 and never end.
    if (min_capacity > (std::numeric_limits<size_t>::max() >> 1) + 1) {
      throw std::invalid_argument("SpscQueue: capacity " + std::to_string(min_capacity) +
                                  " cannot be rounded up to a power of two");
    }
    size_t capacity = 1;
    while (capacity < min_capacity) capacity <<= 1;
    mask_ = capacity - 1;
    slots_ = std::make_unique<T[]>(capacity);
  }

  // Producer side. Returns false (and counts a drop) when full.
  bool push(const T& value) noexcept {
    const size_t head = head_.load(std::memory_order_relaxed);
    const size_t tail = tail_.load(std::memory_order_acquire);
    if (head - tail > mask_) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    slots_[head & mask_] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side. Returns false when empty.
  bool pop(T& out) noexcept {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    const size_t head = head_.load(std::memory_order_acquire);
    if (tail == head) return false;
    out = slots_[tail & mask_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  size_t capacity() const noexcept { return mask_ + 1; }

 private:
  // Producer and consumer indices on separate cache lines.
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
  alignas(64) std::atomic<uint64_t> dropped_{0};
  size_t mask_ = 0;
  std::unique_ptr<T[]> slots_;
};

}  // namespace armloop::app
