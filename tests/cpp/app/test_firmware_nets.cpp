// FirmwareNets: both cells of the committed models at one precision, behind
// TimedNets that report each step's compute time to the loop's timer.
#include <gtest/gtest.h>

#include "armloop/app/firmware_nets.hpp"
#include "armloop/app/timed_net.hpp"

namespace armloop::app {
namespace {

TEST(FirmwareNets, OffersBothCellsAtThePrecisionAsked) {
  FirmwareNets f32(learned::Precision::kF32);
  EXPECT_EQ(f32.describe(), "twolink_lstm_f32, twolink_gru_f32");
  FirmwareNets s8(learned::Precision::kS8);
  EXPECT_EQ(s8.describe(), "twolink_lstm_s8, twolink_gru_s8");
  const LearnedNets<2> nets = s8.nets();
  EXPECT_NE(nets.lstm, nullptr);
  EXPECT_NE(nets.gru, nullptr);
  EXPECT_NE(nets.lstm, nets.gru);
}

TEST(FirmwareNets, EveryStepIsTimedAndResetPassesThrough) {
  FirmwareNets nets(learned::Precision::kF32);
  NetStepTimer& timer = *nets.timer();
  EXPECT_FALSE(timer.stepped);
  const Vec2 q(-1.5, 0.2), dq(0.3, -0.1), ddq(1.0, 2.0);
  Vec2 first, second, after_reset;
  ASSERT_TRUE(nets.nets().gru->step(q, dq, ddq, first));
  EXPECT_TRUE(timer.stepped);
  EXPECT_GT(timer.step_ns, 0u);
  EXPECT_LT(timer.step_ns, 100'000'000u) << "a step is microseconds, not 0.1 s";
  ASSERT_TRUE(nets.nets().gru->step(q, dq, ddq, second));
  EXPECT_NE(first, second) << "the wrapped net carries its state";
  nets.nets().gru->reset();
  ASSERT_TRUE(nets.nets().gru->step(q, dq, ddq, after_reset));
  EXPECT_EQ(after_reset, first);
}

}  // namespace
}  // namespace armloop::app
