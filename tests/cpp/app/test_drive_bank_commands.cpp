// DriveBank's send side over a real UDP CAN bus: the bank on one endpoint,
// the test listening as the drives on the other. Torques are converted to
// motor torque per node; e-stop, axis state and Get_Error reach their nodes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "app_test_bus.hpp"
#include "armloop/app/drive_bank.hpp"
#include "test_drive_configs.hpp"

namespace armloop::app {
namespace {

using testing::receive_messages;
using testing::test_drive_configs;

// The message of `kind` addressed to `node`, or nullptr.
const can::Message* find(const std::vector<can::Message>& msgs, can::MessageKind kind, uint8_t node) {
  const auto it = std::find_if(msgs.begin(), msgs.end(),
                               [&](const can::Message& m) { return m.kind == kind && m.node_id == node; });
  return it == msgs.end() ? nullptr : &*it;
}

TEST(DriveBankCommands, TorqueIsSentAsMotorTorquePerNode) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  const auto configs = test_drive_configs();
  DriveBank<2> bank(*buses.firmware, configs);
  const uint64_t sent_before = buses.firmware->counters().tx_frames;  // the bus check's probe

  bank.send_torques(Vec2(10.0, -4.0));
  const auto msgs = receive_messages(*buses.drives, 2);
  ASSERT_EQ(msgs.size(), 2u);
  const can::Message* joint0 = find(msgs, can::MessageKind::kSetInputTorque, configs[0].node_id);
  const can::Message* joint1 = find(msgs, can::MessageKind::kSetInputTorque, configs[1].node_id);
  ASSERT_NE(joint0, nullptr);
  ASSERT_NE(joint1, nullptr);
  // tau_motor = direction * tau_joint / gear
  EXPECT_FLOAT_EQ(joint0->input_torque.torque_nm, static_cast<float>(-1.0 * 10.0 / 2.5));
  EXPECT_FLOAT_EQ(joint1->input_torque.torque_nm, static_cast<float>(+1.0 * -4.0 / 10.0));
  EXPECT_EQ(buses.firmware->counters().tx_frames - sent_before, 2u) << "one frame per drive, nothing else";
  EXPECT_EQ(bank.counters().tx_failed, 0u);
}

TEST(DriveBankCommands, EstopReachesEveryDrive) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  const auto configs = test_drive_configs();
  DriveBank<2> bank(*buses.firmware, configs);

  bank.send_estop();
  const auto msgs = receive_messages(*buses.drives, 2);
  ASSERT_EQ(msgs.size(), 2u);
  for (const DriveConfig& d : configs) {
    EXPECT_NE(find(msgs, can::MessageKind::kEstop, d.node_id), nullptr) << "node " << int{d.node_id};
  }
}

TEST(DriveBankCommands, AxisStateReachesEveryDrive) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  const auto configs = test_drive_configs();
  DriveBank<2> bank(*buses.firmware, configs);

  bank.send_axis_state(can::AxisState::kIdle);
  const auto msgs = receive_messages(*buses.drives, 2);
  ASSERT_EQ(msgs.size(), 2u);
  for (const DriveConfig& d : configs) {
    const can::Message* m = find(msgs, can::MessageKind::kSetAxisState, d.node_id);
    ASSERT_NE(m, nullptr) << "node " << int{d.node_id};
    EXPECT_EQ(m->set_axis_state.requested_state, can::AxisState::kIdle);
  }
}

TEST(DriveBankCommands, ErrorStatusIsRequestedFromThatDriveOnly) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  const auto configs = test_drive_configs();
  DriveBank<2> bank(*buses.firmware, configs);
  const uint64_t sent_before = buses.firmware->counters().tx_frames;

  bank.request_error_status(1);
  const auto msgs = receive_messages(*buses.drives, 1);
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_EQ(msgs[0].kind, can::MessageKind::kRequest);
  EXPECT_EQ(msgs[0].request_cmd, can::Cmd::kGetError);
  EXPECT_EQ(msgs[0].node_id, configs[1].node_id);
  EXPECT_EQ(buses.firmware->counters().tx_frames - sent_before, 1u);
}

}  // namespace
}  // namespace armloop::app
