// The fixed-rate loop around control_step().
//
//   realtime: CLOCK_MONOTONIC with absolute deadlines (clock_nanosleep
//             TIMER_ABSTIME); each period: drain the bus, step, send. A tick
//             that ends after the next deadline is a deadline miss; missed
//             periods are skipped, never bunched up.
//   lockstep: the tick is driven by the bus: the simulator sends every
//             drive's encoder estimate then a Sim_Sync frame, and the loop
//             ticks once per Sim_Sync. Deterministic and faster than real time.
//
// Real-time rules for tick(): no allocation, no locks, no logging, no
// exceptions; system calls only for bus I/O and clock reads. Problems end up
// as latched fault bits (core) or counters (here). Telemetry leaves through
// the SpscQueue; a full queue drops records, it never blocks the loop.
#pragma once

#include <array>
#include <csignal>
#include <cstdint>

#include "armloop/app/drive_bank.hpp"
#include "armloop/app/duration_histogram.hpp"
#include "armloop/app/operator_mailbox.hpp"
#include "armloop/app/spsc_queue.hpp"
#include "armloop/app/telemetry.hpp"
#include "armloop/app/timed_net.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/io/can_bus.hpp"
#include "armloop/util/clock_mode.hpp"

namespace armloop::app {

using util::ClockMode;

struct LoopConfig {
  ClockMode clock = ClockMode::kLockstep;
  double rate_hz = 1000.0;
  int64_t ticks = 10000;              // run length (duration * rate)
  double lockstep_timeout_s = 2.0;    // no Sim_Sync for this long: the sim is gone
  // Set asynchronously (SIGINT/SIGTERM) to end the run early; read once per tick.
  const volatile std::sig_atomic_t* stop_requested = nullptr;
  // Written by the TimedNet wrappers of the workspace's nets; null: no nets.
  NetStepTimer* nn_timer = nullptr;
};

struct LoopStats {
  int64_t ticks = 0;
  int64_t deadline_misses = 0;
  int64_t lockstep_timeouts = 0;
  uint64_t output_guard_trips = 0;    // non-finite torque caught at the bus edge
  int64_t max_compute_ns = 0;
  // The learned net's step time over the ticks on which one stepped
  // (count, max and quantiles; nn_total_ns for the mean).
  DurationHistogram nn_step;
  int64_t nn_total_ns = 0;
  double wall_s = 0.0;
  bool ended_by_timeout = false;
  bool ended_by_signal = false;
};

template <int N, class Model>
class ControlLoop {
 public:
  ControlLoop(const LoopConfig& config, const ControllerParams<N, Model>& params,
              ControllerWorkspace<N>& workspace, DriveBank<N>& drives, io::CanBus& bus,
              OperatorMailbox& mailbox, SpscQueue<TelemetryRecord<N>>& telemetry);

  // Runs config.ticks ticks (or until the lockstep clock stops) and returns
  // the statistics. `first_sync_pending`: a Sim_Sync was already consumed
  // during set-up, so the first lockstep tick runs without waiting.
  LoopStats run(bool first_sync_pending);

  // One tick after the bus has been read (exposed for the no-allocation test).
  void control_and_send(int64_t tick_start_ns, int64_t rx_end_ns) noexcept;
  // Realtime receive: consumes everything the bus has right now.
  void drain_bus() noexcept;
  // Lockstep receive: consumes frames until a Sim_Sync (true) or the timeout
  // (false); the time spent reading and decoding (not waiting) is the tick's
  // receive section.
  bool drain_until_sync(int64_t timeout_ns) noexcept;

 private:
  LoopStats run_realtime();
  LoopStats run_lockstep(bool first_sync_pending);
  void record(int64_t tick_start_ns, uint32_t rx_ns, uint32_t control_ns, uint32_t tx_ns,
              uint32_t nn_ns) noexcept;
  bool stop_requested() noexcept {
    if (config_.stop_requested == nullptr || *config_.stop_requested == 0) return false;
    stats_.ended_by_signal = true;
    return true;
  }

  LoopConfig config_;
  const ControllerParams<N, Model>& params_;
  ControllerWorkspace<N>& ws_;
  DriveBank<N>& drives_;
  io::CanBus& bus_;
  OperatorMailbox& mailbox_;
  SpscQueue<TelemetryRecord<N>>& telemetry_;
  ControlOutput<N> out_;
  LoopStats stats_;
  int64_t tick_ = 0;
  int64_t lockstep_rx_ns_ = 0;  // receive + decode time of this step's frames
  std::array<bool, N> error_detail_requested_{};
};

}  // namespace armloop::app
