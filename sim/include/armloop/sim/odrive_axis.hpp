// One emulated ODrive axis (firmware 0.6, CAN Simple) driving one simulated
// joint: decoded frames in, frames to send out, the torque the motor applies.
// No sockets, no clock: the caller passes the time and sends what lands in
// the outbox, so the whole drive is unit-testable.
//
// What it emulates:
//   - axis state: IDLE at power-up; Set_Axis_State CLOSED_LOOP_CONTROL arms it
//     unless errors are active (then it stays IDLE with procedure_result
//     DISARMED); IDLE disarms it. Every state change sends a heartbeat at once
//     (a real ODrive waits for the next cyclic one; the immediate one only
//     saves the host a heartbeat period of waiting).
//   - controller mode: power-up default POSITION/PASSTHROUGH; only
//     TORQUE/PASSTHROUGH applies torque (no other loop is emulated, so any
//     other mode applies zero).
//   - torque: Set_Input_Torque (motor N m) held until the next one (zero-order
//     hold), clamped to +-torque_limit_nm, applied only while CLOSED_LOOP in
//     torque mode. Arming and disarming reset the held torque to 0 so a stale
//     command never reaches the motor. Non-finite commands are dropped and
//     counted (a drive must not feed NaN to its current loop, nor we to ODE).
//   - Estop: ESTOP_REQUESTED, IDLE, zero torque. Clear_Errors clears the
//     active errors and the disarm reason.
//   - torque watchdog: CLOSED_LOOP with no Set_Input_Torque for more than
//     watchdog_timeout_s -> WATCHDOG_TIMER_EXPIRED, IDLE (0 disables it).
//   - RTR answers: Heartbeat, Get_Error, Get_Encoder_Estimates, Get_Torques.
//   - fault injection for tests: latch an error, go silent (obey, never
//     transmit), send NaN positions.
//
// Real-time rules (every member but the constructor): noexcept, no
// allocation, no system calls.
#pragma once

#include <array>
#include <cstdint>
#include <limits>

#include "armloop/can/drive_mapping.hpp"
#include "armloop/can/odrive_protocol.hpp"

namespace armloop::sim {

struct OdriveAxisConfig {
  uint8_t node_id = 0;
  can::DriveMapping mapping;
  // Motor-side |torque| limit (N m), like ODrive's controller.config.torque_lim.
  double torque_limit_nm = std::numeric_limits<double>::infinity();
  // s of simulated time; 0 disables the watchdog.
  double watchdog_timeout_s = 0.1;

  // Throws std::invalid_argument naming the field.
  void validate() const;
};

// Frames an axis wants on the bus, in order. One input produces at most two,
// so a small fixed array is enough; overflow is counted, never silent.
struct FrameOutbox {
  static constexpr int kCapacity = 8;
  std::array<can::CanFrame, kCapacity> frames{};
  int count = 0;
  uint64_t overflowed = 0;

  void push(const can::CanFrame& frame) noexcept {
    if (count < kCapacity) {
      frames[count++] = frame;
    } else {
      ++overflowed;
    }
  }
  void clear() noexcept { count = 0; }
};

struct AxisCounters {
  uint64_t commands = 0;              // frames addressed to this axis and acted on
  uint64_t torque_commands = 0;       // Set_Input_Torque among them
  uint64_t rejected_nonfinite_torque = 0;
  uint64_t arm_refusals = 0;          // CLOSED_LOOP requested while errors were active
  uint64_t watchdog_trips = 0;
  uint64_t suppressed_frames = 0;     // frames not sent because the axis is silenced
};

class OdriveAxis {
 public:
  explicit OdriveAxis(const OdriveAxisConfig& config);

  // Acts on `msg` if it is a host command or request addressed to this node
  // (returns true); anything else, e.g. other nodes' traffic or frames a
  // drive itself sends, is ignored (returns false). now_s: simulated time.
  bool handle(const can::Message& msg, double now_s, FrameOutbox& out) noexcept;

  // Once per control step, after the step's commands: runs the watchdog.
  void update(double now_s, FrameOutbox& out) noexcept;

  // The true joint state the encoder reports from now on (joint units).
  void set_measured(double q_rad, double dq_rad_s) noexcept {
    q_rad_ = q_rad;
    dq_rad_s_ = dq_rad_s;
  }

  // Cyclic messages (the caller decides when they are due).
  void emit_heartbeat(FrameOutbox& out) noexcept;
  void emit_encoder_estimates(FrameOutbox& out) noexcept;

  // Torque the motor applies now: motor side, and through the gearbox.
  double applied_motor_torque_nm() const noexcept;
  double applied_joint_torque_nm() const noexcept {
    return config_.mapping.joint_torque_nm(applied_motor_torque_nm());
  }

  // ---- fault injection ----------------------------------------------------
  // Latches `error_bits` and disarms, as a drive fault would.
  void inject_error(uint32_t error_bits, FrameOutbox& out) noexcept;
  // A silenced axis still obeys commands but transmits nothing.
  void set_silenced(bool silenced) noexcept { silenced_ = silenced; }
  // The next `count` encoder frames this axis sends carry a NaN position.
  void corrupt_next_encoder_positions(uint32_t count) noexcept { nan_positions_left_ = count; }

  can::AxisState state() const noexcept { return state_; }
  uint32_t active_errors() const noexcept { return active_errors_; }
  uint32_t disarm_reason() const noexcept { return disarm_reason_; }
  can::ProcedureResult procedure_result() const noexcept { return procedure_result_; }
  bool armed_once() const noexcept { return armed_once_; }
  // The host's latest state request was IDLE: how a host ends a run. An axis
  // an error disarmed is IDLE too, but nobody asked it to stop.
  bool idle_requested() const noexcept { return idle_requested_; }
  const AxisCounters& counters() const noexcept { return counters_; }
  const OdriveAxisConfig& config() const noexcept { return config_; }

 private:
  void request_state(can::AxisState requested, double now_s, FrameOutbox& out) noexcept;
  void disarm(uint32_t error_bits, FrameOutbox& out) noexcept;
  void answer_request(can::Cmd cmd, FrameOutbox& out) noexcept;
  void send(const can::CanFrame& frame, FrameOutbox& out) noexcept;

  OdriveAxisConfig config_;
  can::AxisState state_ = can::AxisState::kIdle;
  can::ProcedureResult procedure_result_ = can::ProcedureResult::kSuccess;
  can::SetControllerMode mode_{can::ControlMode::kPosition, can::InputMode::kPassthrough};
  uint32_t active_errors_ = 0;
  uint32_t disarm_reason_ = 0;
  double input_torque_nm_ = 0.0;      // motor side, as commanded
  double last_torque_time_s_ = 0.0;   // when the watchdog was last fed
  double q_rad_ = 0.0;
  double dq_rad_s_ = 0.0;
  bool armed_once_ = false;
  bool idle_requested_ = false;
  bool silenced_ = false;
  uint32_t nan_positions_left_ = 0;
  AxisCounters counters_;
};

}  // namespace armloop::sim
