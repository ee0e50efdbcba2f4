// SocketCanBus on vcan0. Runs where the kernel has AF_CAN and vcan0 exists
// (ip link add dev vcan0 type vcan && ip link set up vcan0); skips with the
// reason otherwise.
#include <gtest/gtest.h>

#include <net/if.h>

#include <chrono>
#include <memory>
#include <string>

#include "armloop/io/can_bus.hpp"
#include "can_frames.hpp"
#include "malloc_guard.hpp"

namespace armloop::io {
namespace {

using namespace std::chrono_literals;
using armloop::testing::receive_within;
using armloop::testing::same;

constexpr const char* kInterface = "vcan0";

CanFrame make_frame(uint32_t id, uint8_t dlc, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  f.is_extended = extended;
  for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(0xA0 + i);
  return f;
}

class SocketCanBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string why;
    if (!socketcan_available(&why)) GTEST_SKIP() << "no SocketCAN on this kernel: " << why;
    if (::if_nametoindex(kInterface) == 0) {
      GTEST_SKIP() << "no " << kInterface << " (ip link add dev vcan0 type vcan && ip link set up vcan0)";
    }
    BusConfig config;
    config.kind = BusKind::kSocketCan;
    config.interface = kInterface;
    a_ = open_can_bus(config);
    b_ = open_can_bus(config);
  }

  std::unique_ptr<CanBus> a_;
  std::unique_ptr<CanBus> b_;
};

TEST_F(SocketCanBusTest, ExchangesStandardExtendedAndRemoteFrames) {
  CanFrame remote = make_frame(0x001, 8);
  remote.is_remote = true;
  remote.data = {};
  for (const CanFrame& f : {make_frame(0x029, 8), make_frame(0x18DAF110, 3, true), remote, make_frame(0x7FF, 0)}) {
    ASSERT_EQ(a_->send(f), SendStatus::kOk);
    CanFrame got;
    ASSERT_TRUE(receive_within(*b_, got)) << f.id;
    EXPECT_TRUE(same(got, f)) << f.id;
  }
  EXPECT_EQ(a_->describe(), "socketcan://vcan0");
  EXPECT_EQ(b_->counters().rx_frames, 4u);
}

TEST_F(SocketCanBusTest, NeverReceivesItsOwnFrames) {
  ASSERT_EQ(a_->send(make_frame(0x123, 1)), SendStatus::kOk);
  CanFrame got;
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_FALSE(receive_within(*a_, got, 200ms));
}

TEST_F(SocketCanBusTest, KernelFiltersMatchTheSameRule) {
  b_->set_filters({CanFilter{0x029, kCanSffMask | kCanEffFlag | kCanRtrFlag}});
  CanFrame rtr = make_frame(0x029, 0);
  rtr.is_remote = true;
  for (const CanFrame& f : {make_frame(0x02A, 1), rtr, make_frame(0x029, 2, true), make_frame(0x029, 3)}) {
    ASSERT_EQ(a_->send(f), SendStatus::kOk);
  }
  CanFrame got;
  ASSERT_TRUE(receive_within(*b_, got));
  EXPECT_TRUE(same(got, make_frame(0x029, 3)));
  EXPECT_FALSE(receive_within(*b_, got, 200ms));
}

TEST_F(SocketCanBusTest, RefusesFramesOnlyAControllerMaySend) {
  CanFrame error = make_frame(0x004, 8);
  error.is_error = true;
  EXPECT_EQ(a_->send(error), SendStatus::kInvalid);
  CanFrame too_long = make_frame(0x1, 0);
  too_long.dlc = 9;
  EXPECT_EQ(a_->send(too_long), SendStatus::kInvalid);
  EXPECT_EQ(a_->counters().tx_failed, 2u);
}

TEST_F(SocketCanBusTest, SendAndReceiveDoNotAllocate) {
  int received = 0;
  armloop::testing::MallocGuard guard;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(a_->send(make_frame(static_cast<uint32_t>(i), 2)), SendStatus::kOk);
    CanFrame got;
    if (receive_within(*b_, got)) ++received;
  }
  EXPECT_EQ(guard.allocations(), 0u);
  EXPECT_EQ(received, 100);
}

}  // namespace
}  // namespace armloop::io
