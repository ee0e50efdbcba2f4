// Rules of classic CAN 2.0 frames shared by the backends and the wire codec.
// Real-time: noexcept, no allocation.
#pragma once

#include <vector>

#include "armloop/io/can_bus.hpp"

namespace armloop::io {

inline constexpr uint8_t kClassicCanMaxDlc = 8;

// What every backend may put on a bus; python-can's Message(check=True)
// enforces the same (an error frame's id follows the is_extended rule too).
inline bool is_well_formed(const CanFrame& frame) noexcept {
  if (frame.dlc > kClassicCanMaxDlc) return false;
  if (frame.is_remote && frame.is_error) return false;
  return frame.id <= (frame.is_extended ? kCanEffMask : kCanSffMask);
}

// SocketCAN's CAN_RAW_FILTER rule (see CanFilter) applied in user space.
inline bool passes_filters(const std::vector<CanFilter>& filters, const CanFrame& frame) noexcept {
  if (frame.is_error || filters.empty()) return true;
  const uint32_t flagged_id =
      frame.id | (frame.is_extended ? kCanEffFlag : 0u) | (frame.is_remote ? kCanRtrFlag : 0u);
  for (const CanFilter& filter : filters) {
    if ((flagged_id & filter.mask) == (filter.id & filter.mask)) return true;
  }
  return false;
}

}  // namespace armloop::io
