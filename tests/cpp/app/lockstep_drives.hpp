// The simulator side of a lockstep step, played by a test: each drive's
// encoder estimate (and now and then a CLOSED_LOOP_CONTROL heartbeat), then
// Sim_Sync; afterwards the loop's Set_Input_Torque of every drive.
// Allocation-free, so the no-allocation test may play it inside its guard.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>

#include "app_test_bus.hpp"
#include "armloop/app/drive_bank.hpp"
#include "armloop/can/odrive_protocol.hpp"
#include "armloop/core/types.hpp"

namespace armloop::app::testing {

class LockstepDrives {
 public:
  LockstepDrives(io::CanBus& bus, const std::array<DriveConfig, 2>& drives) : bus_(bus), drives_(drives) {}

  // One step with the arm at (q, dq) joint side. False if the bus refused a frame.
  bool send_step(uint32_t step, const Vec2& q, const Vec2& dq, bool with_heartbeat) noexcept {
    bool ok = true;
    for (int j = 0; j < 2; ++j) {
      const can::DriveMapping& map = drives_[j].mapping;
      const can::EncoderEstimates estimate{static_cast<float>(map.motor_position_rev(q(j))),
                                           static_cast<float>(map.motor_velocity_rev_s(dq(j)))};
      ok = bus_.send(can::encode(drives_[j].node_id, estimate)) == io::SendStatus::kOk && ok;
      if (with_heartbeat) {
        const can::Heartbeat beat{0, can::AxisState::kClosedLoopControl, 0, false};
        ok = bus_.send(can::encode(drives_[j].node_id, beat)) == io::SendStatus::kOk && ok;
      }
    }
    return bus_.send(can::encode(can::SimSync{step})) == io::SendStatus::kOk && ok;
  }

  // Waits for one Set_Input_Torque per drive and returns them (motor side,
  // per joint). Other frames (e-stop, Get_Error) are counted, not returned.
  bool receive_torques(Vec2& motor_torque_nm, std::chrono::nanoseconds timeout) noexcept {
    std::array<bool, 2> got{};
    const auto deadline = Clock::now() + timeout;
    io::CanFrame frame;
    while (!(got[0] && got[1])) {
      const auto left = deadline - Clock::now();
      if (left <= std::chrono::nanoseconds(0) || !receive_within(bus_, frame, left)) return false;
      can::Message msg;
      if (can::decode(frame, msg) != can::DecodeStatus::kOk || msg.kind != can::MessageKind::kSetInputTorque) {
        ++other_frames_;
        continue;
      }
      for (int j = 0; j < 2; ++j) {
        if (msg.node_id == drives_[j].node_id) {
          motor_torque_nm(j) = msg.input_torque.torque_nm;
          got[j] = true;
        }
      }
    }
    return true;
  }

  uint64_t other_frames() const noexcept { return other_frames_; }

 private:
  io::CanBus& bus_;
  std::array<DriveConfig, 2> drives_;
  uint64_t other_frames_ = 0;
};

}  // namespace armloop::app::testing
