// Typed ODrive CAN Simple messages on top of the cantools-generated C code.
// Byte layouts come only from odrive_cansimple_*_pack/_unpack (generated from
// the DBC); this file adds ids, enum range checks and the typed structs.
#include "armloop/can/odrive_protocol.hpp"

#include <cstddef>

#include "odrive_cansimple.h"

namespace armloop::can {

// The header's ids and enum values must be the DBC's.
static_assert(static_cast<uint32_t>(Cmd::kHeartbeat) == ODRIVE_CANSIMPLE_HEARTBEAT_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kEstop) == ODRIVE_CANSIMPLE_ESTOP_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kGetError) == ODRIVE_CANSIMPLE_GET_ERROR_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kSetAxisState) == ODRIVE_CANSIMPLE_SET_AXIS_STATE_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kGetEncoderEstimates) ==
              ODRIVE_CANSIMPLE_GET_ENCODER_ESTIMATES_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kSetControllerMode) ==
              ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kSetInputTorque) ==
              ODRIVE_CANSIMPLE_SET_INPUT_TORQUE_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kClearErrors) == ODRIVE_CANSIMPLE_CLEAR_ERRORS_FRAME_ID);
static_assert(static_cast<uint32_t>(Cmd::kGetTorques) == ODRIVE_CANSIMPLE_GET_TORQUES_FRAME_ID);
static_assert(kSimSyncId == ODRIVE_CANSIMPLE_SIM_SYNC_FRAME_ID);
static_assert(static_cast<uint32_t>(AxisState::kIdle) == ODRIVE_CANSIMPLE_HEARTBEAT_AXIS_STATE_IDLE_CHOICE);
static_assert(static_cast<uint32_t>(AxisState::kClosedLoopControl) ==
              ODRIVE_CANSIMPLE_HEARTBEAT_AXIS_STATE_CLOSED_LOOP_CONTROL_CHOICE);
static_assert(static_cast<uint32_t>(ControlMode::kTorque) ==
              ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_CONTROL_MODE_TORQUE_CONTROL_CHOICE);
static_assert(static_cast<uint32_t>(InputMode::kPassthrough) ==
              ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_INPUT_MODE_PASSTHROUGH_CHOICE);
static_assert(static_cast<uint32_t>(ProcedureResult::kInvalidState) ==
              ODRIVE_CANSIMPLE_HEARTBEAT_PROCEDURE_RESULT_INVALID_STATE_CHOICE);

namespace {

// Largest enum values ODrive defines (the DBC's VAL_ tables). A frame beyond
// them is not from a drive we understand: kBadValue. Gaps inside the range
// (axis state 5, retired in 0.6) are passed on as reserved values.
constexpr uint32_t kMaxAxisState = ODRIVE_CANSIMPLE_HEARTBEAT_AXIS_STATE_ENCODER_HALL_PHASE_CALIBRATION_CHOICE;
constexpr uint32_t kMaxRequestedAxisState =
    ODRIVE_CANSIMPLE_SET_AXIS_STATE_AXIS_REQUESTED_STATE_ENCODER_HALL_PHASE_CALIBRATION_CHOICE;
constexpr uint32_t kMaxControlMode = ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_CONTROL_MODE_POSITION_CONTROL_CHOICE;
constexpr uint32_t kMaxInputMode = ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_INPUT_MODE_TUNING_CHOICE;

constexpr size_t kClassicCanMaxDlc = 8;

// Real-time: noexcept, no allocation. `pack_fn` cannot fail here because the
// frame buffer always holds the DBC length (<= 8 bytes).
template <typename Fields, typename PackFn>
CanFrame pack(uint32_t id, size_t length, const Fields& fields, PackFn pack_fn) noexcept {
  static_assert(sizeof(CanFrame::data) == kClassicCanMaxDlc);
  CanFrame frame;
  frame.id = id;
  frame.dlc = static_cast<uint8_t>(length);
  static_cast<void>(pack_fn(frame.data.data(), &fields, frame.data.size()));
  return frame;
}

// Real-time: noexcept, no allocation. True when the frame has exactly the
// DBC length and the generated code unpacked it.
template <typename Fields, typename UnpackFn>
bool unpack(const CanFrame& frame, size_t length, Fields& fields, UnpackFn unpack_fn) noexcept {
  return frame.dlc == length && unpack_fn(&fields, frame.data.data(), frame.dlc) >= 0;
}

DecodeStatus accept(Message& out, MessageKind kind) noexcept {
  out.kind = kind;
  return DecodeStatus::kOk;
}

// DBC length of each command, for RTR requests (0 for unknown commands).
uint8_t dbc_length(Cmd cmd) noexcept {
  switch (cmd) {
    case Cmd::kHeartbeat: return ODRIVE_CANSIMPLE_HEARTBEAT_LENGTH;
    case Cmd::kEstop: return ODRIVE_CANSIMPLE_ESTOP_LENGTH;
    case Cmd::kGetError: return ODRIVE_CANSIMPLE_GET_ERROR_LENGTH;
    case Cmd::kSetAxisState: return ODRIVE_CANSIMPLE_SET_AXIS_STATE_LENGTH;
    case Cmd::kGetEncoderEstimates: return ODRIVE_CANSIMPLE_GET_ENCODER_ESTIMATES_LENGTH;
    case Cmd::kSetControllerMode: return ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_LENGTH;
    case Cmd::kSetInputTorque: return ODRIVE_CANSIMPLE_SET_INPUT_TORQUE_LENGTH;
    case Cmd::kClearErrors: return ODRIVE_CANSIMPLE_CLEAR_ERRORS_LENGTH;
    case Cmd::kGetTorques: return ODRIVE_CANSIMPLE_GET_TORQUES_LENGTH;
  }
  return 0;
}

DecodeStatus decode_request(Cmd cmd, Message& out) noexcept {
  switch (cmd) {
    case Cmd::kHeartbeat:
    case Cmd::kGetError:
    case Cmd::kGetEncoderEstimates:
    case Cmd::kGetTorques:
      out.request_cmd = cmd;
      return accept(out, MessageKind::kRequest);
    default:
      return DecodeStatus::kUnknownCommand;
  }
}

DecodeStatus decode_sim_sync(const CanFrame& frame, Message& out) noexcept {
  odrive_cansimple_sim_sync_t f{};
  if (!unpack(frame, ODRIVE_CANSIMPLE_SIM_SYNC_LENGTH, f, odrive_cansimple_sim_sync_unpack)) {
    return DecodeStatus::kWrongLength;
  }
  out.sim_sync.step = f.step;
  return accept(out, MessageKind::kSimSync);
}

DecodeStatus decode_data(Cmd cmd, const CanFrame& frame, Message& out) noexcept {
  switch (cmd) {
    case Cmd::kHeartbeat: {
      odrive_cansimple_heartbeat_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_HEARTBEAT_LENGTH, f, odrive_cansimple_heartbeat_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      if (f.axis_state > kMaxAxisState) return DecodeStatus::kBadValue;
      out.heartbeat.axis_error = f.axis_error;
      out.heartbeat.axis_state = static_cast<AxisState>(f.axis_state);
      out.heartbeat.procedure_result = f.procedure_result;
      out.heartbeat.trajectory_done = f.trajectory_done_flag != 0;
      return accept(out, MessageKind::kHeartbeat);
    }
    case Cmd::kEstop: {
      odrive_cansimple_estop_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_ESTOP_LENGTH, f, odrive_cansimple_estop_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      return accept(out, MessageKind::kEstop);
    }
    case Cmd::kGetError: {
      odrive_cansimple_get_error_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_GET_ERROR_LENGTH, f, odrive_cansimple_get_error_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      out.error_status.active_errors = f.active_errors;
      out.error_status.disarm_reason = f.disarm_reason;
      return accept(out, MessageKind::kErrorStatus);
    }
    case Cmd::kSetAxisState: {
      odrive_cansimple_set_axis_state_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_SET_AXIS_STATE_LENGTH, f,
                  odrive_cansimple_set_axis_state_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      if (f.axis_requested_state > kMaxRequestedAxisState) return DecodeStatus::kBadValue;
      out.set_axis_state.requested_state = static_cast<AxisState>(f.axis_requested_state);
      return accept(out, MessageKind::kSetAxisState);
    }
    case Cmd::kGetEncoderEstimates: {
      odrive_cansimple_get_encoder_estimates_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_GET_ENCODER_ESTIMATES_LENGTH, f,
                  odrive_cansimple_get_encoder_estimates_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      out.encoder.pos_rev = f.pos_estimate;
      out.encoder.vel_rev_s = f.vel_estimate;
      return accept(out, MessageKind::kEncoderEstimates);
    }
    case Cmd::kSetControllerMode: {
      odrive_cansimple_set_controller_mode_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_LENGTH, f,
                  odrive_cansimple_set_controller_mode_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      if (f.control_mode > kMaxControlMode || f.input_mode > kMaxInputMode) {
        return DecodeStatus::kBadValue;
      }
      out.controller_mode.control_mode = static_cast<ControlMode>(f.control_mode);
      out.controller_mode.input_mode = static_cast<InputMode>(f.input_mode);
      return accept(out, MessageKind::kSetControllerMode);
    }
    case Cmd::kSetInputTorque: {
      odrive_cansimple_set_input_torque_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_SET_INPUT_TORQUE_LENGTH, f,
                  odrive_cansimple_set_input_torque_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      out.input_torque.torque_nm = f.input_torque;
      return accept(out, MessageKind::kSetInputTorque);
    }
    case Cmd::kClearErrors: {
      odrive_cansimple_clear_errors_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_CLEAR_ERRORS_LENGTH, f, odrive_cansimple_clear_errors_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      // Like the ODrive firmware: any non-zero byte asks for identification.
      out.clear_errors.identify = f.identify != 0;
      return accept(out, MessageKind::kClearErrors);
    }
    case Cmd::kGetTorques: {
      odrive_cansimple_get_torques_t f{};
      if (!unpack(frame, ODRIVE_CANSIMPLE_GET_TORQUES_LENGTH, f, odrive_cansimple_get_torques_unpack)) {
        return DecodeStatus::kWrongLength;
      }
      out.torques.target_nm = f.torque_target;
      out.torques.estimate_nm = f.torque_estimate;
      return accept(out, MessageKind::kTorques);
    }
  }
  return DecodeStatus::kUnknownCommand;
}

}  // namespace

// ---- encoding. Real-time: noexcept, no allocation.

CanFrame encode(uint8_t node_id, const Heartbeat& msg) noexcept {
  odrive_cansimple_heartbeat_t f{};
  f.axis_error = msg.axis_error;
  f.axis_state = static_cast<uint8_t>(msg.axis_state);
  f.procedure_result = msg.procedure_result;
  f.trajectory_done_flag = msg.trajectory_done ? 1 : 0;
  return pack(make_id(node_id, Cmd::kHeartbeat), ODRIVE_CANSIMPLE_HEARTBEAT_LENGTH, f,
              odrive_cansimple_heartbeat_pack);
}

CanFrame encode_estop(uint8_t node_id) noexcept {
  const odrive_cansimple_estop_t f{};
  return pack(make_id(node_id, Cmd::kEstop), ODRIVE_CANSIMPLE_ESTOP_LENGTH, f, odrive_cansimple_estop_pack);
}

CanFrame encode(uint8_t node_id, const ErrorStatus& msg) noexcept {
  odrive_cansimple_get_error_t f{};
  f.active_errors = msg.active_errors;
  f.disarm_reason = msg.disarm_reason;
  return pack(make_id(node_id, Cmd::kGetError), ODRIVE_CANSIMPLE_GET_ERROR_LENGTH, f,
              odrive_cansimple_get_error_pack);
}

CanFrame encode(uint8_t node_id, const SetAxisState& msg) noexcept {
  odrive_cansimple_set_axis_state_t f{};
  f.axis_requested_state = static_cast<uint32_t>(msg.requested_state);
  return pack(make_id(node_id, Cmd::kSetAxisState), ODRIVE_CANSIMPLE_SET_AXIS_STATE_LENGTH, f,
              odrive_cansimple_set_axis_state_pack);
}

CanFrame encode(uint8_t node_id, const EncoderEstimates& msg) noexcept {
  odrive_cansimple_get_encoder_estimates_t f{};
  f.pos_estimate = msg.pos_rev;
  f.vel_estimate = msg.vel_rev_s;
  return pack(make_id(node_id, Cmd::kGetEncoderEstimates), ODRIVE_CANSIMPLE_GET_ENCODER_ESTIMATES_LENGTH,
              f, odrive_cansimple_get_encoder_estimates_pack);
}

CanFrame encode(uint8_t node_id, const SetControllerMode& msg) noexcept {
  odrive_cansimple_set_controller_mode_t f{};
  f.control_mode = static_cast<uint32_t>(msg.control_mode);
  f.input_mode = static_cast<uint32_t>(msg.input_mode);
  return pack(make_id(node_id, Cmd::kSetControllerMode), ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_LENGTH, f,
              odrive_cansimple_set_controller_mode_pack);
}

CanFrame encode(uint8_t node_id, const SetInputTorque& msg) noexcept {
  odrive_cansimple_set_input_torque_t f{};
  f.input_torque = msg.torque_nm;
  return pack(make_id(node_id, Cmd::kSetInputTorque), ODRIVE_CANSIMPLE_SET_INPUT_TORQUE_LENGTH, f,
              odrive_cansimple_set_input_torque_pack);
}

CanFrame encode(uint8_t node_id, const ClearErrors& msg) noexcept {
  odrive_cansimple_clear_errors_t f{};
  f.identify = msg.identify ? 1 : 0;
  return pack(make_id(node_id, Cmd::kClearErrors), ODRIVE_CANSIMPLE_CLEAR_ERRORS_LENGTH, f,
              odrive_cansimple_clear_errors_pack);
}

CanFrame encode(uint8_t node_id, const Torques& msg) noexcept {
  odrive_cansimple_get_torques_t f{};
  f.torque_target = msg.target_nm;
  f.torque_estimate = msg.estimate_nm;
  return pack(make_id(node_id, Cmd::kGetTorques), ODRIVE_CANSIMPLE_GET_TORQUES_LENGTH, f,
              odrive_cansimple_get_torques_pack);
}

CanFrame encode(const SimSync& msg) noexcept {
  odrive_cansimple_sim_sync_t f{};
  f.step = msg.step;
  return pack(kSimSyncId, ODRIVE_CANSIMPLE_SIM_SYNC_LENGTH, f, odrive_cansimple_sim_sync_pack);
}

CanFrame encode_request(uint8_t node_id, Cmd cmd) noexcept {
  CanFrame frame;
  frame.id = make_id(node_id, cmd);
  frame.dlc = dbc_length(cmd);
  frame.is_remote = true;
  return frame;
}

// ---- decoding. Real-time: noexcept, no allocation, bounded work.

DecodeStatus decode(const CanFrame& frame, Message& out) noexcept {
  out.kind = MessageKind::kNone;
  // An error frame's id is an error class, not an identifier; python-can
  // even marks them extended by default. Check it before anything id-based.
  if (frame.is_error) return DecodeStatus::kErrorFrame;
  // Anything beyond 11 bits is not CAN Simple, whatever the flag says.
  if (frame.is_extended || frame.id > 0x7FF) return DecodeStatus::kExtendedId;
  if (frame.dlc > kClassicCanMaxDlc) return DecodeStatus::kWrongLength;

  if (frame.id == kSimSyncId) {
    out.node_id = 0;
    if (frame.is_remote) return DecodeStatus::kUnknownCommand;
    return decode_sim_sync(frame, out);
  }

  out.node_id = node_of(frame.id);
  // Any 5-bit value is a valid Cmd object (uint8_t underlying type); the
  // switches below answer kUnknownCommand for the ones the DBC lacks.
  const auto cmd = static_cast<Cmd>(cmd_of(frame.id));
  if (frame.is_remote) return decode_request(cmd, out);
  return decode_data(cmd, frame, out);
}

const char* to_string(DecodeStatus status) noexcept {
  switch (status) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kExtendedId: return "extended_id";
    case DecodeStatus::kErrorFrame: return "error_frame";
    case DecodeStatus::kUnknownCommand: return "unknown_command";
    case DecodeStatus::kWrongLength: return "wrong_length";
    case DecodeStatus::kBadValue: return "bad_value";
  }
  return "unknown";
}

const char* to_string(Cmd cmd) noexcept {
  switch (cmd) {
    case Cmd::kHeartbeat: return ODRIVE_CANSIMPLE_HEARTBEAT_NAME;
    case Cmd::kEstop: return ODRIVE_CANSIMPLE_ESTOP_NAME;
    case Cmd::kGetError: return ODRIVE_CANSIMPLE_GET_ERROR_NAME;
    case Cmd::kSetAxisState: return ODRIVE_CANSIMPLE_SET_AXIS_STATE_NAME;
    case Cmd::kGetEncoderEstimates: return ODRIVE_CANSIMPLE_GET_ENCODER_ESTIMATES_NAME;
    case Cmd::kSetControllerMode: return ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_NAME;
    case Cmd::kSetInputTorque: return ODRIVE_CANSIMPLE_SET_INPUT_TORQUE_NAME;
    case Cmd::kClearErrors: return ODRIVE_CANSIMPLE_CLEAR_ERRORS_NAME;
    case Cmd::kGetTorques: return ODRIVE_CANSIMPLE_GET_TORQUES_NAME;
  }
  return "unknown";
}

const char* to_string(MessageKind kind) noexcept {
  switch (kind) {
    case MessageKind::kNone: return "none";
    case MessageKind::kHeartbeat: return ODRIVE_CANSIMPLE_HEARTBEAT_NAME;
    case MessageKind::kEstop: return ODRIVE_CANSIMPLE_ESTOP_NAME;
    case MessageKind::kErrorStatus: return ODRIVE_CANSIMPLE_GET_ERROR_NAME;
    case MessageKind::kSetAxisState: return ODRIVE_CANSIMPLE_SET_AXIS_STATE_NAME;
    case MessageKind::kEncoderEstimates: return ODRIVE_CANSIMPLE_GET_ENCODER_ESTIMATES_NAME;
    case MessageKind::kSetControllerMode: return ODRIVE_CANSIMPLE_SET_CONTROLLER_MODE_NAME;
    case MessageKind::kSetInputTorque: return ODRIVE_CANSIMPLE_SET_INPUT_TORQUE_NAME;
    case MessageKind::kClearErrors: return ODRIVE_CANSIMPLE_CLEAR_ERRORS_NAME;
    case MessageKind::kTorques: return ODRIVE_CANSIMPLE_GET_TORQUES_NAME;
    case MessageKind::kSimSync: return ODRIVE_CANSIMPLE_SIM_SYNC_NAME;
    case MessageKind::kRequest: return "request";
  }
  return "unknown";
}

}  // namespace armloop::can
