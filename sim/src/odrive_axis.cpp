#include "armloop/sim/odrive_axis.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace armloop::sim {

using can::AxisState;
using can::Cmd;
using can::MessageKind;
using can::ProcedureResult;

void OdriveAxisConfig::validate() const {
  if (node_id > can::kMaxNodeId) {
    throw std::invalid_argument("drive: node id " + std::to_string(node_id) + " > " +
                                std::to_string(can::kMaxNodeId));
  }
  mapping.validate();
  if (std::isnan(torque_limit_nm) || !(torque_limit_nm > 0.0)) {
    throw std::invalid_argument("drive node " + std::to_string(node_id) +
                                ": torque limit must be > 0 (infinite for none), got " +
                                std::to_string(torque_limit_nm));
  }
  if (!std::isfinite(watchdog_timeout_s) || watchdog_timeout_s < 0.0) {
    throw std::invalid_argument("drive node " + std::to_string(node_id) +
                                ": watchdog timeout must be finite and >= 0, got " +
                                std::to_string(watchdog_timeout_s));
  }
}

OdriveAxis::OdriveAxis(const OdriveAxisConfig& config) : config_(config) { config_.validate(); }

bool OdriveAxis::handle(const can::Message& msg, double now_s, FrameOutbox& out) noexcept {
  if (msg.kind == MessageKind::kSimSync || msg.node_id != config_.node_id) return false;
  switch (msg.kind) {
    case MessageKind::kSetAxisState:
      request_state(msg.set_axis_state.requested_state, now_s, out);
      break;
    case MessageKind::kSetControllerMode:
      mode_ = msg.controller_mode;
      break;
    case MessageKind::kSetInputTorque: {
      ++counters_.torque_commands;
      const double torque = msg.input_torque.torque_nm;
      if (!std::isfinite(torque)) {
        ++counters_.rejected_nonfinite_torque;
        break;
      }
      input_torque_nm_ = torque;
      last_torque_time_s_ = now_s;
      break;
    }
    case MessageKind::kEstop:
      disarm(can::axis_error::kEstopRequested, out);
      break;
    case MessageKind::kClearErrors:
      active_errors_ = 0;
      disarm_reason_ = 0;
      break;
    case MessageKind::kRequest:
      answer_request(msg.request_cmd, out);
      break;
    default:
      // Heartbeat, encoder estimates, error status, torques: what drives send.
      return false;
  }
  ++counters_.commands;
  return true;
}

void OdriveAxis::request_state(AxisState requested, double now_s, FrameOutbox& out) noexcept {
  if (requested == AxisState::kClosedLoopControl) {
    if (state_ == AxisState::kClosedLoopControl) return;
    if (active_errors_ != 0) {
      ++counters_.arm_refusals;
      procedure_result_ = ProcedureResult::kDisarmed;
      emit_heartbeat(out);
      return;
    }
    state_ = AxisState::kClosedLoopControl;
    procedure_result_ = ProcedureResult::kBusy;
    armed_once_ = true;
    idle_requested_ = false;
    input_torque_nm_ = 0.0;
    last_torque_time_s_ = now_s;  // the watchdog starts fresh
    emit_heartbeat(out);
  } else if (requested == AxisState::kIdle) {
    idle_requested_ = true;  // also when an error has disarmed it already
    if (state_ == AxisState::kIdle) return;
    state_ = AxisState::kIdle;
    procedure_result_ = ProcedureResult::kCancelled;  // closed loop ended on request
    input_torque_nm_ = 0.0;
    emit_heartbeat(out);
  }
  // kUndefined means "no request" on an ODrive: nothing to do.
}

void OdriveAxis::disarm(uint32_t error_bits, FrameOutbox& out) noexcept {
  active_errors_ |= error_bits;
  disarm_reason_ = error_bits;
  input_torque_nm_ = 0.0;
  if (state_ == AxisState::kClosedLoopControl) {
    state_ = AxisState::kIdle;
    procedure_result_ = ProcedureResult::kDisarmed;
  }
  emit_heartbeat(out);  // the error is news even when the axis was idle already
}

void OdriveAxis::update(double now_s, FrameOutbox& out) noexcept {
  if (state_ != AxisState::kClosedLoopControl || config_.watchdog_timeout_s <= 0.0) return;
  if (now_s - last_torque_time_s_ > config_.watchdog_timeout_s) {
    ++counters_.watchdog_trips;
    disarm(can::axis_error::kWatchdogTimerExpired, out);
  }
}

void OdriveAxis::inject_error(uint32_t error_bits, FrameOutbox& out) noexcept {
  disarm(error_bits, out);
}

double OdriveAxis::applied_motor_torque_nm() const noexcept {
  const bool torque_mode = mode_.control_mode == can::ControlMode::kTorque &&
                           mode_.input_mode == can::InputMode::kPassthrough;
  if (state_ != AxisState::kClosedLoopControl || !torque_mode) return 0.0;
  return std::clamp(input_torque_nm_, -config_.torque_limit_nm, config_.torque_limit_nm);
}

void OdriveAxis::answer_request(Cmd cmd, FrameOutbox& out) noexcept {
  switch (cmd) {
    case Cmd::kHeartbeat:
      emit_heartbeat(out);
      break;
    case Cmd::kGetEncoderEstimates:
      emit_encoder_estimates(out);
      break;
    case Cmd::kGetError:
      send(can::encode(config_.node_id, can::ErrorStatus{active_errors_, disarm_reason_}), out);
      break;
    case Cmd::kGetTorques: {
      can::Torques t;
      t.target_nm = static_cast<float>(input_torque_nm_);
      t.estimate_nm = static_cast<float>(applied_motor_torque_nm());
      send(can::encode(config_.node_id, t), out);
      break;
    }
    default:
      break;  // the codec only decodes RTRs for the four above
  }
}

void OdriveAxis::emit_heartbeat(FrameOutbox& out) noexcept {
  can::Heartbeat hb;
  hb.axis_error = active_errors_;
  hb.axis_state = state_;
  hb.procedure_result = static_cast<uint8_t>(procedure_result_);
  hb.trajectory_done = true;  // no trajectory is ever running: torque control only
  send(can::encode(config_.node_id, hb), out);
}

void OdriveAxis::emit_encoder_estimates(FrameOutbox& out) noexcept {
  can::EncoderEstimates e;
  e.pos_rev = static_cast<float>(config_.mapping.motor_position_rev(q_rad_));
  e.vel_rev_s = static_cast<float>(config_.mapping.motor_velocity_rev_s(dq_rad_s_));
  // Only frames that reach the bus use up the NaN budget.
  if (nan_positions_left_ > 0 && !silenced_) {
    --nan_positions_left_;
    e.pos_rev = std::numeric_limits<float>::quiet_NaN();
  }
  send(can::encode(config_.node_id, e), out);
}

void OdriveAxis::send(const can::CanFrame& frame, FrameOutbox& out) noexcept {
  if (silenced_) {
    ++counters_.suppressed_frames;
    return;
  }
  out.push(frame);
}

}  // namespace armloop::sim
