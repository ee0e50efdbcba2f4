// The controller configuration of the paper's two-link arm: Slotine-Li
// model, the paper's ASMC gains (K = diag(400, 200), Gamma = diag(20000,
// 10000), Lambda = 50), and torque limits that leave room to reject the
// paper's step disturbance d = (250, 100) N m on top of the ~40/15 N m the
// arm needs for the built-in trajectories.
#pragma once

#include "armloop/core/controller.hpp"
#include "armloop/core/twolink_model.hpp"

namespace armloop {

// N m, joint side: 250 + ~40 + margin, 100 + ~15 + margin.
inline Vec2 twolink_default_tau_max() { return Vec2(350.0, 150.0); }

// Set-up: dt = 1 / rate_hz, gains and tau_max as above (the integral
// anti-windup limit equals tau_max), heartbeat timeout 0.25 s in ticks,
// nn_torque_bound = 2 x tau_max, net input kMeasuredReference, other
// SafetyLimits at their defaults. Throws std::invalid_argument unless
// rate_hz is finite and > 0.
ControllerParams<2, TwoLinkModel> twolink_default_params(double rate_hz);

}  // namespace armloop
