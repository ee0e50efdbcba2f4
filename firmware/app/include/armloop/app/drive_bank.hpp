// The firmware's view of its N joint drives on the CAN bus.
//
// Receiving: consume() takes every decoded frame of a tick and keeps, per
// joint, the latest valid encoder estimate (converted to joint units by the
// joint's DriveMapping), the latest heartbeat and how many ticks old each is.
// Non-finite estimates are rejected (the previous valid value is kept and
// its age keeps growing, so the core's stale-encoder watchdog takes over if
// they persist). Frames for other nodes or commands the host doesn't consume
// are ignored; frames that are ours but malformed are counted.
//
// Sending: torque commands, e-stop and the set-up commands, all encoded by
// the DBC-generated codec.
//
// Real-time rules (begin_tick, consume, feedback, send_torques, send_estop):
// noexcept, no allocation, no locks; the only system calls are the bus
// send()s. Set-up helpers (arm, wait_for_*) may block and throw.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "armloop/can/drive_mapping.hpp"
#include "armloop/can/odrive_protocol.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/io/can_bus.hpp"

namespace armloop::app {

struct DriveConfig {
  uint8_t node_id = 0;
  can::DriveMapping mapping;
};

struct DriveCounters {
  uint64_t encoder_frames = 0;     // valid encoder estimates used
  uint64_t heartbeats = 0;
  uint64_t rejected_nonfinite = 0; // encoder estimates with NaN/Inf
  uint64_t bad_frames = 0;         // our node, known command, but wrong length/value
  uint64_t ignored_frames = 0;     // other nodes, extended ids, commands we don't consume
  uint64_t error_frames = 0;       // bus error reports
  uint64_t sync_frames = 0;        // Sim_Sync (lockstep clock)
  uint64_t tx_failed = 0;          // sends the bus refused
};

template <int N>
class DriveBank {
 public:
  // Set-up: validates node ids (distinct, <= 0x3F) and mappings; throws.
  DriveBank(io::CanBus& bus, const std::array<DriveConfig, N>& drives);

  // Start of a tick: every joint's data becomes one tick older.
  void begin_tick() noexcept;

  // One received frame. Returns true if it was a Sim_Sync (sets last_sync_step).
  bool consume(const io::CanFrame& frame) noexcept;

  // Everything known at this point of the tick, in joint units.
  const JointFeedback<N>& feedback() const noexcept { return feedback_; }

  // Sends one Set_Input_Torque per drive (joint torque -> motor torque).
  void send_torques(const Vec<N>& tau_joint) noexcept;
  // Sends Estop to every drive.
  void send_estop() noexcept;
  // Sets every drive to `state` (IDLE at the end of a run).
  void send_axis_state(can::AxisState state) noexcept;
  // Asks a drive for its error detail (RTR Get_Error); the answer lands in error_status().
  void request_error_status(int joint) noexcept;

  const can::ErrorStatus& error_status(int joint) const noexcept { return error_status_[joint]; }
  const DriveCounters& counters() const noexcept { return counters_; }
  uint32_t last_sync_step() const noexcept { return last_sync_step_; }
  bool seen_encoder(int joint) const noexcept { return seen_encoder_[joint]; }
  bool seen_heartbeat(int joint) const noexcept { return seen_heartbeat_[joint]; }
  const std::array<DriveConfig, N>& drives() const noexcept { return drives_; }

  // ---- set-up (blocking, throwing) ----------------------------------------
  // Waits for a first encoder estimate and heartbeat of every drive, clears
  // errors, selects torque/passthrough mode, requests CLOSED_LOOP_CONTROL
  // and waits until every heartbeat confirms it. Throws std::runtime_error
  // naming the drive and its reported error when it refuses (an error in two
  // heartbeats after the request: the first may predate Clear_Errors), or
  // naming what it waited for on a timeout.
  void arm(double timeout_s);

  // True once if a Sim_Sync arrived while arm() was still reading the bus:
  // in lockstep that first tick must not be lost.
  bool take_sync_seen_during_setup() noexcept {
    const bool seen = sync_seen_during_setup_;
    sync_seen_during_setup_ = false;
    return seen;
  }

 private:
  int joint_of_node(uint8_t node_id) const noexcept;
  void send(const io::CanFrame& frame) noexcept;
  // Reads and consumes frames until `done()` or the timeout; throws on timeout.
  template <typename Done>
  void pump_until(Done done, double timeout_s, const std::string& what);

  io::CanBus& bus_;
  std::array<DriveConfig, N> drives_;
  std::array<int8_t, can::kMaxNodeId + 1> joint_by_node_{};
  JointFeedback<N> feedback_;
  std::array<can::ErrorStatus, N> error_status_{};
  std::array<bool, N> seen_encoder_{};
  std::array<bool, N> seen_heartbeat_{};
  std::array<uint32_t, N> heartbeats_{};  // per drive, since construction
  DriveCounters counters_;
  uint32_t last_sync_step_ = 0;
  bool sync_seen_during_setup_ = false;
};

}  // namespace armloop::app
