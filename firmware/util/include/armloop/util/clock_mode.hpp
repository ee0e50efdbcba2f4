// How the firmware and the simulator keep time, which both must agree on.
//   lockstep: the simulator steps once per Sim_Sync round trip through the
//             firmware: deterministic and as fast as the host allows;
//   realtime: each runs its own fixed-rate loop on CLOCK_MONOTONIC.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace armloop::util {

enum class ClockMode : uint8_t { kLockstep, kRealtime };

// "--clock" values; set-up only, throws std::invalid_argument naming the flag.
inline ClockMode parse_clock_mode(const std::string& text) {
  if (text == "lockstep") return ClockMode::kLockstep;
  if (text == "realtime") return ClockMode::kRealtime;
  throw std::invalid_argument("--clock: expected lockstep or realtime, got '" + text + "'");
}

}  // namespace armloop::util
