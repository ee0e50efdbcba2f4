// The emulated ODrive axis, frame by frame: host frames in (encoded with the
// real codec), what it sends and the torque it applies out.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "armloop/can/odrive_protocol.hpp"
#include "armloop/sim/odrive_axis.hpp"

namespace armloop::sim {
namespace {

using can::AxisState;
using can::Cmd;
using can::MessageKind;
using can::ProcedureResult;
namespace axis_error = can::axis_error;

constexpr uint8_t kNode = 3;

class Drive {
 public:
  explicit Drive(OdriveAxisConfig config = make_config()) : axis(config) {}

  static OdriveAxisConfig make_config() {
    OdriveAxisConfig c;
    c.node_id = kNode;
    return c;
  }

  // Decodes `frame` as the engine does and hands it to the axis.
  bool feed(const can::CanFrame& frame) {
    can::Message msg;
    EXPECT_EQ(can::decode(frame, msg), can::DecodeStatus::kOk);
    return axis.handle(msg, now_s, out);
  }
  void arm_in_torque_mode() {
    feed(can::encode(kNode, can::SetControllerMode{can::ControlMode::kTorque, can::InputMode::kPassthrough}));
    feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
    ASSERT_EQ(axis.state(), AxisState::kClosedLoopControl);
    sent();
  }
  void torque(float nm) { feed(can::encode(kNode, can::SetInputTorque{nm})); }

  // Everything the axis put in its outbox since the last call, decoded.
  std::vector<can::Message> sent() {
    std::vector<can::Message> msgs;
    for (int i = 0; i < out.count; ++i) {
      can::Message m;
      EXPECT_EQ(can::decode(out.frames[i], m), can::DecodeStatus::kOk);
      msgs.push_back(m);
    }
    out.clear();
    return msgs;
  }

  OdriveAxis axis;
  FrameOutbox out;
  double now_s = 0.0;
};

TEST(OdriveAxis, PowersUpIdleInPositionModeWithoutTorque) {
  Drive d;
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_FALSE(d.axis.armed_once());
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  d.torque(2.0f);
  // Armed, but in the power-up POSITION mode, which this drive does not emulate.
  EXPECT_EQ(d.axis.state(), AxisState::kClosedLoopControl);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
}

TEST(OdriveAxis, ArmingSendsAHeartbeatAtOnce) {
  Drive d;
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  const auto msgs = d.sent();
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(msgs[0].kind, MessageKind::kHeartbeat);
  EXPECT_EQ(msgs[0].node_id, kNode);
  EXPECT_EQ(msgs[0].heartbeat.axis_state, AxisState::kClosedLoopControl);
  EXPECT_EQ(msgs[0].heartbeat.axis_error, 0u);
  EXPECT_EQ(msgs[0].heartbeat.procedure_result, static_cast<uint8_t>(ProcedureResult::kBusy));
  EXPECT_TRUE(d.axis.armed_once());
  // Asking again changes nothing and says nothing.
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  EXPECT_TRUE(d.sent().empty());
}

TEST(OdriveAxis, OnlyTorquePassthroughAppliesTorque) {
  Drive d;
  d.arm_in_torque_mode();
  d.torque(1.5f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 1.5);
  const can::SetControllerMode others[] = {
      {can::ControlMode::kVelocity, can::InputMode::kPassthrough},
      {can::ControlMode::kPosition, can::InputMode::kPassthrough},
      {can::ControlMode::kVoltage, can::InputMode::kPassthrough},
      {can::ControlMode::kTorque, can::InputMode::kInactive},
  };
  for (const auto& mode : others) {
    d.feed(can::encode(kNode, mode));
    EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0) << static_cast<int>(mode.control_mode);
  }
  d.feed(can::encode(kNode, can::SetControllerMode{can::ControlMode::kTorque, can::InputMode::kPassthrough}));
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 1.5);  // the held command is back
}

TEST(OdriveAxis, MotorTorqueReachesTheJointThroughTheMapping) {
  OdriveAxisConfig c = Drive::make_config();
  c.mapping = can::DriveMapping{9.0, -1, 0.25};
  Drive d(c);
  d.arm_in_torque_mode();
  d.torque(2.0f);
  EXPECT_DOUBLE_EQ(d.axis.applied_joint_torque_nm(), -18.0);
}

TEST(OdriveAxis, HoldsTheLastTorqueUntilTheNextCommand) {
  Drive d;
  d.arm_in_torque_mode();
  d.torque(0.75f);
  for (int k = 0; k < 50; ++k) {
    d.now_s += 1e-3;
    d.axis.update(d.now_s, d.out);
    EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.75);
  }
  d.torque(-0.25f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), -0.25);
}

TEST(OdriveAxis, TorqueLimitClampsOnTheMotorSide) {
  OdriveAxisConfig c = Drive::make_config();
  c.torque_limit_nm = 0.5;
  c.mapping.gear_ratio = 10.0;
  Drive d(c);
  d.arm_in_torque_mode();
  d.torque(3.0f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.5);
  EXPECT_DOUBLE_EQ(d.axis.applied_joint_torque_nm(), 5.0);
  d.torque(-3.0f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), -0.5);
  d.torque(0.25f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.25);
}

TEST(OdriveAxis, DropsNonFiniteTorqueCommands) {
  Drive d;
  d.arm_in_torque_mode();
  d.torque(0.5f);
  d.torque(std::numeric_limits<float>::quiet_NaN());
  d.torque(std::numeric_limits<float>::infinity());
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.5);
  EXPECT_EQ(d.axis.counters().rejected_nonfinite_torque, 2u);
  EXPECT_EQ(d.axis.counters().torque_commands, 3u);
}

TEST(OdriveAxis, ArmingAndDisarmingForgetTheHeldTorque) {
  Drive d;
  d.feed(can::encode(kNode, can::SetControllerMode{can::ControlMode::kTorque, can::InputMode::kPassthrough}));
  d.torque(1.0f);  // sent while idle
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
  d.torque(1.0f);
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kIdle}));
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
}

TEST(OdriveAxis, IdleRequestDisarmsAndReportsCancelled) {
  Drive d;
  d.arm_in_torque_mode();
  d.torque(1.0f);
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kIdle}));
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
  EXPECT_TRUE(d.axis.armed_once());
  EXPECT_TRUE(d.axis.idle_requested());
  const auto msgs = d.sent();
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(msgs[0].heartbeat.axis_state, AxisState::kIdle);
  EXPECT_EQ(msgs[0].heartbeat.procedure_result, static_cast<uint8_t>(ProcedureResult::kCancelled));
  EXPECT_EQ(msgs[0].heartbeat.axis_error, 0u);
}

TEST(OdriveAxis, EstopDisarmsLatchesTheErrorAndZeroesTorque) {
  Drive d;
  d.arm_in_torque_mode();
  d.torque(1.0f);
  d.feed(can::encode_estop(kNode));
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
  EXPECT_EQ(d.axis.active_errors(), axis_error::kEstopRequested);
  EXPECT_EQ(d.axis.disarm_reason(), axis_error::kEstopRequested);
  const auto msgs = d.sent();
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(msgs[0].heartbeat.axis_error, axis_error::kEstopRequested);
  EXPECT_EQ(msgs[0].heartbeat.procedure_result, static_cast<uint8_t>(ProcedureResult::kDisarmed));
  // Torque commands after the e-stop do nothing.
  d.torque(1.0f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
  // Disarmed, but not asked to stop: until the host says IDLE itself.
  EXPECT_FALSE(d.axis.idle_requested());
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kIdle}));
  EXPECT_TRUE(d.axis.idle_requested());
  EXPECT_TRUE(d.sent().empty());  // no state change, no heartbeat
}

TEST(OdriveAxis, ArmingClearsAnEarlierIdleRequest) {
  Drive d;
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kIdle}));
  EXPECT_TRUE(d.axis.idle_requested());
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  EXPECT_FALSE(d.axis.idle_requested());
}

TEST(OdriveAxis, RefusesToArmWhileErrorsAreActiveUntilCleared) {
  Drive d;
  d.feed(can::encode_estop(kNode));
  d.sent();
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_EQ(d.axis.procedure_result(), ProcedureResult::kDisarmed);
  EXPECT_EQ(d.axis.counters().arm_refusals, 1u);
  EXPECT_FALSE(d.axis.armed_once());
  const auto refusal = d.sent();
  ASSERT_EQ(refusal.size(), 1u);  // the host learns at once, and why
  EXPECT_EQ(refusal[0].heartbeat.axis_state, AxisState::kIdle);
  EXPECT_EQ(refusal[0].heartbeat.axis_error, axis_error::kEstopRequested);

  d.feed(can::encode(kNode, can::ClearErrors{}));
  EXPECT_EQ(d.axis.active_errors(), 0u);
  EXPECT_EQ(d.axis.disarm_reason(), 0u);
  d.feed(can::encode(kNode, can::SetAxisState{AxisState::kClosedLoopControl}));
  EXPECT_EQ(d.axis.state(), AxisState::kClosedLoopControl);
}

TEST(OdriveAxis, WatchdogDisarmsWhenTorqueCommandsStop) {
  OdriveAxisConfig c = Drive::make_config();
  c.watchdog_timeout_s = 0.1;
  Drive d(c);
  d.now_s = 1.0;
  d.arm_in_torque_mode();  // the watchdog starts when the axis arms
  d.axis.update(1.099, d.out);
  EXPECT_EQ(d.axis.state(), AxisState::kClosedLoopControl);
  d.now_s = 1.05;
  d.torque(0.5f);  // feeds it
  d.axis.update(1.149, d.out);
  EXPECT_EQ(d.axis.state(), AxisState::kClosedLoopControl);
  d.axis.update(1.151, d.out);
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_EQ(d.axis.active_errors(), axis_error::kWatchdogTimerExpired);
  EXPECT_EQ(d.axis.disarm_reason(), axis_error::kWatchdogTimerExpired);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
  EXPECT_EQ(d.axis.counters().watchdog_trips, 1u);
  const auto msgs = d.sent();
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(msgs[0].heartbeat.axis_error, axis_error::kWatchdogTimerExpired);
}

TEST(OdriveAxis, WatchdogZeroIsOffAndIdleAxesAreNotWatched) {
  OdriveAxisConfig c = Drive::make_config();
  c.watchdog_timeout_s = 0.0;
  Drive off(c);
  off.arm_in_torque_mode();
  off.axis.update(1000.0, off.out);
  EXPECT_EQ(off.axis.state(), AxisState::kClosedLoopControl);

  Drive idle;
  idle.axis.update(1000.0, idle.out);
  EXPECT_EQ(idle.axis.active_errors(), 0u);
}

TEST(OdriveAxis, AnswersRtrRequests) {
  OdriveAxisConfig c = Drive::make_config();
  c.mapping = can::DriveMapping{2.0, -1, 0.5};
  Drive d(c);
  d.arm_in_torque_mode();
  d.torque(0.25f);
  d.axis.set_measured(1.0, -3.0);

  d.feed(can::encode_request(kNode, Cmd::kHeartbeat));
  d.feed(can::encode_request(kNode, Cmd::kGetEncoderEstimates));
  d.feed(can::encode_request(kNode, Cmd::kGetTorques));
  d.feed(can::encode_request(kNode, Cmd::kGetError));
  const auto msgs = d.sent();
  ASSERT_EQ(msgs.size(), 4u);
  EXPECT_EQ(msgs[0].kind, MessageKind::kHeartbeat);
  EXPECT_EQ(msgs[0].heartbeat.axis_state, AxisState::kClosedLoopControl);
  ASSERT_EQ(msgs[1].kind, MessageKind::kEncoderEstimates);
  EXPECT_FLOAT_EQ(msgs[1].encoder.pos_rev, static_cast<float>(c.mapping.motor_position_rev(1.0)));
  EXPECT_FLOAT_EQ(msgs[1].encoder.vel_rev_s, static_cast<float>(c.mapping.motor_velocity_rev_s(-3.0)));
  // Round trip through the firmware's mapping gives the joint state back.
  EXPECT_NEAR(c.mapping.joint_position_rad(msgs[1].encoder.pos_rev), 1.0, 1e-6);
  ASSERT_EQ(msgs[2].kind, MessageKind::kTorques);
  EXPECT_EQ(msgs[2].torques.target_nm, 0.25f);
  EXPECT_EQ(msgs[2].torques.estimate_nm, 0.25f);
  ASSERT_EQ(msgs[3].kind, MessageKind::kErrorStatus);
  EXPECT_EQ(msgs[3].error_status.active_errors, 0u);

  d.feed(can::encode_estop(kNode));
  d.sent();
  d.feed(can::encode_request(kNode, Cmd::kGetError));
  d.feed(can::encode_request(kNode, Cmd::kGetTorques));
  const auto after = d.sent();
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[0].error_status.active_errors, axis_error::kEstopRequested);
  EXPECT_EQ(after[0].error_status.disarm_reason, axis_error::kEstopRequested);
  EXPECT_EQ(after[1].torques.estimate_nm, 0.0f);
}

TEST(OdriveAxis, IgnoresOtherNodesSyncAndDriveTraffic) {
  Drive d;
  EXPECT_FALSE(d.feed(can::encode(kNode + 1, can::SetAxisState{AxisState::kClosedLoopControl})));
  EXPECT_FALSE(d.feed(can::encode_estop(kNode + 1)));
  EXPECT_FALSE(d.feed(can::encode(can::SimSync{7})));
  // What a drive itself sends (another drive's, or our own looped back).
  EXPECT_FALSE(d.feed(can::encode(kNode, can::Heartbeat{})));
  EXPECT_FALSE(d.feed(can::encode(kNode, can::EncoderEstimates{1.0f, 2.0f})));
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_EQ(d.axis.active_errors(), 0u);
  EXPECT_TRUE(d.sent().empty());
  EXPECT_EQ(d.axis.counters().commands, 0u);
}

TEST(OdriveAxis, SilencedAxisObeysButSendsNothing) {
  Drive d;
  d.axis.set_silenced(true);
  d.arm_in_torque_mode();
  d.torque(0.5f);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.5);
  d.feed(can::encode_request(kNode, Cmd::kHeartbeat));
  d.axis.emit_heartbeat(d.out);
  d.axis.emit_encoder_estimates(d.out);
  d.feed(can::encode_estop(kNode));
  EXPECT_EQ(d.out.count, 0);
  EXPECT_EQ(d.axis.counters().suppressed_frames, 5u);  // arm + RTR + 2 cyclic + e-stop heartbeats
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
}

TEST(OdriveAxis, NanInjectionCorruptsExactlyTheNextCountEncoderFrames) {
  Drive d;
  d.axis.set_measured(0.5, 1.0);
  d.axis.corrupt_next_encoder_positions(2);
  for (int i = 0; i < 3; ++i) d.axis.emit_encoder_estimates(d.out);
  const auto msgs = d.sent();
  ASSERT_EQ(msgs.size(), 3u);
  EXPECT_TRUE(std::isnan(msgs[0].encoder.pos_rev));
  EXPECT_TRUE(std::isnan(msgs[1].encoder.pos_rev));
  EXPECT_FALSE(std::isnan(msgs[2].encoder.pos_rev));
  for (const auto& m : msgs) EXPECT_TRUE(std::isfinite(m.encoder.vel_rev_s));
}

TEST(OdriveAxis, InjectedDriveFaultDisarms) {
  Drive d;
  d.arm_in_torque_mode();
  d.torque(1.0f);
  d.axis.inject_error(axis_error::kDrvFault, d.out);
  EXPECT_EQ(d.axis.state(), AxisState::kIdle);
  EXPECT_EQ(d.axis.active_errors(), axis_error::kDrvFault);
  EXPECT_EQ(d.axis.applied_motor_torque_nm(), 0.0);
  ASSERT_EQ(d.sent().size(), 1u);
}

TEST(OdriveAxisConfig, RejectsBadValues) {
  OdriveAxisConfig c;
  c.torque_limit_nm = 0.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = OdriveAxisConfig{};
  c.node_id = 64;
  EXPECT_THROW(OdriveAxis{c}, std::invalid_argument);
  c = OdriveAxisConfig{};
  c.watchdog_timeout_s = -1.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  c = OdriveAxisConfig{};
  c.mapping.gear_ratio = 0.0;
  EXPECT_THROW(c.validate(), std::invalid_argument);
  EXPECT_NO_THROW(OdriveAxisConfig{}.validate());
}

}  // namespace
}  // namespace armloop::sim
