// The distribution of a per-tick duration (the learned net's step), kept
// without allocating in the tick: fixed 0.25 us bins up to 2 ms, one bin for
// everything longer. Quantiles read back at the end of a run (stats JSON).
//
// Real-time rules (add): noexcept, no allocation, O(1).
#pragma once

#include <array>
#include <cstdint>

namespace armloop::app {

class DurationHistogram {
 public:
  static constexpr uint32_t kBinNs = 250;
  static constexpr uint32_t kBins = 8000;  // covers [0, 2 ms)

  void add(uint32_t ns) noexcept {
    const uint32_t bin = ns / kBinNs;
    ++bins_[bin < kBins ? bin : kBins];
    ++count_;
    if (ns > max_ns_) max_ns_ = ns;
  }
  int64_t count() const noexcept { return count_; }
  uint32_t max_ns() const noexcept { return max_ns_; }

  // The q-quantile (0 < q <= 1) in ns, as the upper edge of the bin that
  // holds it (0.25 us resolution), the maximum when it lies beyond 2 ms, 0
  // when empty.
  double quantile_ns(double q) const noexcept {
    if (count_ == 0) return 0.0;
    const double rank = q * static_cast<double>(count_);
    int64_t seen = 0;
    for (uint32_t b = 0; b < kBins; ++b) {
      seen += bins_[b];
      if (static_cast<double>(seen) >= rank) {
        const double edge = static_cast<double>(b + 1) * kBinNs;
        return edge < max_ns_ ? edge : static_cast<double>(max_ns_);
      }
    }
    return static_cast<double>(max_ns_);
  }

 private:
  std::array<uint32_t, kBins + 1> bins_{};
  int64_t count_ = 0;
  uint32_t max_ns_ = 0;
};

}  // namespace armloop::app
