#include "armloop/app/control_loop.hpp"

#include <time.h>

#include <cerrno>
#include <chrono>

#include "armloop/app/rt_clock.hpp"
#include "armloop/core/twolink_model.hpp"

namespace armloop::app {

template <int N, class Model>
ControlLoop<N, Model>::ControlLoop(const LoopConfig& config,
                                   const ControllerParams<N, Model>& params,
                                   ControllerWorkspace<N>& workspace, DriveBank<N>& drives,
                                   io::CanBus& bus, OperatorMailbox& mailbox,
                                   SpscQueue<TelemetryRecord<N>>& telemetry)
    : config_(config),
      params_(params),
      ws_(workspace),
      drives_(drives),
      bus_(bus),
      mailbox_(mailbox),
      telemetry_(telemetry) {}

template <int N, class Model>
void ControlLoop<N, Model>::drain_bus() noexcept {
  io::CanFrame frame;
  while (bus_.receive(frame) == io::ReceiveStatus::kFrame) drives_.consume(frame);
}

template <int N, class Model>
bool ControlLoop<N, Model>::drain_until_sync(int64_t timeout_ns) noexcept {
  const int64_t deadline = monotonic_ns() + timeout_ns;
  io::CanFrame frame;
  lockstep_rx_ns_ = 0;
  for (;;) {
    // Only the time spent reading and decoding counts as the tick's receive
    // section; waiting for the simulator's next frame is not compute.
    int64_t t0 = monotonic_ns();
    while (bus_.receive(frame) == io::ReceiveStatus::kFrame) {
      const bool sync = drives_.consume(frame);
      const int64_t t1 = monotonic_ns();
      lockstep_rx_ns_ += t1 - t0;
      t0 = t1;
      if (sync) return true;
    }
    lockstep_rx_ns_ += monotonic_ns() - t0;
    const int64_t left = deadline - monotonic_ns();
    if (left <= 0) return false;
    bus_.wait_readable(std::chrono::nanoseconds(left));
  }
}

template <int N, class Model>
void ControlLoop<N, Model>::control_and_send(int64_t tick_start_ns, int64_t rx_end_ns) noexcept {
  const OperatorRequest request = mailbox_.take();
  const JointFeedback<N>& feedback = drives_.feedback();
  if (config_.nn_timer != nullptr) *config_.nn_timer = NetStepTimer{};
  control_step(params_, ws_, feedback, request, out_);
  const int64_t control_end_ns = monotonic_ns();
  uint32_t nn_ns = 0;
  if (config_.nn_timer != nullptr && config_.nn_timer->stepped) {
    nn_ns = config_.nn_timer->step_ns;
    stats_.nn_step.add(nn_ns);
    stats_.nn_total_ns += nn_ns;
  }

  // Last line of defence at the bus edge: the core guarantees finite torque,
  // but nothing non-finite may ever reach a drive whatever happens above.
  if (!all_finite(out_.tau)) {
    out_.tau.setZero();
    ++stats_.output_guard_trips;
  }
  if (out_.send_estop) drives_.send_estop();
  drives_.send_torques(out_.tau);
  for (int j = 0; j < N; ++j) {
    // Ask once per episode for the detail of a drive error (arrives via RTR reply).
    if (feedback.axis_error[j] != 0 && !error_detail_requested_[j]) {
      drives_.request_error_status(j);
      error_detail_requested_[j] = true;
    } else if (feedback.axis_error[j] == 0) {
      error_detail_requested_[j] = false;
    }
  }
  const int64_t tx_end_ns = monotonic_ns();
  record(tick_start_ns, static_cast<uint32_t>(rx_end_ns - tick_start_ns),
         static_cast<uint32_t>(control_end_ns - rx_end_ns),
         static_cast<uint32_t>(tx_end_ns - control_end_ns), nn_ns);
}

template <int N, class Model>
void ControlLoop<N, Model>::record(int64_t tick_start_ns, uint32_t rx_ns, uint32_t control_ns,
                                   uint32_t tx_ns, uint32_t nn_ns) noexcept {
  TelemetryRecord<N> r;
  r.tick = tick_;
  r.monotonic_ns = tick_start_ns;
  r.sync_step = drives_.last_sync_step();
  r.t_s = out_.t_s;
  const JointFeedback<N>& fb = drives_.feedback();
  for (int j = 0; j < N; ++j) {
    r.q[j] = fb.q(j);
    r.dq[j] = fb.dq(j);
    r.q_desired[j] = out_.q_desired(j);
    r.dq_desired[j] = out_.dq_desired(j);
    r.tau[j] = out_.tau(j);
    r.sliding[j] = out_.sliding(j);
    r.tau_nn[j] = out_.tau_nn(j);
    if (out_.saturated[j]) r.saturated_mask = static_cast<uint8_t>(r.saturated_mask | (1u << j));
  }
  r.faults = out_.faults;
  r.warnings = out_.warnings;
  r.nn_fallback = out_.nn_fallback ? 1 : 0;
  r.mode = static_cast<int8_t>(out_.mode);
  r.controller = static_cast<int8_t>(out_.controller);
  r.rx_ns = rx_ns;
  r.control_ns = control_ns;
  r.tx_ns = tx_ns;
  r.nn_ns = nn_ns;
  r.compute_ns = rx_ns + control_ns + tx_ns;
  r.deadline_misses = stats_.deadline_misses;
  const DriveCounters& dc = drives_.counters();
  r.rx_bad = bus_.counters().rx_malformed + dc.bad_frames;
  if (r.compute_ns > stats_.max_compute_ns) stats_.max_compute_ns = r.compute_ns;
  telemetry_.push(r);
}

template <int N, class Model>
LoopStats ControlLoop<N, Model>::run(bool first_sync_pending) {
  const int64_t wall_start = monotonic_ns();
  LoopStats stats =
      config_.clock == ClockMode::kRealtime ? run_realtime() : run_lockstep(first_sync_pending);
  stats.wall_s = static_cast<double>(monotonic_ns() - wall_start) * 1e-9;
  return stats;
}

template <int N, class Model>
LoopStats ControlLoop<N, Model>::run_realtime() {
  const int64_t period_ns = static_cast<int64_t>(1e9 / config_.rate_hz + 0.5);
  int64_t deadline = monotonic_ns() + period_ns;
  for (tick_ = 0; tick_ < config_.ticks && !stop_requested(); ++tick_) {
    sleep_until_ns(deadline);
    const int64_t start = monotonic_ns();
    drives_.begin_tick();
    drain_bus();
    control_and_send(start, monotonic_ns());
    deadline += period_ns;
    const int64_t now = monotonic_ns();
    if (now > deadline) {
      // This tick overran into the next period(s): count them and skip
      // ahead instead of firing late ticks back to back.
      const int64_t missed = (now - deadline) / period_ns + 1;
      stats_.deadline_misses += missed;
      deadline += missed * period_ns;
    }
  }
  stats_.ticks = tick_;
  return stats_;
}

template <int N, class Model>
LoopStats ControlLoop<N, Model>::run_lockstep(bool first_sync_pending) {
  const int64_t timeout_ns = static_cast<int64_t>(config_.lockstep_timeout_s * 1e9);
  for (tick_ = 0; tick_ < config_.ticks && !stop_requested(); ++tick_) {
    drives_.begin_tick();
    if (!(tick_ == 0 && first_sync_pending)) {
      if (!bus_.wait_readable(std::chrono::nanoseconds(timeout_ns))) {
        ++stats_.lockstep_timeouts;
        stats_.ended_by_timeout = true;
        break;
      }
    }
    if (!(tick_ == 0 && first_sync_pending) && !drain_until_sync(timeout_ns)) {
      ++stats_.lockstep_timeouts;
      stats_.ended_by_timeout = true;
      break;
    }
    const int64_t rx_end = monotonic_ns();
    control_and_send(rx_end - lockstep_rx_ns_, rx_end);
  }
  stats_.ticks = tick_;
  return stats_;
}

template class ControlLoop<2, TwoLinkModel>;

}  // namespace armloop::app
