// The simulator run: the ODE arm, one emulated ODrive per joint, the bus,
// and the clock that ties them together. main() only parses flags, opens the
// bus and calls run(); tests embed the engine the same way.
//
// A run has two phases.
//   1. Until every axis has been armed (CLOSED_LOOP_CONTROL) once, the arm is
//      held at q0 (as brakes would) and the bus is served in wall time:
//      heartbeats at their rate, encoder estimates at 100 Hz, commands and
//      requests answered as they come.
//   2. The simulated run, step k = 0, 1, ...:
//      - lockstep: send the due encoder estimates and heartbeats, then
//        Sim_Sync{k}; wait until every axis got a Set_Input_Torque; integrate
//        one control period with the held torques. Time only advances with
//        the host's commands, so the run is deterministic (and the drives'
//        watchdog cannot fire; that is expected).
//      - realtime: a fixed-rate loop on CLOCK_MONOTONIC at the physics
//        substep rate: send what is due each control period, and before every
//        substep sleep to its deadline (clock_nanosleep, TIMER_ABSTIME) and
//        drain the bus, so a torque command acts within one substep of
//        arriving, as on a drive whose current loop outpaces the host. No Sim_Sync.
// It ends at --duration, when every axis was armed and the host has set each
// one IDLE again (how a host ends a run; axes an e-stop, fault or watchdog
// disarmed do not end it), after --idle-exit wall seconds without a host
// frame, or when `stop` is set (SIGINT/SIGTERM).
//
// Threading: construct and run on the same thread (ODE's per-thread data).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>

#include "armloop/io/can_bus.hpp"
#include "armloop/sim/odrive_axis.hpp"
#include "armloop/sim/sim_options.hpp"
#include "armloop/sim/sim_stats.hpp"
#include "armloop/sim/truth_csv.hpp"
#include "armloop/sim/truth_publisher.hpp"
#include "armloop/sim/twolink_ode.hpp"

namespace armloop::sim {

class SimEngine {
 public:
  // Set-up: validates the options, builds the arm and the drives, opens the
  // truth CSV and LCM. Throws std::invalid_argument / std::runtime_error.
  SimEngine(const SimOptions& options, io::CanBus& bus);
  ~SimEngine();
  SimEngine(const SimEngine&) = delete;
  SimEngine& operator=(const SimEngine&) = delete;

  // Runs both phases to an end condition, closes the truth CSV and returns
  // the counters. Call once.
  SimStats run(const std::atomic<bool>& stop);

 private:
  // Phase 1; returns false when the run ended before every axis armed.
  bool wait_until_armed(const std::atomic<bool>& stop);
  void run_lockstep(const std::atomic<bool>& stop);
  void run_realtime(const std::atomic<bool>& stop);

  // The end conditions every loop checks; sets stats_.end_reason.
  bool should_end(const std::atomic<bool>& stop) noexcept;
  bool host_ended() const noexcept;
  bool idle_expired() const noexcept;

  // Bus side (real-time rules: noexcept, no allocation).
  void service(const io::CanFrame& frame, double now_s) noexcept;
  void drain(double now_s) noexcept;
  void send(const io::CanFrame& frame) noexcept;
  void flush(FrameOutbox& out) noexcept;
  void send_measurements(bool encoder, bool heartbeat) noexcept;

  void apply_due_injections(double now_s) noexcept;
  // One control period in `substeps` equal ODE steps with the torques the
  // drives apply at each; before_substep(s) runs before substep s (realtime:
  // wait for its deadline and drain the bus). Records one truth row.
  template <typename BeforeSubstep>
  void integrate(int64_t k, int substeps, BeforeSubstep before_substep) noexcept;

  SimOptions options_;
  io::CanBus& bus_;
  TwoLinkOde arm_;
  std::array<OdriveAxis, kJoints> axes_;
  std::unique_ptr<TruthCsv> csv_;
  std::unique_ptr<TruthPublisher> publisher_;
  FrameOutbox outbox_;
  SimStats stats_;
  size_t next_injection_ = 0;
  std::array<bool, kJoints> torque_since_sync_{};
  int64_t last_host_frame_ns_ = 0;  // CLOCK_MONOTONIC
};

}  // namespace armloop::sim
