// DriveBank's receive side, frame by frame straight into consume(): encoder
// estimates in joint units, ages, non-finite rejection, heartbeats, what is
// ignored and what is counted as bad, Sim_Sync; plus the set-up checks.
// No network: the bank sits on a DisconnectedBus, which also shows that
// consume() never sends.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

#include "armloop/app/drive_bank.hpp"
#include "armloop/can/odrive_protocol.hpp"
#include "disconnected_bus.hpp"
#include "test_drive_configs.hpp"

namespace armloop::app {
namespace {

using testing::DisconnectedBus;
using testing::test_drive_configs;

constexpr double kTwoPi = 6.283185307179586;
constexpr uint32_t kNeverHeard = std::numeric_limits<uint32_t>::max();
// The nodes of test_drive_configs() and one that is not ours.
constexpr uint8_t kNode0 = 3, kNode1 = 9, kOtherNode = 5;

io::CanFrame encoder(uint8_t node, float pos_rev, float vel_rev_s) {
  return can::encode(node, can::EncoderEstimates{pos_rev, vel_rev_s});
}
io::CanFrame heartbeat(uint8_t node, uint32_t error, can::AxisState state) {
  return can::encode(node, can::Heartbeat{error, state, 0, false});
}

class DriveBankFeedback : public ::testing::Test {
 protected:
  DisconnectedBus bus;
  DriveBank<2> bank{bus, test_drive_configs()};

  void TearDown() override { EXPECT_EQ(bus.counters().tx_failed, 0u) << "receiving sent something"; }
};

TEST_F(DriveBankFeedback, NothingHeardYetIsInfinitelyOld) {
  for (int j = 0; j < 2; ++j) {
    EXPECT_EQ(bank.feedback().encoder_age_ticks[j], kNeverHeard);
    EXPECT_EQ(bank.feedback().heartbeat_age_ticks[j], kNeverHeard);
    EXPECT_FALSE(bank.seen_encoder(j));
    EXPECT_FALSE(bank.seen_heartbeat(j));
  }
  bank.begin_tick();
  EXPECT_EQ(bank.feedback().encoder_age_ticks[0], kNeverHeard) << "the age saturates, it never wraps to 0";
}

TEST_F(DriveBankFeedback, EncoderEstimatesAreMappedToJointUnits) {
  EXPECT_FALSE(bank.consume(encoder(kNode0, 1.25f, 2.0f)));
  EXPECT_FALSE(bank.consume(encoder(kNode1, -0.5f, -4.0f)));

  // q = direction * (pos - zero) * 2 pi / gear, dq = direction * vel * 2 pi / gear
  EXPECT_DOUBLE_EQ(bank.feedback().q(0), -1.0 * (1.25 - 0.25) * kTwoPi / 2.5);
  EXPECT_DOUBLE_EQ(bank.feedback().dq(0), -1.0 * 2.0 * kTwoPi / 2.5);
  EXPECT_DOUBLE_EQ(bank.feedback().q(1), (-0.5 + 1.5) * kTwoPi / 10.0);
  EXPECT_DOUBLE_EQ(bank.feedback().dq(1), -4.0 * kTwoPi / 10.0);
  EXPECT_TRUE(bank.seen_encoder(0));
  EXPECT_TRUE(bank.seen_encoder(1));
  EXPECT_EQ(bank.counters().encoder_frames, 2u);
}

TEST_F(DriveBankFeedback, AgesCountTicksAndFreshDataResetsThem) {
  bank.consume(encoder(kNode0, 0.0f, 0.0f));
  bank.consume(heartbeat(kNode0, 0, can::AxisState::kClosedLoopControl));
  EXPECT_EQ(bank.feedback().encoder_age_ticks[0], 0u);
  EXPECT_EQ(bank.feedback().heartbeat_age_ticks[0], 0u);

  for (uint32_t tick = 1; tick <= 3; ++tick) {
    bank.begin_tick();
    EXPECT_EQ(bank.feedback().encoder_age_ticks[0], tick);
    EXPECT_EQ(bank.feedback().heartbeat_age_ticks[0], tick);
  }
  bank.consume(encoder(kNode0, 0.1f, 0.0f));
  EXPECT_EQ(bank.feedback().encoder_age_ticks[0], 0u);
  EXPECT_EQ(bank.feedback().heartbeat_age_ticks[0], 3u) << "each kind has its own age";
  bank.consume(heartbeat(kNode0, 0, can::AxisState::kClosedLoopControl));
  EXPECT_EQ(bank.feedback().heartbeat_age_ticks[0], 0u);
  EXPECT_EQ(bank.feedback().encoder_age_ticks[1], kNeverHeard) << "the other joint heard nothing";
}

class DriveBankNonFinite : public DriveBankFeedback,
                           public ::testing::WithParamInterface<std::pair<float, float>> {};

TEST_P(DriveBankNonFinite, EstimateIsRejectedTheLastValidValueKeptAndItsAgeGrows) {
  bank.consume(encoder(kNode1, 0.5f, 1.0f));
  const double q_before = bank.feedback().q(1), dq_before = bank.feedback().dq(1);
  bank.begin_tick();

  const auto [pos, vel] = GetParam();
  EXPECT_FALSE(bank.consume(encoder(kNode1, pos, vel)));
  EXPECT_EQ(bank.feedback().q(1), q_before);
  EXPECT_EQ(bank.feedback().dq(1), dq_before);
  EXPECT_EQ(bank.feedback().encoder_age_ticks[1], 1u);
  EXPECT_TRUE(bank.feedback().rejected_nonfinite[1]);
  EXPECT_FALSE(bank.feedback().rejected_nonfinite[0]);
  EXPECT_EQ(bank.counters().rejected_nonfinite, 1u);
  EXPECT_EQ(bank.counters().encoder_frames, 1u);

  bank.begin_tick();
  EXPECT_FALSE(bank.feedback().rejected_nonfinite[1]) << "the flag is per tick";
  EXPECT_EQ(bank.feedback().encoder_age_ticks[1], 2u);
}

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
INSTANTIATE_TEST_SUITE_P(NanOrInf, DriveBankNonFinite,
                         ::testing::Values(std::make_pair(kNan, 0.0f), std::make_pair(kInf, 0.0f),
                                           std::make_pair(0.0f, kNan), std::make_pair(0.0f, -kInf)));

TEST_F(DriveBankFeedback, NonFiniteEstimateBeforeAnyValidOneLeavesTheJointUnheard) {
  bank.consume(encoder(kNode0, kNan, 0.0f));
  EXPECT_FALSE(bank.seen_encoder(0));
  EXPECT_EQ(bank.feedback().encoder_age_ticks[0], kNeverHeard);
  EXPECT_EQ(bank.feedback().q(0), 0.0);
}

TEST_F(DriveBankFeedback, HeartbeatsUpdateStateAndError) {
  bank.consume(heartbeat(kNode1, can::axis_error::kDrvFault, can::AxisState::kClosedLoopControl));
  EXPECT_EQ(bank.feedback().axis_error[1], can::axis_error::kDrvFault);
  EXPECT_EQ(bank.feedback().axis_state[1], static_cast<uint8_t>(can::AxisState::kClosedLoopControl));
  EXPECT_EQ(bank.feedback().heartbeat_age_ticks[1], 0u);
  EXPECT_TRUE(bank.seen_heartbeat(1));
  EXPECT_FALSE(bank.seen_encoder(1)) << "a heartbeat is not an encoder estimate";
  EXPECT_EQ(bank.feedback().axis_state[0], 0u) << "joint 0 untouched";

  bank.consume(heartbeat(kNode1, 0, can::AxisState::kIdle));
  EXPECT_EQ(bank.feedback().axis_error[1], 0u) << "the latest heartbeat wins";
  EXPECT_EQ(bank.feedback().axis_state[1], static_cast<uint8_t>(can::AxisState::kIdle));
  EXPECT_EQ(bank.counters().heartbeats, 2u);
}

TEST_F(DriveBankFeedback, ErrorStatusRepliesLandPerJoint) {
  bank.consume(can::encode(kNode0, can::ErrorStatus{can::axis_error::kMotorOverTemp, can::axis_error::kDrvFault}));
  EXPECT_EQ(bank.error_status(0).active_errors, can::axis_error::kMotorOverTemp);
  EXPECT_EQ(bank.error_status(0).disarm_reason, can::axis_error::kDrvFault);
  EXPECT_EQ(bank.error_status(1).active_errors, 0u);
}

TEST_F(DriveBankFeedback, FramesOfOtherNodesAreIgnored) {
  EXPECT_FALSE(bank.consume(encoder(kOtherNode, 1.0f, 1.0f)));
  EXPECT_FALSE(bank.consume(heartbeat(kOtherNode, can::axis_error::kDrvFault, can::AxisState::kIdle)));
  EXPECT_EQ(bank.counters().ignored_frames, 2u);
  EXPECT_EQ(bank.counters().encoder_frames, 0u);
  EXPECT_EQ(bank.counters().heartbeats, 0u);
  EXPECT_FALSE(bank.seen_encoder(0));
  EXPECT_FALSE(bank.seen_encoder(1));
  EXPECT_EQ(bank.feedback().axis_error[0], 0u);
  EXPECT_EQ(bank.feedback().axis_error[1], 0u);
}

TEST_F(DriveBankFeedback, CommandsAndRequestsOnTheBusAreIgnored) {
  // Every node sees every frame: the host's own commands and RTR requests
  // (ours or another host's) come back as traffic that is not feedback.
  bank.consume(can::encode(kNode0, can::SetInputTorque{1.0f}));
  bank.consume(can::encode_estop(kNode1));
  bank.consume(can::encode(kNode0, can::SetAxisState{can::AxisState::kClosedLoopControl}));
  bank.consume(can::encode_request(kNode1, can::Cmd::kGetEncoderEstimates));
  bank.consume(can::encode(kNode0, can::Torques{1.0f, 1.0f}));
  EXPECT_EQ(bank.counters().ignored_frames, 5u);
  EXPECT_EQ(bank.counters().bad_frames, 0u);
  EXPECT_FALSE(bank.seen_encoder(0));
}

TEST_F(DriveBankFeedback, UnknownCommandsAndExtendedIdsAreIgnoredNotBad) {
  io::CanFrame unknown;
  unknown.id = can::make_id(kNode0, static_cast<can::Cmd>(0x1F));  // not in the DBC
  unknown.dlc = 8;
  io::CanFrame extended = encoder(kNode0, 1.0f, 0.0f);
  extended.is_extended = true;  // same bits as a 29-bit id: not CAN Simple
  EXPECT_FALSE(bank.consume(unknown));
  EXPECT_FALSE(bank.consume(extended));
  EXPECT_EQ(bank.counters().ignored_frames, 2u);
  EXPECT_EQ(bank.counters().bad_frames, 0u);
  EXPECT_FALSE(bank.seen_encoder(0));
}

TEST_F(DriveBankFeedback, WrongLengthFramesOfOurNodesAreBad) {
  bank.consume(encoder(kNode0, 0.5f, 0.0f));
  const double q_before = bank.feedback().q(0);

  io::CanFrame short_encoder = encoder(kNode0, 1.0f, 0.0f);
  short_encoder.dlc = 7;
  io::CanFrame short_heartbeat = heartbeat(kNode1, 0, can::AxisState::kClosedLoopControl);
  short_heartbeat.dlc = 5;
  io::CanFrame empty_heartbeat = heartbeat(kNode1, 0, can::AxisState::kClosedLoopControl);
  empty_heartbeat.dlc = 0;
  EXPECT_FALSE(bank.consume(short_encoder));
  EXPECT_FALSE(bank.consume(short_heartbeat));
  EXPECT_FALSE(bank.consume(empty_heartbeat));

  EXPECT_EQ(bank.counters().bad_frames, 3u);
  EXPECT_EQ(bank.feedback().q(0), q_before);
  EXPECT_FALSE(bank.seen_heartbeat(1));
  EXPECT_EQ(bank.counters().encoder_frames, 1u);
}

TEST_F(DriveBankFeedback, OutOfRangeValuesOfOurNodesAreBad) {
  io::CanFrame frame = heartbeat(kNode0, 0, can::AxisState::kIdle);
  frame.data[4] = 0xFF;  // Axis_State: beyond every state ODrive defines
  EXPECT_FALSE(bank.consume(frame));
  EXPECT_EQ(bank.counters().bad_frames, 1u);
  EXPECT_FALSE(bank.seen_heartbeat(0));
}

TEST_F(DriveBankFeedback, WrongLengthFramesOfOtherNodesAreIgnored) {
  io::CanFrame frame = encoder(kOtherNode, 1.0f, 0.0f);
  frame.dlc = 3;
  bank.consume(frame);
  EXPECT_EQ(bank.counters().bad_frames, 0u);
  EXPECT_EQ(bank.counters().ignored_frames, 1u);
}

TEST_F(DriveBankFeedback, ErrorFramesAreCountedAsSuch) {
  io::CanFrame error;
  error.is_error = true;
  error.id = 0x004;  // an error class, not a node
  error.dlc = 8;
  EXPECT_FALSE(bank.consume(error));
  EXPECT_EQ(bank.counters().error_frames, 1u);
  EXPECT_EQ(bank.counters().bad_frames, 0u);
  EXPECT_EQ(bank.counters().ignored_frames, 0u);
}

TEST_F(DriveBankFeedback, SimSyncReturnsTrueAndRecordsItsStep) {
  EXPECT_EQ(bank.last_sync_step(), 0u);
  EXPECT_TRUE(bank.consume(can::encode(can::SimSync{1234})));
  EXPECT_EQ(bank.last_sync_step(), 1234u);
  EXPECT_TRUE(bank.consume(can::encode(can::SimSync{0xFFFFFFFFu})));
  EXPECT_EQ(bank.last_sync_step(), 0xFFFFFFFFu);
  EXPECT_EQ(bank.counters().sync_frames, 2u);
  EXPECT_FALSE(bank.consume(encoder(kNode0, 0.0f, 0.0f))) << "only Sim_Sync ends a lockstep drain";
}

// ---- set-up checks and the send side's failure counting (no network needed).

TEST(DriveBankSetUp, RejectsNodeIdsBeyond63) {
  DisconnectedBus bus;
  auto configs = test_drive_configs();
  configs[1].node_id = 64;
  try {
    DriveBank<2> bank(bus, configs);
    FAIL() << "accepted node id 64";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("drive 1: node id 64"), std::string::npos) << e.what();
  }
}

TEST(DriveBankSetUp, RejectsANodeIdUsedTwice) {
  DisconnectedBus bus;
  auto configs = test_drive_configs();
  configs[1].node_id = configs[0].node_id;
  try {
    DriveBank<2> bank(bus, configs);
    FAIL() << "accepted a node id twice";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("used twice"), std::string::npos) << e.what();
  }
}

TEST(DriveBankSetUp, RejectsABadMapping) {
  DisconnectedBus bus;
  auto configs = test_drive_configs();
  configs[0].mapping.gear_ratio = 0.0;
  EXPECT_THROW(DriveBank<2>(bus, configs), std::invalid_argument);
  configs = test_drive_configs();
  configs[1].mapping.direction = 0;
  EXPECT_THROW(DriveBank<2>(bus, configs), std::invalid_argument);
}

TEST(DriveBankSetUp, SendsTheBusRefusesAreCounted) {
  DisconnectedBus bus;
  DriveBank<2> bank(bus, test_drive_configs());
  bank.send_torques(Vec2(1.0, 2.0));
  bank.send_estop();
  bank.send_axis_state(can::AxisState::kIdle);
  bank.request_error_status(0);
  EXPECT_EQ(bank.counters().tx_failed, 7u);  // 2 + 2 + 2 + 1, nothing thrown
}

}  // namespace
}  // namespace armloop::app
