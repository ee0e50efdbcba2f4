// ODrive "CAN Simple" protocol (firmware 0.6 layout) as used between the
// armloop firmware (host) and one motor drive per joint.
//
// The byte layouts come from firmware/can/odrive_cansimple.dbc through the
// C code cantools generates at build time; this header adds the id scheme
// (id = node_id << 5 | cmd_id), typed messages and the enums. Nothing here
// packs bytes by hand.
//
// Real-time rules: encode_*() and decode() are noexcept, allocation-free and
// never throw; decode() reports bad input through DecodeStatus.
#pragma once

#include <cstdint>

#include "armloop/io/can_bus.hpp"

namespace armloop::can {

using io::CanFrame;

enum class Cmd : uint8_t {
  kHeartbeat = 0x01,
  kEstop = 0x02,
  kGetError = 0x03,
  kSetAxisState = 0x07,
  kGetEncoderEstimates = 0x09,
  kSetControllerMode = 0x0B,
  kSetInputTorque = 0x0E,
  kClearErrors = 0x18,
  kGetTorques = 0x1C,
};

// Not ODrive: the simulator's lockstep clock (CANopen SYNC-style), id 0x080.
// It occupies node 4's command 0, so lockstep setups may not use node id 4.
inline constexpr uint32_t kSimSyncId = 0x080;

inline constexpr uint8_t kMaxNodeId = 0x3F;
constexpr uint32_t make_id(uint8_t node_id, Cmd cmd) {
  return (static_cast<uint32_t>(node_id) << 5) | static_cast<uint32_t>(cmd);
}
constexpr uint8_t node_of(uint32_t id) { return static_cast<uint8_t>((id >> 5) & 0x3F); }
constexpr uint8_t cmd_of(uint32_t id) { return static_cast<uint8_t>(id & 0x1F); }

// ODrive.Axis.AxisState
enum class AxisState : uint8_t {
  kUndefined = 0,
  kIdle = 1,
  kClosedLoopControl = 8,
};

// ODrive.Controller.ControlMode
enum class ControlMode : uint32_t {
  kVoltage = 0,
  kTorque = 1,
  kVelocity = 2,
  kPosition = 3,
};

// ODrive.Controller.InputMode
enum class InputMode : uint32_t {
  kInactive = 0,
  kPassthrough = 1,
};

// ODrive.ProcedureResult (subset)
enum class ProcedureResult : uint8_t {
  kSuccess = 0,
  kBusy = 1,
  kCancelled = 2,
  kDisarmed = 3,
  kInvalidState = 13,
};

// ODrive.Error bits (firmware 0.6), as carried in Heartbeat.Axis_Error and
// Get_Error.Active_Errors / Disarm_Reason.
namespace axis_error {
inline constexpr uint32_t kInitializing = 0x00000001;
inline constexpr uint32_t kSystemLevel = 0x00000002;
inline constexpr uint32_t kTimingError = 0x00000004;
inline constexpr uint32_t kMissingEstimate = 0x00000008;
inline constexpr uint32_t kBadConfig = 0x00000010;
inline constexpr uint32_t kDrvFault = 0x00000020;
inline constexpr uint32_t kMissingInput = 0x00000040;
inline constexpr uint32_t kDcBusOverVoltage = 0x00000100;
inline constexpr uint32_t kDcBusUnderVoltage = 0x00000200;
inline constexpr uint32_t kDcBusOverCurrent = 0x00000400;
inline constexpr uint32_t kCurrentLimitViolation = 0x00001000;
inline constexpr uint32_t kMotorOverTemp = 0x00002000;
inline constexpr uint32_t kVelocityLimitViolation = 0x00008000;
inline constexpr uint32_t kPositionLimitViolation = 0x00010000;
inline constexpr uint32_t kWatchdogTimerExpired = 0x01000000;
inline constexpr uint32_t kEstopRequested = 0x02000000;
inline constexpr uint32_t kSpinoutDetected = 0x04000000;
inline constexpr uint32_t kCalibrationError = 0x40000000;
}  // namespace axis_error

struct Heartbeat {
  uint32_t axis_error = 0;
  AxisState axis_state = AxisState::kUndefined;
  uint8_t procedure_result = 0;
  bool trajectory_done = false;
};

struct ErrorStatus {
  uint32_t active_errors = 0;
  uint32_t disarm_reason = 0;
};

struct SetAxisState {
  AxisState requested_state = AxisState::kIdle;
};

struct EncoderEstimates {
  float pos_rev = 0.0f;      // motor turns
  float vel_rev_s = 0.0f;    // motor turns/s
};

struct SetControllerMode {
  ControlMode control_mode = ControlMode::kTorque;
  InputMode input_mode = InputMode::kPassthrough;
};

struct SetInputTorque {
  float torque_nm = 0.0f;    // motor side
};

struct ClearErrors {
  bool identify = false;
};

struct Torques {
  float target_nm = 0.0f;    // motor side
  float estimate_nm = 0.0f;  // motor side
};

struct SimSync {
  uint32_t step = 0;
};

// ---- encoding (frames are 11-bit data frames). node_id must be <= kMaxNodeId:
// a larger one gives an id beyond 11 bits, which every CanBus refuses to send
// (SendStatus::kInvalid), so a bad node id never aliases onto another node.
CanFrame encode(uint8_t node_id, const Heartbeat& msg) noexcept;
CanFrame encode_estop(uint8_t node_id) noexcept;
CanFrame encode(uint8_t node_id, const ErrorStatus& msg) noexcept;
CanFrame encode(uint8_t node_id, const SetAxisState& msg) noexcept;
CanFrame encode(uint8_t node_id, const EncoderEstimates& msg) noexcept;
CanFrame encode(uint8_t node_id, const SetControllerMode& msg) noexcept;
CanFrame encode(uint8_t node_id, const SetInputTorque& msg) noexcept;
CanFrame encode(uint8_t node_id, const ClearErrors& msg) noexcept;
CanFrame encode(uint8_t node_id, const Torques& msg) noexcept;
CanFrame encode(const SimSync& msg) noexcept;
// RTR request for a cyclic/queried message (Heartbeat, Get_Error,
// Get_Encoder_Estimates, Get_Torques). Its DLC is the DBC length of the
// requested message, as ODrive's own tools send it. Other commands give an
// RTR frame that decode() reports as kUnknownCommand.
CanFrame encode_request(uint8_t node_id, Cmd cmd) noexcept;

// ---- decoding

enum class DecodeStatus : uint8_t {
  kOk = 0,
  kExtendedId,      // 29-bit id: not CAN Simple
  kErrorFrame,      // bus error report, not a message
  kUnknownCommand,  // cmd id this protocol does not define
  kWrongLength,     // DLC differs from the DBC length
  kBadValue,        // e.g. a state or mode value outside the enum
};

enum class MessageKind : uint8_t {
  kNone = 0,
  kHeartbeat,
  kEstop,
  kErrorStatus,
  kSetAxisState,
  kEncoderEstimates,
  kSetControllerMode,
  kSetInputTorque,
  kClearErrors,
  kTorques,
  kSimSync,
  kRequest,          // an RTR frame: `request_cmd` says what is asked for
};

// A decoded frame. Only the member named by `kind` is meaningful. Plain
// aggregate on purpose: decoding fills it in place, no allocation.
struct Message {
  MessageKind kind = MessageKind::kNone;
  uint8_t node_id = 0;
  Cmd request_cmd = Cmd::kHeartbeat;
  Heartbeat heartbeat;
  ErrorStatus error_status;
  SetAxisState set_axis_state;
  EncoderEstimates encoder;
  SetControllerMode controller_mode;
  SetInputTorque input_torque;
  ClearErrors clear_errors;
  Torques torques;
  SimSync sim_sync;
};

// Decodes one frame. kSimSyncId decodes as kSimSync; every other 11-bit id
// as CAN Simple (node_of(id), cmd_of(id)). On any status other than kOk,
// `out.kind` is kNone. Non-finite floats decode as they are (kOk): whether a
// NaN position is acceptable is the receiver's decision, not the codec's.
// `out.node_id` is set for every 11-bit frame, also when the status is not
// kOk (so a receiver can say which node sent a bad frame); Sim_Sync has no
// node and gets 0.
//
// Every node sees every node's traffic, so kinds are direction-neutral: a
// drive decodes the host's Set_Input_Torque and the host decodes it too;
// receivers ignore the kinds they do not consume.
DecodeStatus decode(const CanFrame& frame, Message& out) noexcept;

// Short, single-word names: "ok", "wrong_length", ...
const char* to_string(DecodeStatus status) noexcept;
// The DBC message name, e.g. "Get_Encoder_Estimates"; "unknown" otherwise.
const char* to_string(Cmd cmd) noexcept;
// The DBC message name of the decoded kind ("Sim_Sync", "Get_Error", ...),
// "request" for kRequest and "none" for kNone.
const char* to_string(MessageKind kind) noexcept;

}  // namespace armloop::can
