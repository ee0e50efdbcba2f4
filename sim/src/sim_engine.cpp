#include "armloop/sim/sim_engine.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>

namespace armloop::sim {
namespace {

using can::MessageKind;

constexpr int64_t kNsPerS = 1'000'000'000;
// Before the run, encoder estimates go out at this wall rate so the host can
// read the start pose.
constexpr int64_t kSetupEncoderPeriodNs = kNsPerS / 100;
// Longest single wait on the bus, so stop requests are seen promptly.
constexpr int64_t kMaxWaitNs = 50'000'000;

int64_t monotonic_ns() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * kNsPerS + ts.tv_nsec;
}

void sleep_until_ns(int64_t deadline_ns) noexcept {
  timespec ts;
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  // A signal ends the sleep early (EINTR); the loop then sees `stop`.
  clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
}

double seconds(int64_t ns) { return static_cast<double>(ns) / kNsPerS; }

// Kinds only a host sends; the sim's own frames looped back by the bus are
// never one of them, so they cannot keep --idle-exit from firing.
bool from_host(MessageKind kind) noexcept {
  switch (kind) {
    case MessageKind::kSetAxisState:
    case MessageKind::kSetControllerMode:
    case MessageKind::kSetInputTorque:
    case MessageKind::kEstop:
    case MessageKind::kClearErrors:
    case MessageKind::kRequest:
      return true;
    default:
      return false;
  }
}

std::array<OdriveAxis, kJoints> make_axes(const SimOptions& o) {
  return {OdriveAxis(o.drives[0]), OdriveAxis(o.drives[1])};
}

const SimOptions& validated(const SimOptions& o) {
  o.validate();
  return o;
}

}  // namespace

SimEngine::SimEngine(const SimOptions& options, io::CanBus& bus)
    : options_(validated(options)), bus_(bus), arm_(options_.arm), axes_(make_axes(options_)) {
  arm_.set_state(options_.q0, options_.dq0);
  if (!options_.truth_csv_path.empty()) csv_ = std::make_unique<TruthCsv>(options_.truth_csv_path);
  if (options_.truth_decimation > 0 && !options_.lcm_url.empty()) {
    publisher_ = TruthPublisher::open(options_.lcm_url);
  }
  stats_.clock = options_.clock;
}

SimEngine::~SimEngine() = default;

SimStats SimEngine::run(const std::atomic<bool>& stop) {
  const int64_t start_ns = monotonic_ns();
  last_host_frame_ns_ = start_ns;
  const bool armed = wait_until_armed(stop);
  const int64_t run_start_ns = monotonic_ns();
  if (armed) {
    if (options_.clock == ClockMode::kLockstep) {
      run_lockstep(stop);
    } else {
      run_realtime(stop);
    }
  }
  const int64_t end_ns = monotonic_ns();
  if (csv_) csv_->close();

  stats_.sim_time_s = arm_.time();
  stats_.wall_time_s = seconds(end_ns - start_ns);
  stats_.run_wall_time_s = seconds(end_ns - run_start_ns);
  stats_.realtime_factor = stats_.run_wall_time_s > 0.0 ? stats_.sim_time_s / stats_.run_wall_time_s : 0.0;
  stats_.frames.outbox_overflow = outbox_.overflowed;
  stats_.bus = bus_.counters();
  for (int j = 0; j < kJoints; ++j) {
    const OdriveAxis& a = axes_[j];
    stats_.axes[j] = {a.config().node_id, a.state(), a.active_errors(), a.disarm_reason(), a.counters()};
  }
  return stats_;
}

bool SimEngine::wait_until_armed(const std::atomic<bool>& stop) {
  const int64_t heartbeat_period_ns = static_cast<int64_t>(kNsPerS / options_.heartbeat_rate_hz);
  int64_t next_heartbeat_ns = monotonic_ns();
  int64_t next_encoder_ns = next_heartbeat_ns;
  for (;;) {
    drain(arm_.time());
    if (std::all_of(axes_.begin(), axes_.end(), [](const OdriveAxis& a) { return a.armed_once(); })) {
      return true;
    }
    if (should_end(stop)) return false;
    const int64_t now = monotonic_ns();
    const bool heartbeat_due = now >= next_heartbeat_ns;
    const bool encoder_due = now >= next_encoder_ns;
    if (heartbeat_due) next_heartbeat_ns = now + heartbeat_period_ns;
    if (encoder_due) next_encoder_ns = now + kSetupEncoderPeriodNs;
    send_measurements(encoder_due, heartbeat_due);
    const int64_t wait_ns = std::min({next_heartbeat_ns, next_encoder_ns, now + kMaxWaitNs}) - now;
    bus_.wait_readable(std::chrono::nanoseconds(std::max<int64_t>(wait_ns, 0)));
  }
}

void SimEngine::run_lockstep(const std::atomic<bool>& stop) {
  const int64_t encoder_every = options_.steps_per_encoder();
  const int64_t heartbeat_every = options_.steps_per_heartbeat();
  io::CanFrame frame;
  const int64_t start_ns = monotonic_ns();
  const double wall_ns_per_step =
      options_.max_speed > 0.0 ? kNsPerS * options_.control_dt() / options_.max_speed : 0.0;
  for (int64_t k = 0;; ++k) {
    if (k >= options_.max_steps()) {
      stats_.end_reason = EndReason::kDuration;
      return;
    }
    if (wall_ns_per_step > 0.0) {
      const int64_t not_before_ns = start_ns + static_cast<int64_t>(wall_ns_per_step * static_cast<double>(k));
      if (monotonic_ns() < not_before_ns) sleep_until_ns(not_before_ns);
    }
    const double t = arm_.time();
    apply_due_injections(t);
    send_measurements(k % encoder_every == 0, k % heartbeat_every == 0);
    torque_since_sync_.fill(false);
    // Sim_Sync carries the low 32 bits of k: enough for 49 days at 1 kHz.
    send(can::encode(can::SimSync{static_cast<uint32_t>(k)}));
    while (!std::all_of(torque_since_sync_.begin(), torque_since_sync_.end(), [](bool b) { return b; })) {
      if (should_end(stop)) return;
      const io::ReceiveStatus status = bus_.receive(frame);
      if (status == io::ReceiveStatus::kFrame) {
        service(frame, t);
      } else {
        if (status == io::ReceiveStatus::kIoError) ++stats_.frames.rx_io_errors;
        bus_.wait_readable(std::chrono::nanoseconds(kMaxWaitNs));
      }
    }
    if (should_end(stop)) return;
    integrate(k, 1, [](int) {});
  }
}

void SimEngine::run_realtime(const std::atomic<bool>& stop) {
  const int64_t encoder_every = options_.steps_per_encoder();
  const int64_t heartbeat_every = options_.steps_per_heartbeat();
  const int substeps = arm_.substeps_for(options_.control_dt());
  const int64_t substep_ns = static_cast<int64_t>(kNsPerS * options_.control_dt() / substeps);
  int64_t deadline_ns = monotonic_ns();
  // A real drive applies a new torque setpoint at its next current-loop
  // cycle, not at the host's next period: so the bus is drained before every
  // physics substep, and a command acts within one substep of arriving.
  auto wait_and_drain = [&](int) {
    deadline_ns += substep_ns;
    const int64_t now = monotonic_ns();
    if (now > deadline_ns) {
      ++stats_.deadline_misses;
      // More than a period behind: start a fresh schedule instead of
      // bursting steps to catch up (simulated time then lags wall time).
      if (now - deadline_ns > substep_ns * substeps) deadline_ns = now;
    } else {
      sleep_until_ns(deadline_ns);
    }
    drain(arm_.time());
  };
  for (int64_t k = 0;; ++k) {
    if (k >= options_.max_steps()) {
      stats_.end_reason = EndReason::kDuration;
      return;
    }
    apply_due_injections(arm_.time());
    send_measurements(k % encoder_every == 0, k % heartbeat_every == 0);
    if (should_end(stop)) return;
    integrate(k, substeps, wait_and_drain);
  }
}

bool SimEngine::should_end(const std::atomic<bool>& stop) noexcept {
  if (stop.load(std::memory_order_relaxed)) {
    stats_.end_reason = EndReason::kStopRequested;
  } else if (host_ended()) {
    stats_.end_reason = EndReason::kHostIdle;
  } else if (idle_expired()) {
    stats_.end_reason = EndReason::kIdleExit;
  } else {
    return false;
  }
  return true;
}

bool SimEngine::host_ended() const noexcept {
  // Axes an e-stop, a fault or the watchdog disarmed keep the run going: the
  // arm falls, the host keeps ticking, until it sets every axis IDLE itself.
  return std::all_of(axes_.begin(), axes_.end(), [](const OdriveAxis& a) {
    return a.armed_once() && a.state() == can::AxisState::kIdle && a.idle_requested();
  });
}

bool SimEngine::idle_expired() const noexcept {
  if (options_.idle_exit_s <= 0.0) return false;
  return seconds(monotonic_ns() - last_host_frame_ns_) > options_.idle_exit_s;
}

void SimEngine::service(const io::CanFrame& frame, double now_s) noexcept {
  can::Message msg;
  const can::DecodeStatus status = can::decode(frame, msg);
  if (status != can::DecodeStatus::kOk) {
    ++stats_.frames.rx_rejected[static_cast<size_t>(status)];
    return;
  }
  ++stats_.frames.rx[static_cast<size_t>(msg.kind)];
  if (from_host(msg.kind)) last_host_frame_ns_ = monotonic_ns();
  for (int j = 0; j < kJoints; ++j) {
    if (axes_[j].handle(msg, now_s, outbox_) && msg.kind == MessageKind::kSetInputTorque) {
      torque_since_sync_[j] = true;
    }
  }
  flush(outbox_);
}

void SimEngine::drain(double now_s) noexcept {
  io::CanFrame frame;
  for (;;) {
    const io::ReceiveStatus status = bus_.receive(frame);
    if (status == io::ReceiveStatus::kFrame) {
      service(frame, now_s);
    } else {
      if (status == io::ReceiveStatus::kIoError) ++stats_.frames.rx_io_errors;
      return;
    }
  }
}

void SimEngine::send(const io::CanFrame& frame) noexcept {
  can::Message msg;
  if (can::decode(frame, msg) == can::DecodeStatus::kOk) {
    ++stats_.frames.tx[static_cast<size_t>(msg.kind)];
  } else {
    ++stats_.frames.tx_malformed;
  }
  if (bus_.send(frame) != io::SendStatus::kOk) ++stats_.frames.tx_failed;
}

void SimEngine::flush(FrameOutbox& out) noexcept {
  for (int i = 0; i < out.count; ++i) send(out.frames[i]);
  out.clear();
}

void SimEngine::send_measurements(bool encoder, bool heartbeat) noexcept {
  const TwoLinkState& s = arm_.state();
  for (int j = 0; j < kJoints; ++j) {
    OdriveAxis& axis = axes_[j];
    axis.set_measured(s.q(j), s.dq(j));
    if (encoder) axis.emit_encoder_estimates(outbox_);
    if (heartbeat) axis.emit_heartbeat(outbox_);
  }
  flush(outbox_);
}

void SimEngine::apply_due_injections(double now_s) noexcept {
  const auto& list = options_.injections;
  // Within 1 ns counts as due: t accumulates rounding over many steps.
  for (; next_injection_ < list.size() && list[next_injection_].time_s <= now_s + 1e-9; ++next_injection_) {
    const Injection& inj = list[next_injection_];
    switch (inj.kind) {
      case InjectionKind::kSilence:
        axes_[inj.joint].set_silenced(true);
        break;
      case InjectionKind::kNanPosition:
        axes_[inj.joint].corrupt_next_encoder_positions(inj.count);
        break;
      case InjectionKind::kAxisError:
        axes_[inj.joint].inject_error(can::axis_error::kDrvFault, outbox_);
        flush(outbox_);
        break;
      case InjectionKind::kMalformedBurst:
        for (const io::CanFrame& f : malformed_burst(axes_[0].config().node_id)) send(f);
        break;
    }
  }
}

template <typename BeforeSubstep>
void SimEngine::integrate(int64_t k, int substeps, BeforeSubstep before_substep) noexcept {
  TruthSample row;
  row.step = k;
  row.t_s = arm_.time();
  row.q = arm_.state().q;
  row.dq = arm_.state().dq;
  StepTorques mean;
  const double dt = options_.control_dt() / substeps;
  for (int s = 0; s < substeps; ++s) {
    before_substep(s);
    Vec2 tau;
    for (int j = 0; j < kJoints; ++j) tau(j) = axes_[j].applied_joint_torque_nm();
    // Always steps: control_dt is validated and the drives only hold finite torques.
    arm_.step(tau, dt);
    const StepTorques& last = arm_.last_step_torques();
    mean.applied += last.applied / substeps;
    mean.friction += last.friction / substeps;
    mean.disturbance += last.disturbance / substeps;
    for (OdriveAxis& axis : axes_) axis.update(arm_.time(), outbox_);
    flush(outbox_);
  }
  ++stats_.steps;

  row.torques = mean;
  for (int j = 0; j < kJoints; ++j) {
    row.axis_state[j] = static_cast<uint8_t>(axes_[j].state());
    row.axis_error[j] = axes_[j].active_errors();
  }
  if (csv_) csv_->write(row);
  if (publisher_ && (k + 1) % options_.truth_decimation == 0) {
    TruthSample after = row;
    after.step = k + 1;
    after.t_s = arm_.time();
    after.q = arm_.state().q;
    after.dq = arm_.state().dq;
    if (publisher_->publish(after)) ++stats_.truth_published;
  }
}

}  // namespace armloop::sim
