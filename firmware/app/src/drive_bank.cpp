#include "armloop/app/drive_bank.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <thread>

namespace armloop::app {

namespace {

uint32_t older(uint32_t age) noexcept {
  return age == std::numeric_limits<uint32_t>::max() ? age : age + 1;
}

std::string hex(uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08X", v);
  return buf;
}

}  // namespace

template <int N>
DriveBank<N>::DriveBank(io::CanBus& bus, const std::array<DriveConfig, N>& drives)
    : bus_(bus), drives_(drives) {
  joint_by_node_.fill(-1);
  for (int j = 0; j < N; ++j) {
    const auto& d = drives_[j];
    if (d.node_id > can::kMaxNodeId) {
      throw std::invalid_argument("drive " + std::to_string(j) + ": node id " +
                                  std::to_string(d.node_id) + " > 63");
    }
    if (joint_by_node_[d.node_id] != -1) {
      throw std::invalid_argument("drive " + std::to_string(j) + ": node id " +
                                  std::to_string(d.node_id) + " used twice");
    }
    d.mapping.validate();
    joint_by_node_[d.node_id] = static_cast<int8_t>(j);
    // Nothing heard yet: everything is "infinitely" old until the first frame.
    feedback_.encoder_age_ticks[j] = std::numeric_limits<uint32_t>::max();
    feedback_.heartbeat_age_ticks[j] = std::numeric_limits<uint32_t>::max();
  }
}

template <int N>
int DriveBank<N>::joint_of_node(uint8_t node_id) const noexcept {
  return node_id <= can::kMaxNodeId ? joint_by_node_[node_id] : -1;
}

template <int N>
void DriveBank<N>::begin_tick() noexcept {
  for (int j = 0; j < N; ++j) {
    feedback_.encoder_age_ticks[j] = older(feedback_.encoder_age_ticks[j]);
    feedback_.heartbeat_age_ticks[j] = older(feedback_.heartbeat_age_ticks[j]);
    feedback_.rejected_nonfinite[j] = false;
  }
}

template <int N>
bool DriveBank<N>::consume(const io::CanFrame& frame) noexcept {
  can::Message msg;
  const can::DecodeStatus status = can::decode(frame, msg);
  if (status == can::DecodeStatus::kErrorFrame) {
    ++counters_.error_frames;
    return false;
  }
  if (status != can::DecodeStatus::kOk) {
    // Malformed is only "bad" when it claims to be one of our drives.
    const bool ours = !frame.is_extended && joint_of_node(can::node_of(frame.id)) >= 0 &&
                      status != can::DecodeStatus::kUnknownCommand;
    ++(ours ? counters_.bad_frames : counters_.ignored_frames);
    return false;
  }
  if (msg.kind == can::MessageKind::kSimSync) {
    ++counters_.sync_frames;
    last_sync_step_ = msg.sim_sync.step;
    return true;
  }
  const int j = joint_of_node(msg.node_id);
  if (j < 0) {
    ++counters_.ignored_frames;
    return false;
  }
  switch (msg.kind) {
    case can::MessageKind::kEncoderEstimates: {
      const double pos = msg.encoder.pos_rev, vel = msg.encoder.vel_rev_s;
      if (!std::isfinite(pos) || !std::isfinite(vel)) {
        ++counters_.rejected_nonfinite;
        feedback_.rejected_nonfinite[j] = true;
        return false;
      }
      const auto& map = drives_[j].mapping;
      feedback_.q(j) = map.joint_position_rad(pos);
      feedback_.dq(j) = map.joint_velocity_rad_s(vel);
      feedback_.encoder_age_ticks[j] = 0;
      seen_encoder_[j] = true;
      ++counters_.encoder_frames;
      return false;
    }
    case can::MessageKind::kHeartbeat:
      feedback_.axis_error[j] = msg.heartbeat.axis_error;
      feedback_.axis_state[j] = static_cast<uint8_t>(msg.heartbeat.axis_state);
      feedback_.heartbeat_age_ticks[j] = 0;
      seen_heartbeat_[j] = true;
      ++heartbeats_[j];
      ++counters_.heartbeats;
      return false;
    case can::MessageKind::kErrorStatus:
      error_status_[j] = msg.error_status;
      return false;
    default:
      // Commands (ours or another host's), RTR requests, torque reports.
      ++counters_.ignored_frames;
      return false;
  }
}

template <int N>
void DriveBank<N>::send(const io::CanFrame& frame) noexcept {
  if (bus_.send(frame) != io::SendStatus::kOk) ++counters_.tx_failed;
}

template <int N>
void DriveBank<N>::send_torques(const Vec<N>& tau_joint) noexcept {
  for (int j = 0; j < N; ++j) {
    can::SetInputTorque cmd;
    cmd.torque_nm = static_cast<float>(drives_[j].mapping.motor_torque_nm(tau_joint(j)));
    send(can::encode(drives_[j].node_id, cmd));
  }
}

template <int N>
void DriveBank<N>::send_estop() noexcept {
  for (const auto& d : drives_) send(can::encode_estop(d.node_id));
}

template <int N>
void DriveBank<N>::send_axis_state(can::AxisState state) noexcept {
  for (const auto& d : drives_) send(can::encode(d.node_id, can::SetAxisState{state}));
}

template <int N>
void DriveBank<N>::request_error_status(int joint) noexcept {
  send(can::encode_request(drives_[joint].node_id, can::Cmd::kGetError));
}

template <int N>
template <typename Done>
void DriveBank<N>::pump_until(Done done, double timeout_s, const std::string& what) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  io::CanFrame frame;
  while (!done()) {
    if (Clock::now() > deadline) {
      throw std::runtime_error("timed out after " + std::to_string(timeout_s) + " s waiting for " +
                               what + " on " + bus_.describe());
    }
    if (bus_.receive(frame) == io::ReceiveStatus::kFrame) {
      if (consume(frame)) sync_seen_during_setup_ = true;
    } else {
      bus_.wait_readable(std::chrono::milliseconds(10));
    }
  }
}

template <int N>
void DriveBank<N>::arm(double timeout_s) {
  auto all = [](const std::array<bool, N>& seen) {
    for (bool s : seen) {
      if (!s) return false;
    }
    return true;
  };
  // Hear from every drive first: commands sent before a drive listens are lost.
  pump_until([&] { return all(seen_encoder_) && all(seen_heartbeat_); }, timeout_s,
             "a first encoder estimate and heartbeat from every drive");

  for (const auto& d : drives_) {
    send(can::encode(d.node_id, can::ClearErrors{}));
    send(can::encode(d.node_id, can::SetControllerMode{can::ControlMode::kTorque,
                                                        can::InputMode::kPassthrough}));
  }
  // A heartbeat from before the request must not count as its confirmation,
  // nor one in flight before Clear_Errors as a refusal.
  seen_heartbeat_.fill(false);
  const std::array<uint32_t, N> heartbeats_before = heartbeats_;
  send_axis_state(can::AxisState::kClosedLoopControl);
  auto armed = [&] {
    for (int j = 0; j < N; ++j) {
      if (!seen_heartbeat_[j]) return false;
      if (feedback_.axis_error[j] != 0 && heartbeats_[j] - heartbeats_before[j] >= 2) {
        throw std::runtime_error("drive node " + std::to_string(drives_[j].node_id) +
                                 " refused CLOSED_LOOP_CONTROL: axis_error=" +
                                 hex(feedback_.axis_error[j]));
      }
      if (feedback_.axis_state[j] != static_cast<uint8_t>(can::AxisState::kClosedLoopControl)) {
        return false;
      }
    }
    return true;
  };
  pump_until(armed, timeout_s, "every drive to report CLOSED_LOOP_CONTROL");
}

template class DriveBank<2>;

}  // namespace armloop::app
