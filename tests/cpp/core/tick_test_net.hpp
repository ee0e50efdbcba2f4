// A stand-in for a learned net, for unit tests of the tick only (it is not a
// network): it returns `output` plus `drift` times the steps since its last
// reset, so its carried state shows in the torque, and records what it was
// given. `fail_next` makes the next step return a bad output once.
// Allocation-free, so test_core_no_alloc can run the learned controllers.
#pragma once

#include <cmath>
#include <limits>

#include "armloop/core/learned_dynamics.hpp"

namespace armloop::testing {

class TickTestNet final : public InverseDynamicsNet<2> {
 public:
  enum class Bad { kNone, kNan, kInf, kAbsurd, kStepFails };

  void reset() noexcept override {
    ++resets;
    steps_since_reset = 0;
  }
  bool step(const Vec2& q, const Vec2& dq, const Vec2& ddq, Vec2& tau) noexcept override {
    ++steps;
    ++steps_since_reset;
    seen_q = q;
    seen_dq = dq;
    seen_ddq = ddq;
    tau = output + static_cast<double>(steps_since_reset) * drift;
    const Bad bad = fail_next;
    fail_next = Bad::kNone;
    switch (bad) {
      case Bad::kNone: break;
      case Bad::kNan: tau(1) = std::numeric_limits<double>::quiet_NaN(); break;
      case Bad::kInf: tau(0) = -std::numeric_limits<double>::infinity(); break;
      case Bad::kAbsurd: tau(1) = absurd_nm; break;
      case Bad::kStepFails: tau.setZero(); return false;
    }
    return true;
  }

  Vec2 output{12.0, -3.0};       // N m
  Vec2 drift{0.0, 0.0};          // N m per step since reset
  double absurd_nm = 1e6;        // what kAbsurd puts on joint 2
  Bad fail_next = Bad::kNone;
  int steps = 0, resets = 0, steps_since_reset = 0;
  Vec2 seen_q = Vec2::Zero(), seen_dq = Vec2::Zero(), seen_ddq = Vec2::Zero();
};

}  // namespace armloop::testing
