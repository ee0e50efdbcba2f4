// Faults the simulator injects at a chosen simulated time, so the firmware's
// safety layer can be tested end to end (--inject SPEC, repeatable):
//
//   silence@T:J          axis J stops transmitting anything from T on (it still obeys)
//   nan@T:J[:COUNT]      the next COUNT (default 1) encoder frames of J carry a NaN position
//   axis-error@T:J       axis J latches DRV_FAULT and goes IDLE
//   malformed@T          one burst of frames a host must reject (malformed_burst())
//
// J is the joint index (0 or 1), not the CAN node id.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "armloop/io/can_bus.hpp"

namespace armloop::sim {

enum class InjectionKind : uint8_t { kSilence, kNanPosition, kAxisError, kMalformedBurst };

struct Injection {
  InjectionKind kind = InjectionKind::kSilence;
  double time_s = 0.0;   // simulated time it takes effect (s)
  int joint = 0;         // unused for kMalformedBurst
  uint32_t count = 1;    // kNanPosition only
};

// Parses one SPEC. Throws std::invalid_argument quoting the spec and the
// reason; `joints` bounds J.
Injection parse_injection(const std::string& spec, int joints);

const char* to_string(InjectionKind kind) noexcept;

// The malformed burst, each frame wrong in a different way, all claiming to
// come from `node_id` (the engine uses joint 0's node): Get_Encoder_Estimates with DLC 3, Heartbeat with DLC 2,
// an extended-id frame, the undefined command 0x1F, and an error frame.
inline constexpr int kMalformedBurstSize = 5;
std::array<io::CanFrame, kMalformedBurstSize> malformed_burst(uint8_t node_id) noexcept;

}  // namespace armloop::sim
