// The typed ODrive CAN Simple codec: ids, round trips, golden bytes derived
// by hand from the ODrive documentation (an independent check of the DBC),
// and every DecodeStatus.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <limits>

#include "armloop/can/odrive_protocol.hpp"

namespace armloop::can {
namespace {

constexpr std::array<uint8_t, 3> kNodes = {0, 1, kMaxNodeId};

CanFrame data_frame(uint32_t id, std::initializer_list<uint8_t> bytes) {
  CanFrame frame;
  frame.id = id;
  for (uint8_t b : bytes) frame.data[frame.dlc++] = b;
  return frame;
}

void expect_bytes(const CanFrame& frame, uint32_t id, std::initializer_list<uint8_t> bytes) {
  EXPECT_EQ(frame.id, id);
  EXPECT_FALSE(frame.is_extended);
  EXPECT_FALSE(frame.is_remote);
  EXPECT_FALSE(frame.is_error);
  ASSERT_EQ(frame.dlc, bytes.size());
  size_t i = 0;
  for (uint8_t b : bytes) {
    EXPECT_EQ(frame.data[i], b) << "byte " << i;
    ++i;
  }
}

Message decode_ok(const CanFrame& frame) {
  Message m;
  EXPECT_EQ(decode(frame, m), DecodeStatus::kOk);
  return m;
}

// ---- ids

TEST(OdriveIds, NodeAndCommandShareTheElevenBitId) {
  EXPECT_EQ(make_id(0, Cmd::kHeartbeat), 0x001u);
  EXPECT_EQ(make_id(1, Cmd::kGetEncoderEstimates), 0x029u);
  EXPECT_EQ(make_id(3, Cmd::kSetInputTorque), 0x06Eu);
  EXPECT_EQ(make_id(kMaxNodeId, Cmd::kGetTorques), 0x7FCu);
  for (uint32_t node = 0; node <= kMaxNodeId; ++node) {
    for (uint32_t cmd = 0; cmd <= 0x1F; ++cmd) {
      const uint32_t id = node << 5 | cmd;
      EXPECT_EQ(node_of(id), node);
      EXPECT_EQ(cmd_of(id), cmd);
    }
  }
}

TEST(OdriveIds, SimSyncOccupiesNodeFourCommandZero) {
  EXPECT_EQ(node_of(kSimSyncId), 4);
  EXPECT_EQ(cmd_of(kSimSyncId), 0);
}

TEST(OdriveIds, NodeBeyondSixBitsLeavesTheElevenBitRange) {
  // Not aliased onto node 0: every CanBus refuses an 11-bit id above 0x7FF.
  EXPECT_GT(encode(kMaxNodeId + 1, SetInputTorque{1.0f}).id, 0x7FFu);
}

// ---- round trips

TEST(OdriveRoundTrip, Heartbeat) {
  for (uint8_t node : kNodes) {
    const Heartbeat in{axis_error::kWatchdogTimerExpired | axis_error::kDrvFault,
                       AxisState::kClosedLoopControl, 13, true};
    const Message m = decode_ok(encode(node, in));
    ASSERT_EQ(m.kind, MessageKind::kHeartbeat);
    EXPECT_EQ(m.node_id, node);
    EXPECT_EQ(m.heartbeat.axis_error, in.axis_error);
    EXPECT_EQ(m.heartbeat.axis_state, in.axis_state);
    EXPECT_EQ(m.heartbeat.procedure_result, in.procedure_result);
    EXPECT_EQ(m.heartbeat.trajectory_done, in.trajectory_done);
  }
}

TEST(OdriveRoundTrip, Estop) {
  for (uint8_t node : kNodes) {
    const Message m = decode_ok(encode_estop(node));
    EXPECT_EQ(m.kind, MessageKind::kEstop);
    EXPECT_EQ(m.node_id, node);
  }
}

TEST(OdriveRoundTrip, ErrorStatus) {
  for (uint8_t node : kNodes) {
    const ErrorStatus in{0xDEADBEEF, axis_error::kEstopRequested};
    const Message m = decode_ok(encode(node, in));
    ASSERT_EQ(m.kind, MessageKind::kErrorStatus);
    EXPECT_EQ(m.node_id, node);
    EXPECT_EQ(m.error_status.active_errors, in.active_errors);
    EXPECT_EQ(m.error_status.disarm_reason, in.disarm_reason);
  }
}

TEST(OdriveRoundTrip, SetAxisState) {
  for (uint8_t node : kNodes) {
    for (AxisState state : {AxisState::kUndefined, AxisState::kIdle, AxisState::kClosedLoopControl}) {
      const Message m = decode_ok(encode(node, SetAxisState{state}));
      ASSERT_EQ(m.kind, MessageKind::kSetAxisState);
      EXPECT_EQ(m.node_id, node);
      EXPECT_EQ(m.set_axis_state.requested_state, state);
    }
  }
}

TEST(OdriveRoundTrip, EncoderEstimates) {
  for (uint8_t node : kNodes) {
    const EncoderEstimates in{-1234.5678f, 3.0e-7f};
    const Message m = decode_ok(encode(node, in));
    ASSERT_EQ(m.kind, MessageKind::kEncoderEstimates);
    EXPECT_EQ(m.node_id, node);
    EXPECT_EQ(m.encoder.pos_rev, in.pos_rev);
    EXPECT_EQ(m.encoder.vel_rev_s, in.vel_rev_s);
  }
}

TEST(OdriveRoundTrip, SetControllerMode) {
  for (uint8_t node : kNodes) {
    const SetControllerMode in{ControlMode::kPosition, InputMode::kInactive};
    const Message m = decode_ok(encode(node, in));
    ASSERT_EQ(m.kind, MessageKind::kSetControllerMode);
    EXPECT_EQ(m.node_id, node);
    EXPECT_EQ(m.controller_mode.control_mode, in.control_mode);
    EXPECT_EQ(m.controller_mode.input_mode, in.input_mode);
  }
}

TEST(OdriveRoundTrip, SetInputTorque) {
  for (uint8_t node : kNodes) {
    const Message m = decode_ok(encode(node, SetInputTorque{-0.125f}));
    ASSERT_EQ(m.kind, MessageKind::kSetInputTorque);
    EXPECT_EQ(m.node_id, node);
    EXPECT_EQ(m.input_torque.torque_nm, -0.125f);
  }
}

TEST(OdriveRoundTrip, ClearErrors) {
  for (uint8_t node : kNodes) {
    for (bool identify : {false, true}) {
      const Message m = decode_ok(encode(node, ClearErrors{identify}));
      ASSERT_EQ(m.kind, MessageKind::kClearErrors);
      EXPECT_EQ(m.node_id, node);
      EXPECT_EQ(m.clear_errors.identify, identify);
    }
  }
}

TEST(OdriveRoundTrip, Torques) {
  for (uint8_t node : kNodes) {
    const Torques in{0.75f, -0.5f};
    const Message m = decode_ok(encode(node, in));
    ASSERT_EQ(m.kind, MessageKind::kTorques);
    EXPECT_EQ(m.node_id, node);
    EXPECT_EQ(m.torques.target_nm, in.target_nm);
    EXPECT_EQ(m.torques.estimate_nm, in.estimate_nm);
  }
}

TEST(OdriveRoundTrip, SimSync) {
  const Message m = decode_ok(encode(SimSync{0xFFFFFFFE}));
  ASSERT_EQ(m.kind, MessageKind::kSimSync);
  EXPECT_EQ(m.node_id, 0);
  EXPECT_EQ(m.sim_sync.step, 0xFFFFFFFEu);
}

TEST(OdriveRoundTrip, RequestsOfQueriedMessages) {
  // DLC of an RTR request = DBC length of the requested message.
  const std::array<std::pair<Cmd, uint8_t>, 4> queried = {
      {{Cmd::kHeartbeat, 8}, {Cmd::kGetError, 8}, {Cmd::kGetEncoderEstimates, 8}, {Cmd::kGetTorques, 8}}};
  for (uint8_t node : kNodes) {
    for (const auto& [cmd, dlc] : queried) {
      const CanFrame frame = encode_request(node, cmd);
      EXPECT_TRUE(frame.is_remote);
      EXPECT_EQ(frame.id, make_id(node, cmd));
      EXPECT_EQ(frame.dlc, dlc);
      const Message m = decode_ok(frame);
      ASSERT_EQ(m.kind, MessageKind::kRequest);
      EXPECT_EQ(m.node_id, node);
      EXPECT_EQ(m.request_cmd, cmd);
    }
  }
}

TEST(OdriveRoundTrip, NonFiniteFloatsPassThrough) {
  const float inf = std::numeric_limits<float>::infinity();
  const Message m = decode_ok(encode(1, EncoderEstimates{std::nanf(""), -inf}));
  EXPECT_TRUE(std::isnan(m.encoder.pos_rev));
  EXPECT_EQ(m.encoder.vel_rev_s, -inf);
  EXPECT_EQ(decode_ok(encode(1, SetInputTorque{inf})).input_torque.torque_nm, inf);
}

// ---- golden bytes, derived by hand: ODrive CAN Simple is little-endian,
// float32 is IEEE 754 binary32 (1.5 = 0x3FC00000, -2.25 = 0xC0100000,
// 0.5 = 0x3F000000, -0.5 = 0xBF000000).

TEST(OdriveGoldenBytes, EncoderEstimatesAreTwoLittleEndianFloats) {
  expect_bytes(encode(1, EncoderEstimates{1.5f, -2.25f}), 0x029,
               {0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0x10, 0xC0});
}

TEST(OdriveGoldenBytes, HeartbeatIsErrorStateResultAndDoneFlag) {
  // Axis_Error u32 @0, Axis_State u8 @4, Procedure_Result u8 @5, Trajectory_Done bit 0 of byte 6.
  expect_bytes(encode(2, Heartbeat{axis_error::kEstopRequested, AxisState::kClosedLoopControl, 1, true}),
               0x041, {0x00, 0x00, 0x00, 0x02, 0x08, 0x01, 0x01, 0x00});
}

TEST(OdriveGoldenBytes, GetErrorIsTwoLittleEndianWords) {
  expect_bytes(encode(0, ErrorStatus{0x01020304, 0xA0B0C0D0}), 0x003,
               {0x04, 0x03, 0x02, 0x01, 0xD0, 0xC0, 0xB0, 0xA0});
}

TEST(OdriveGoldenBytes, SetAxisStateIsOneWord) {
  expect_bytes(encode(5, SetAxisState{AxisState::kClosedLoopControl}), 0x0A7, {0x08, 0x00, 0x00, 0x00});
}

TEST(OdriveGoldenBytes, SetControllerModeIsTwoWords) {
  expect_bytes(encode(3, SetControllerMode{ControlMode::kTorque, InputMode::kPassthrough}), 0x06B,
               {0x01, 0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00});
}

TEST(OdriveGoldenBytes, SetInputTorqueIsOneFloat) {
  expect_bytes(encode(kMaxNodeId, SetInputTorque{0.5f}), 0x7EE, {0x00, 0x00, 0x00, 0x3F});
}

TEST(OdriveGoldenBytes, GetTorquesIsTargetThenEstimate) {
  expect_bytes(encode(1, Torques{0.5f, -0.5f}), 0x03C, {0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x00, 0xBF});
}

TEST(OdriveGoldenBytes, ClearErrorsAndEstop) {
  expect_bytes(encode(1, ClearErrors{true}), 0x038, {0x01});
  expect_bytes(encode_estop(1), 0x022, {});
}

TEST(OdriveGoldenBytes, SimSyncIsOneWordAtId0x080) {
  expect_bytes(encode(SimSync{0x01020304}), 0x080, {0x04, 0x03, 0x02, 0x01});
}

TEST(OdriveGoldenBytes, HandMadeFramesDecode) {
  const Message m = decode_ok(data_frame(0x029, {0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0x10, 0xC0}));
  EXPECT_EQ(m.encoder.pos_rev, 1.5f);
  EXPECT_EQ(m.encoder.vel_rev_s, -2.25f);
  // Only bit 0 of byte 6 is the done flag; the other bits are unused.
  const Message hb = decode_ok(data_frame(0x041, {0, 0, 0, 0, 0x01, 0, 0xFE, 0xFF}));
  EXPECT_FALSE(hb.heartbeat.trajectory_done);
}

// ---- every DecodeStatus

DecodeStatus status_of(const CanFrame& frame) {
  Message m;
  m.kind = MessageKind::kTorques;  // must be reset on failure
  const DecodeStatus s = decode(frame, m);
  if (s != DecodeStatus::kOk) {
    EXPECT_EQ(m.kind, MessageKind::kNone) << to_string(s);
  }
  return s;
}

TEST(OdriveDecodeStatus, ExtendedIdIsNotCanSimple) {
  CanFrame frame = encode(1, EncoderEstimates{});
  frame.is_extended = true;
  EXPECT_EQ(status_of(frame), DecodeStatus::kExtendedId);
  frame.is_extended = false;
  frame.id = 0x800;  // beyond 11 bits without the flag
  EXPECT_EQ(status_of(frame), DecodeStatus::kExtendedId);
}

TEST(OdriveDecodeStatus, ErrorFrame) {
  CanFrame frame = encode(1, EncoderEstimates{});
  frame.is_error = true;
  EXPECT_EQ(status_of(frame), DecodeStatus::kErrorFrame);
  frame.is_extended = true;  // python-can's default for error frames
  EXPECT_EQ(status_of(frame), DecodeStatus::kErrorFrame);
}

TEST(OdriveDecodeStatus, UnknownCommand) {
  EXPECT_EQ(status_of(data_frame(make_id(1, Cmd{0x04}), {0, 0, 0, 0})), DecodeStatus::kUnknownCommand);
  EXPECT_EQ(status_of(data_frame(make_id(1, Cmd{0x1F}), {})), DecodeStatus::kUnknownCommand);
  // RTR on a command that is not a query, and on Sim_Sync.
  EXPECT_EQ(status_of(encode_request(1, Cmd::kSetInputTorque)), DecodeStatus::kUnknownCommand);
  EXPECT_EQ(status_of(encode_request(1, Cmd::kEstop)), DecodeStatus::kUnknownCommand);
  CanFrame sync_rtr = encode(SimSync{1});
  sync_rtr.is_remote = true;
  EXPECT_EQ(status_of(sync_rtr), DecodeStatus::kUnknownCommand);
}

TEST(OdriveDecodeStatus, WrongLengthForEveryMessage) {
  const CanFrame frames[] = {encode(1, Heartbeat{}),        encode_estop(1),
                             encode(1, ErrorStatus{}),      encode(1, SetAxisState{}),
                             encode(1, EncoderEstimates{}), encode(1, SetControllerMode{}),
                             encode(1, SetInputTorque{}),   encode(1, ClearErrors{}),
                             encode(1, Torques{}),          encode(SimSync{})};
  for (const CanFrame& good : frames) {
    for (uint8_t dlc = 0; dlc <= 8; ++dlc) {
      if (dlc == good.dlc) continue;
      CanFrame bad = good;
      bad.dlc = dlc;
      Message m;
      EXPECT_EQ(decode(bad, m), DecodeStatus::kWrongLength) << "id " << good.id << " dlc " << int{dlc};
      EXPECT_EQ(m.kind, MessageKind::kNone);
      EXPECT_EQ(m.node_id, good.id == kSimSyncId ? 0 : 1) << "node id is kept for diagnostics";
    }
  }
  CanFrame too_long = encode(1, EncoderEstimates{});
  too_long.dlc = 9;
  EXPECT_EQ(status_of(too_long), DecodeStatus::kWrongLength);
}

TEST(OdriveDecodeStatus, BadEnumValues) {
  // Axis state 13 (ENCODER_HALL_PHASE_CALIBRATION) is the last one ODrive defines.
  EXPECT_EQ(status_of(data_frame(0x001, {0, 0, 0, 0, 13, 0, 0, 0})), DecodeStatus::kOk);
  EXPECT_EQ(status_of(data_frame(0x001, {0, 0, 0, 0, 14, 0, 0, 0})), DecodeStatus::kBadValue);
  EXPECT_EQ(status_of(data_frame(0x007, {13, 0, 0, 0})), DecodeStatus::kOk);
  EXPECT_EQ(status_of(data_frame(0x007, {14, 0, 0, 0})), DecodeStatus::kBadValue);
  EXPECT_EQ(status_of(data_frame(0x007, {0, 0, 0, 1})), DecodeStatus::kBadValue);  // 1 << 24
  // Control mode 0..3, input mode 0..8.
  EXPECT_EQ(status_of(data_frame(0x00B, {3, 0, 0, 0, 8, 0, 0, 0})), DecodeStatus::kOk);
  EXPECT_EQ(status_of(data_frame(0x00B, {4, 0, 0, 0, 1, 0, 0, 0})), DecodeStatus::kBadValue);
  EXPECT_EQ(status_of(data_frame(0x00B, {1, 0, 0, 0, 9, 0, 0, 0})), DecodeStatus::kBadValue);
}

TEST(OdriveDecodeStatus, RequestsAcceptAnyDlc) {
  CanFrame frame = encode_request(1, Cmd::kGetTorques);
  frame.dlc = 0;
  EXPECT_EQ(status_of(frame), DecodeStatus::kOk);
}

TEST(OdriveDecodeStatus, FailureAfterSuccessResetsKind) {
  Message m;
  ASSERT_EQ(decode(encode(1, SetInputTorque{1.0f}), m), DecodeStatus::kOk);
  CanFrame bad = encode(1, SetInputTorque{1.0f});
  bad.dlc = 3;
  EXPECT_EQ(decode(bad, m), DecodeStatus::kWrongLength);
  EXPECT_EQ(m.kind, MessageKind::kNone);
}

TEST(OdriveNames, ComeFromTheDbc) {
  EXPECT_STREQ(to_string(Cmd::kGetEncoderEstimates), "Get_Encoder_Estimates");
  EXPECT_STREQ(to_string(Cmd::kClearErrors), "Clear_Errors");
  EXPECT_STREQ(to_string(Cmd{0x04}), "unknown");
  EXPECT_STREQ(to_string(MessageKind::kSimSync), "Sim_Sync");
  EXPECT_STREQ(to_string(MessageKind::kErrorStatus), "Get_Error");
  EXPECT_STREQ(to_string(MessageKind::kRequest), "request");
  EXPECT_STREQ(to_string(DecodeStatus::kOk), "ok");
  EXPECT_STREQ(to_string(DecodeStatus::kWrongLength), "wrong_length");
}

}  // namespace
}  // namespace armloop::can
