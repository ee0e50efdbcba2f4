// Maps one drive's motor-side quantities (turns, turns/s, N m at the motor)
// to joint-side quantities (rad, rad/s, N m at the joint) and back.
//
//   q_joint   = direction * (pos_rev - zero_offset_rev) * 2 pi / gear_ratio
//   dq_joint  = direction * vel_rev_s * 2 pi / gear_ratio
//   tau_motor = direction * tau_joint / gear_ratio        (ideal, lossless gearbox)
//
// gear_ratio is motor turns per joint turn (> 0), direction is +1 or -1 and
// zero_offset_rev is the motor position (turns) at joint angle 0. The
// firmware and the simulator build their mappings from the same flags, so
// the simulated drive reports exactly what a real one would.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

namespace armloop::can {

struct DriveMapping {
  double gear_ratio = 1.0;
  int direction = 1;
  double zero_offset_rev = 0.0;

  // Set-up check; throws std::invalid_argument naming the bad field.
  void validate() const {
    if (!(gear_ratio > 0.0) || !std::isfinite(gear_ratio)) {
      throw std::invalid_argument("drive mapping: gear_ratio must be finite and > 0, got " +
                                  std::to_string(gear_ratio));
    }
    if (direction != 1 && direction != -1) {
      throw std::invalid_argument("drive mapping: direction must be +1 or -1, got " +
                                  std::to_string(direction));
    }
    if (!std::isfinite(zero_offset_rev)) {
      throw std::invalid_argument("drive mapping: zero_offset_rev must be finite");
    }
  }

  static constexpr double kTwoPi = 6.283185307179586476925286766559;

  double joint_position_rad(double pos_rev) const noexcept {
    return direction * (pos_rev - zero_offset_rev) * kTwoPi / gear_ratio;
  }
  double joint_velocity_rad_s(double vel_rev_s) const noexcept {
    return direction * vel_rev_s * kTwoPi / gear_ratio;
  }
  double motor_position_rev(double q_rad) const noexcept {
    return direction * q_rad * gear_ratio / kTwoPi + zero_offset_rev;
  }
  double motor_velocity_rev_s(double dq_rad_s) const noexcept {
    return direction * dq_rad_s * gear_ratio / kTwoPi;
  }
  double motor_torque_nm(double joint_torque_nm) const noexcept {
    return direction * joint_torque_nm / gear_ratio;
  }
  double joint_torque_nm(double motor_torque_nm) const noexcept {
    return direction * motor_torque_nm * gear_ratio;
  }
};

}  // namespace armloop::can
