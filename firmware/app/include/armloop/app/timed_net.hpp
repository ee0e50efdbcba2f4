// Times each step of a learned net for the tick's per-section timers: the
// loop clears the timer before control_step and reads it after, so the NN
// compute of a tick is known apart from the rest of the control section.
//
// Real-time rules (reset, step): noexcept, no allocation; two CLOCK_MONOTONIC
// reads (vDSO) around the wrapped net's step, nothing else.
#pragma once

#include <cstdint>

#include "armloop/app/rt_clock.hpp"
#include "armloop/core/learned_dynamics.hpp"

namespace armloop::app {

// What the nets stepped this tick (at most one does).
struct NetStepTimer {
  bool stepped = false;
  uint32_t step_ns = 0;  // ns, the last step's compute time
};

template <int N>
class TimedNet final : public InverseDynamicsNet<N> {
 public:
  // Both must outlive this wrapper.
  TimedNet(InverseDynamicsNet<N>& net, NetStepTimer& timer) : net_(net), timer_(timer) {}

  void reset() noexcept override { net_.reset(); }
  bool step(const Vec<N>& q, const Vec<N>& dq, const Vec<N>& ddq, Vec<N>& tau) noexcept override {
    const int64_t start = monotonic_ns();
    const bool ok = net_.step(q, dq, ddq, tau);
    timer_.step_ns = static_cast<uint32_t>(monotonic_ns() - start);
    timer_.stepped = true;
    return ok;
  }

 private:
  InverseDynamicsNet<N>& net_;
  NetStepTimer& timer_;
};

}  // namespace armloop::app
