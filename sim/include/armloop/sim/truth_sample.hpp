// The simulator's ground truth at one control step: what the firmware never
// sees directly (it only sees CAN), recorded for analysis and tests.
#pragma once

#include <array>
#include <cstdint>

#include "armloop/core/types.hpp"
#include "armloop/sim/sim_options.hpp"
#include "armloop/sim/twolink_ode.hpp"

namespace armloop::sim {

struct TruthSample {
  int64_t step = 0;
  double t_s = 0.0;
  Vec2 q = Vec2::Zero();      // rad
  Vec2 dq = Vec2::Zero();     // rad/s
  StepTorques torques;        // N m, over one control step
  std::array<uint8_t, kJoints> axis_state{};   // ODrive AxisState values
  std::array<uint32_t, kJoints> axis_error{};  // active error bits
};

}  // namespace armloop::sim
