// Latched warning bits of the control loop: something went wrong that the
// loop handled without stopping the arm. Like faults (faults.hpp) they stay
// set until an operator clears faults (CMD_CLEAR_FAULTS clears both words);
// unlike faults they never force zero torque. The values equal the WARN_*
// constants of lcm_types/armloop_msgs/arm_status_t.lcm (a static_assert in
// the firmware app ties them).
#pragma once

#include <cstdint>

namespace armloop::warning {

// The learned net's torque was non-finite or beyond nn_torque_bound on some
// tick; that tick ran the model-based ASMC instead (ControllerWorkspace::
// nn_fallback_ticks counts them).
inline constexpr uint32_t kNnFallback = 1u << 0;

// The trajectory could not compute some tick's reference (the Cartesian
// reference's IK failed) and held its last good one at rest instead
// (Trajectory::last_sample_held; ControllerWorkspace::reference_held_ticks).
inline constexpr uint32_t kReferenceHeld = 1u << 1;

}  // namespace armloop::warning
