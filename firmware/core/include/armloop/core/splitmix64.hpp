// splitmix64 (Steele, Lea, Flood 2014; Vigna's reference constants): a
// tiny, exactly specified generator, so a seed means the same numbers on
// every platform and compiler. Used to draw the built-in trajectories.
#pragma once

#include <cstdint>

namespace armloop {

class SplitMix64 {
 public:
  explicit constexpr SplitMix64(uint64_t seed) noexcept : state_(seed) {}

  constexpr uint64_t next() noexcept {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }

  // Uniform in [0, 1): the top 53 bits, exactly representable as a double.
  constexpr double next_unit() noexcept {
    return static_cast<double>(next() >> 11) * 0x1.0p-53;
  }

  // Uniform in [lo, hi).
  constexpr double next_in(double lo, double hi) noexcept { return lo + (hi - lo) * next_unit(); }

 private:
  uint64_t state_;
};

}  // namespace armloop
