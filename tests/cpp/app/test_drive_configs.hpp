// The two drives the app tests use: mappings with a gear, a reversed
// direction and zero offsets, so unit and sign mistakes show.
#pragma once

#include <array>

#include "armloop/app/drive_bank.hpp"
#include "armloop/can/drive_mapping.hpp"

namespace armloop::app::testing {

// Joint 0: node 3, gear 2.5, direction -1, zero 0.25 turns.
// Joint 1: node 9, gear 10, direction +1, zero -1.5 turns.
inline std::array<DriveConfig, 2> test_drive_configs() {
  return {DriveConfig{3, can::DriveMapping{2.5, -1, 0.25}}, DriveConfig{9, can::DriveMapping{10.0, 1, -1.5}}};
}

}  // namespace armloop::app::testing
