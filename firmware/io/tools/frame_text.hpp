// CAN frames as text, in can-utils' syntax, so probe output reads like
// candump and its input like cansend.
//   123#DEADBEEF     11-bit data frame (3 hex digits), bytes may be split by '.'
//   12345678#00      29-bit data frame (8 hex digits)
//   123#R  123#R8    remote (RTR) frame, optionally with its DLC
//   20000004#00...   error frame (candump prints CAN_ERR_FLAG in the id)
#pragma once

#include <string>

#include "armloop/io/can_bus.hpp"

namespace armloop::probe {

// Throws std::invalid_argument naming the text and what is wrong with it.
io::CanFrame parse_frame(const std::string& text);

std::string format_frame(const io::CanFrame& frame);

}  // namespace armloop::probe
