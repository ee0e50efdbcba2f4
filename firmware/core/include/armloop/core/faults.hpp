// Latched fault bits of the control loop. Inside the tick nothing throws:
// a problem sets a bit here, the bit stays set until an operator clears it,
// and any set bit forces zero torque. The values equal the FAULT_* constants
// of lcm_types/armloop_msgs/arm_status_t.lcm (checked by a static_assert in
// the firmware app, which sees both).
#pragma once

#include <cstdint>

namespace armloop::fault {

inline constexpr uint32_t kEncoderStale = 1u << 0;      // no valid encoder estimate for too many ticks
inline constexpr uint32_t kHeartbeatLost = 1u << 1;     // a drive's heartbeat stopped
inline constexpr uint32_t kDriveError = 1u << 2;        // a drive reported axis_error != 0
inline constexpr uint32_t kDriveNotArmed = 1u << 3;     // a drive left CLOSED_LOOP_CONTROL while running
inline constexpr uint32_t kNonfiniteState = 1u << 4;    // NaN/Inf in the measured state
inline constexpr uint32_t kNonfiniteOutput = 1u << 5;   // the controller produced NaN/Inf (never sent)
inline constexpr uint32_t kEstop = 1u << 6;             // e-stop requested
inline constexpr uint32_t kTrackingLimit = 1u << 7;     // |q - q_desired| beyond the safety limit

}  // namespace armloop::fault
