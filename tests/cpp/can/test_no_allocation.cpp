// encode/decode run inside the real-time tick: they must never allocate.
#include <gtest/gtest.h>

#include "armloop/can/odrive_protocol.hpp"
#include "malloc_guard.hpp"

namespace armloop::can {
namespace {

TEST(OdriveNoAllocation, EncodeAndDecodeEveryMessage) {
  Message m;
  uint64_t decoded = 0;
  armloop::testing::MallocGuard guard;
  for (uint32_t i = 0; i < 1000; ++i) {
    const auto node = static_cast<uint8_t>(i % (kMaxNodeId + 1));
    const float x = static_cast<float>(i) * 0.25f;
    const CanFrame frames[] = {encode(node, Heartbeat{i, AxisState::kIdle, 0, true}),
                               encode_estop(node),
                               encode(node, ErrorStatus{i, i}),
                               encode(node, SetAxisState{AxisState::kClosedLoopControl}),
                               encode(node, EncoderEstimates{x, -x}),
                               encode(node, SetControllerMode{}),
                               encode(node, SetInputTorque{x}),
                               encode(node, ClearErrors{true}),
                               encode(node, Torques{x, x}),
                               encode(SimSync{i}),
                               encode_request(node, Cmd::kGetEncoderEstimates)};
    for (const CanFrame& frame : frames) decoded += decode(frame, m) == DecodeStatus::kOk ? 1 : 0;
    CanFrame bad = frames[0];
    bad.dlc = 2;
    decoded += decode(bad, m) == DecodeStatus::kOk ? 1 : 0;
    static_cast<void>(to_string(decode(bad, m)));
  }
  EXPECT_EQ(guard.allocations(), 0u);
  // Every encoded frame decoded (so the loop did the real work), no bad one did.
  EXPECT_EQ(decoded, 11u * 1000u);
}

}  // namespace
}  // namespace armloop::can
