#include "decoded_text.hpp"

#include <cstdio>

#include "armloop/can/odrive_protocol.hpp"

namespace armloop::probe {
namespace {

std::string field(const char* name, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, " %s=%.9g", name, value);
  return buffer;
}

std::string field(const char* name, unsigned long value) {
  return std::string(" ") + name + "=" + std::to_string(value);
}

std::string hex_field(const char* name, uint32_t value) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, " %s=0x%08X", name, value);
  return buffer;
}

std::string fields_of(const can::Message& m) {
  using can::MessageKind;
  switch (m.kind) {
    case MessageKind::kHeartbeat:
      return hex_field("axis_error", m.heartbeat.axis_error) +
             field("axis_state", static_cast<unsigned long>(m.heartbeat.axis_state)) +
             field("procedure_result", static_cast<unsigned long>(m.heartbeat.procedure_result)) +
             field("trajectory_done", static_cast<unsigned long>(m.heartbeat.trajectory_done));
    case MessageKind::kErrorStatus:
      return hex_field("active_errors", m.error_status.active_errors) +
             hex_field("disarm_reason", m.error_status.disarm_reason);
    case MessageKind::kSetAxisState:
      return field("requested_state", static_cast<unsigned long>(m.set_axis_state.requested_state));
    case MessageKind::kEncoderEstimates:
      return field("pos_rev", m.encoder.pos_rev) + field("vel_rev_s", m.encoder.vel_rev_s);
    case MessageKind::kSetControllerMode:
      return field("control_mode", static_cast<unsigned long>(m.controller_mode.control_mode)) +
             field("input_mode", static_cast<unsigned long>(m.controller_mode.input_mode));
    case MessageKind::kSetInputTorque:
      return field("torque_nm", m.input_torque.torque_nm);
    case MessageKind::kClearErrors:
      return field("identify", static_cast<unsigned long>(m.clear_errors.identify));
    case MessageKind::kTorques:
      return field("target_nm", m.torques.target_nm) + field("estimate_nm", m.torques.estimate_nm);
    case MessageKind::kSimSync:
      return field("step", static_cast<unsigned long>(m.sim_sync.step));
    case MessageKind::kRequest:
      return std::string(" ") + can::to_string(m.request_cmd);
    case MessageKind::kEstop:
    case MessageKind::kNone:
      return "";
  }
  return "";
}

}  // namespace

std::string describe_decoded(const io::CanFrame& frame) {
  can::Message message;
  const can::DecodeStatus status = can::decode(frame, message);
  std::string out = std::string("[") + can::to_string(status) + "]";
  if (!frame.is_error && !frame.is_extended && frame.id != can::kSimSyncId) {
    out += field("node", static_cast<unsigned long>(message.node_id));
  }
  if (status == can::DecodeStatus::kOk) {
    out += std::string(" ") + can::to_string(message.kind) + fields_of(message);
  }
  return out;
}

}  // namespace armloop::probe
