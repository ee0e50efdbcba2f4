// DriveBank::arm() against emulated ODrives over a real UDP CAN bus: the
// command sequence on success, a drive's refusal and both timeouts as clear
// errors, and a Sim_Sync seen while arming reported exactly once.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "app_test_bus.hpp"
#include "armloop/app/drive_bank.hpp"
#include "drive_emulator.hpp"
#include "test_drive_configs.hpp"

namespace armloop::app {
namespace {

using testing::DriveEmulator;
using testing::EmulatedDrive;
using testing::test_drive_configs;

// Both test drives, reporting these motor positions.
std::vector<EmulatedDrive> both_drives() {
  const auto configs = test_drive_configs();
  return {EmulatedDrive{configs[0].node_id, 1.25f, 0.0f}, EmulatedDrive{configs[1].node_id, -0.5f, 0.0f}};
}

// The message of what() when `f` throws std::runtime_error ("" if it does not).
template <typename F>
std::string runtime_error_of(F f) {
  try {
    f();
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(DriveBankArm, ClearsErrorsSelectsTorqueModeThenWaitsForClosedLoop) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  const auto configs = test_drive_configs();
  DriveBank<2> bank(*buses.firmware, configs);
  DriveEmulator drives(*buses.drives, both_drives());

  bank.arm(5.0);

  for (int j = 0; j < 2; ++j) {
    EXPECT_EQ(bank.feedback().axis_state[j], static_cast<uint8_t>(can::AxisState::kClosedLoopControl));
    EXPECT_EQ(bank.feedback().axis_error[j], 0u);
    EXPECT_TRUE(bank.seen_encoder(j));
    // The commands each drive got, in order.
    std::vector<can::MessageKind> kinds;
    const auto received = drives.received_by(configs[j].node_id);
    for (const can::Message& m : received) kinds.push_back(m.kind);
    ASSERT_EQ(kinds, (std::vector<can::MessageKind>{can::MessageKind::kClearErrors,
                                                     can::MessageKind::kSetControllerMode,
                                                     can::MessageKind::kSetAxisState}))
        << "node " << int{configs[j].node_id};
    EXPECT_EQ(received[1].controller_mode.control_mode, can::ControlMode::kTorque);
    EXPECT_EQ(received[1].controller_mode.input_mode, can::InputMode::kPassthrough);
    EXPECT_EQ(received[2].set_axis_state.requested_state, can::AxisState::kClosedLoopControl);
  }
  // The start pose the loop will hold: the drives' positions in joint units.
  EXPECT_DOUBLE_EQ(bank.feedback().q(0), configs[0].mapping.joint_position_rad(1.25));
  EXPECT_DOUBLE_EQ(bank.feedback().q(1), configs[1].mapping.joint_position_rad(-0.5));
  EXPECT_FALSE(bank.take_sync_seen_during_setup()) << "no simulator clock on this bus";
}

TEST(DriveBankArm, ARefusingDriveIsNamedWithItsAxisError) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  DriveBank<2> bank(*buses.firmware, test_drive_configs());
  auto drives_config = both_drives();
  drives_config[1].refuse_closed_loop_with = can::axis_error::kBadConfig;
  DriveEmulator drives(*buses.drives, drives_config);

  const std::string error = runtime_error_of([&] { bank.arm(5.0); });
  EXPECT_TRUE(contains(error, "drive node 9")) << error;
  EXPECT_TRUE(contains(error, "refused CLOSED_LOOP_CONTROL")) << error;
  EXPECT_TRUE(contains(error, "axis_error=0x00000010")) << error;
}

TEST(DriveBankArm, AnErrorHeartbeatFromBeforeClearErrorsIsNotARefusal) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  DriveBank<2> bank(*buses.firmware, test_drive_configs());
  auto drives_config = both_drives();
  drives_config[0].stale_error_before_answer = can::axis_error::kDrvFault;
  DriveEmulator drives(*buses.drives, drives_config);

  bank.arm(5.0);
  EXPECT_EQ(bank.feedback().axis_state[0], static_cast<uint8_t>(can::AxisState::kClosedLoopControl));
  EXPECT_EQ(bank.feedback().axis_error[0], 0u);
}

TEST(DriveBankArm, TimesOutSayingItNeverHeardFromEveryDrive) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  DriveBank<2> bank(*buses.firmware, test_drive_configs());
  DriveEmulator drives(*buses.drives, {both_drives()[0]});  // node 9 is missing

  const std::string error = runtime_error_of([&] { bank.arm(0.2); });
  EXPECT_TRUE(contains(error, "timed out")) << error;
  EXPECT_TRUE(contains(error, "a first encoder estimate and heartbeat from every drive")) << error;
  EXPECT_TRUE(contains(error, buses.firmware->describe())) << "names the bus: " << error;
  EXPECT_TRUE(bank.seen_encoder(0));
  EXPECT_FALSE(bank.seen_encoder(1));
}

TEST(DriveBankArm, TimesOutSayingItWaitedForClosedLoop) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  DriveBank<2> bank(*buses.firmware, test_drive_configs());
  auto drives_config = both_drives();
  drives_config[0].ignore_axis_state_requests = true;
  DriveEmulator drives(*buses.drives, drives_config);

  const std::string error = runtime_error_of([&] { bank.arm(0.3); });
  EXPECT_TRUE(contains(error, "timed out")) << error;
  EXPECT_TRUE(contains(error, "every drive to report CLOSED_LOOP_CONTROL")) << error;
}

TEST(DriveBankArm, SyncSeenWhileArmingIsReportedOnce) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  DriveBank<2> bank(*buses.firmware, test_drive_configs());
  DriveEmulator drives(*buses.drives, both_drives(), /*send_sync_first=*/true, /*sync_step=*/77);

  bank.arm(5.0);
  EXPECT_EQ(bank.counters().sync_frames, 1u);
  EXPECT_EQ(bank.last_sync_step(), 77u);
  EXPECT_TRUE(bank.take_sync_seen_during_setup());
  EXPECT_FALSE(bank.take_sync_seen_during_setup()) << "reported once";
}

}  // namespace
}  // namespace armloop::app
