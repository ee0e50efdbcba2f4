#include "armloop/app/publisher.hpp"

#include <time.h>

#include <cerrno>
#include <cstring>
#include <lcm/lcm-cpp.hpp>
#include <stdexcept>
#include <vector>

#include "armloop/core/controller.hpp"
#include "armloop/core/faults.hpp"
#include "armloop/core/warnings.hpp"
#include "armloop_msgs/arm_status_t.hpp"
#include "armloop_msgs/estop_t.hpp"
#include "armloop_msgs/operator_command_t.hpp"

namespace armloop::app {

// The wire constants and the core's enums are one set of numbers, kept in
// two places so the core needs no LCM; the compiler holds them together.
using Status = armloop_msgs::arm_status_t;
static_assert(Status::FAULT_ENCODER_STALE == fault::kEncoderStale);
static_assert(Status::FAULT_HEARTBEAT_LOST == fault::kHeartbeatLost);
static_assert(Status::FAULT_DRIVE_ERROR == fault::kDriveError);
static_assert(Status::FAULT_DRIVE_NOT_ARMED == fault::kDriveNotArmed);
static_assert(Status::FAULT_NONFINITE_STATE == fault::kNonfiniteState);
static_assert(Status::FAULT_NONFINITE_OUTPUT == fault::kNonfiniteOutput);
static_assert(Status::FAULT_ESTOP == fault::kEstop);
static_assert(Status::FAULT_TRACKING_LIMIT == fault::kTrackingLimit);
static_assert(Status::MODE_IDLE == static_cast<int8_t>(LoopMode::kIdle));
static_assert(Status::MODE_HOLD == static_cast<int8_t>(LoopMode::kHold));
static_assert(Status::MODE_TRACK == static_cast<int8_t>(LoopMode::kTrack));
static_assert(Status::MODE_FAULT == static_cast<int8_t>(LoopMode::kFault));
static_assert(Status::CONTROLLER_NONE == static_cast<int8_t>(ControllerKind::kNone));
static_assert(Status::CONTROLLER_ASMC == static_cast<int8_t>(ControllerKind::kAsmc));
static_assert(Status::CONTROLLER_LSTM == static_cast<int8_t>(ControllerKind::kLstm));
static_assert(Status::CONTROLLER_GRU == static_cast<int8_t>(ControllerKind::kGru));
static_assert(Status::CONTROLLER_LSTM_ASMC == static_cast<int8_t>(ControllerKind::kLstmAsmc));
static_assert(Status::CONTROLLER_GRU_ASMC == static_cast<int8_t>(ControllerKind::kGruAsmc));
static_assert(Status::WARN_NN_FALLBACK == warning::kNnFallback);
static_assert(Status::WARN_REFERENCE_HELD == warning::kReferenceHeld);

namespace {

int64_t clock_ns(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

template <size_t N>
std::vector<double> to_vector(const std::array<double, N>& a) {
  return std::vector<double>(a.begin(), a.end());
}

}  // namespace

template <int N>
Publisher<N>::Publisher(const PublisherConfig& config, SpscQueue<TelemetryRecord<N>>& queue,
                        OperatorMailbox& mailbox)
    : config_(config), queue_(queue), mailbox_(mailbox) {
  lcm_ = std::make_unique<lcm::LCM>(config_.lcm_url);
  if (!lcm_->good()) {
    throw std::runtime_error("LCM: cannot open '" + config_.lcm_url +
                             "' (is there a multicast route? see docs/conventions.md)");
  }
  // subscribeFunction, not the member-function form: the latter trips
  // GCC 12's UBSan inside lcm-cpp on the first message.
  lcm_->subscribeFunction(
      kCommandChannel,
      +[](const lcm::ReceiveBuffer* rbuf, const std::string& channel, Publisher* self) {
        self->on_command(rbuf, channel);
      },
      this);
  lcm_->subscribeFunction(
      kEstopChannel,
      +[](const lcm::ReceiveBuffer* rbuf, const std::string& channel, Publisher* self) {
        self->on_estop(rbuf, channel);
      },
      this);
  if (!config_.trace_csv.empty()) {
    trace_ = std::fopen(config_.trace_csv.c_str(), "w");
    if (trace_ == nullptr) {
      throw std::runtime_error("trace: cannot write '" + config_.trace_csv +
                               "': " + std::strerror(errno));
    }
    std::fputs("tick,sync_step,t", trace_);
    // Units: rad, rad/s, N m (tau: sent; tau_nn: the net's output), us.
    const char* vectors[] = {"q", "dq", "qd", "dqd", "tau", "s", "tau_nn"};
    for (const char* v : vectors) {
      for (int j = 1; j <= N; ++j) std::fprintf(trace_, ",%s%d", v, j);
    }
    std::fputs(",faults,warnings,nn_fallback,mode,controller,saturated,rx_us,control_us,nn_us,"
               "tx_us,compute_us,deadline_misses,rx_bad\n",
               trace_);
  }
  realtime_minus_monotonic_ns_ = clock_ns(CLOCK_REALTIME) - clock_ns(CLOCK_MONOTONIC);
}

template <int N>
Publisher<N>::~Publisher() {
  stop();
  if (trace_ != nullptr) std::fclose(trace_);
}

template <int N>
void Publisher<N>::start() {
  running_.store(true);
  thread_ = std::thread([this] { run(); });
}

template <int N>
void Publisher<N>::stop() {
  if (!thread_.joinable()) return;
  running_.store(false);
  thread_.join();
  drain();
  if (trace_ != nullptr) std::fflush(trace_);
}

template <int N>
void Publisher<N>::run() {
  while (running_.load(std::memory_order_relaxed)) {
    lcm_->handleTimeout(1);
    drain();
  }
}

template <int N>
void Publisher<N>::drain() {
  TelemetryRecord<N> r;
  while (queue_.pop(r)) {
    if (trace_ != nullptr) write_trace(r);
    if (config_.status_decimation > 0 && r.tick % config_.status_decimation == 0) {
      publish_status(r);
    }
  }
}

template <int N>
void Publisher<N>::write_trace(const TelemetryRecord<N>& r) {
  std::fprintf(trace_, "%lld,%u,%.6f", static_cast<long long>(r.tick), r.sync_step, r.t_s);
  for (const auto* v : {&r.q, &r.dq, &r.q_desired, &r.dq_desired, &r.tau, &r.sliding, &r.tau_nn}) {
    for (int j = 0; j < N; ++j) std::fprintf(trace_, ",%.9g", (*v)[j]);
  }
  std::fprintf(trace_, ",%u,%u,%u,%d,%d,%u,%.3f,%.3f,%.3f,%.3f,%.3f,%lld,%llu\n", r.faults,
               r.warnings, r.nn_fallback, r.mode, r.controller, r.saturated_mask, r.rx_ns * 1e-3,
               r.control_ns * 1e-3, r.nn_ns * 1e-3, r.tx_ns * 1e-3, r.compute_ns * 1e-3,
               static_cast<long long>(r.deadline_misses), static_cast<unsigned long long>(r.rx_bad));
  counters_.records_written.fetch_add(1, std::memory_order_relaxed);
}

template <int N>
void Publisher<N>::publish_status(const TelemetryRecord<N>& r) {
  armloop_msgs::arm_status_t msg;
  msg.utime = (r.monotonic_ns + realtime_minus_monotonic_ns_) / 1000;
  msg.tick = r.tick;
  msg.t_s = r.t_s;
  msg.num_joints = N;
  msg.q = to_vector(r.q);
  msg.dq = to_vector(r.dq);
  msg.q_desired = to_vector(r.q_desired);
  msg.dq_desired = to_vector(r.dq_desired);
  msg.tau_command = to_vector(r.tau);
  msg.sliding = to_vector(r.sliding);
  msg.tau_nn = to_vector(r.tau_nn);
  msg.mode = r.mode;
  msg.controller = r.controller;
  msg.faults = static_cast<int32_t>(r.faults);
  msg.warnings = static_cast<int32_t>(r.warnings);
  msg.tick_compute_us = static_cast<float>(r.compute_ns * 1e-3);
  msg.deadline_misses = r.deadline_misses;
  msg.rx_malformed = static_cast<int64_t>(r.rx_bad);
  msg.telemetry_dropped = static_cast<int64_t>(queue_.dropped());
  lcm_->publish(kStatusChannel, &msg);
  counters_.status_published.fetch_add(1, std::memory_order_relaxed);
}

template <int N>
void Publisher<N>::on_command(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  armloop_msgs::operator_command_t msg;
  if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    counters_.bad_messages.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  using Cmd = armloop_msgs::operator_command_t;
  switch (msg.command) {
    case Cmd::CMD_START: mailbox_.post_start(); break;
    case Cmd::CMD_STOP: mailbox_.post_stop(); break;
    case Cmd::CMD_CLEAR_FAULTS: mailbox_.post_clear_faults(); break;
    case Cmd::CMD_SET_CONTROLLER: mailbox_.post_set_controller(msg.controller); break;
    case Cmd::CMD_SELECT_TRAJECTORY: mailbox_.post_select_trajectory(msg.trajectory_index); break;
    default:
      counters_.bad_messages.fetch_add(1, std::memory_order_relaxed);
      return;
  }
  counters_.commands.fetch_add(1, std::memory_order_relaxed);
}

template <int N>
void Publisher<N>::on_estop(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  armloop_msgs::estop_t msg;
  if (msg.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
    // An undecodable message on the e-stop channel is still someone pressing
    // the button with a broken client: fail safe and stop.
    counters_.bad_messages.fetch_add(1, std::memory_order_relaxed);
  }
  mailbox_.post_estop();
  counters_.estops.fetch_add(1, std::memory_order_relaxed);
}

template class Publisher<2>;

}  // namespace armloop::app
