// ControlLoop::run() over a real UDP CAN bus: lockstep ticks once per
// Sim_Sync and ends when the clock stops, a pending first sync runs the
// first tick at once, a stop request ends the run, and the realtime clock
// keeps its period (with a silent bus: the stale-encoder fault, zero torque).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <memory>
#include <thread>
#include <vector>

#include "app_test_bus.hpp"
#include "armloop/app/control_loop.hpp"
#include "armloop/app/rt_clock.hpp"
#include "armloop/core/trajectory.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/twolink_model.hpp"
#include "lockstep_drives.hpp"
#include "test_drive_configs.hpp"

namespace armloop::app {
namespace {

using namespace std::chrono_literals;

// Everything a ControlLoop needs, built as main() builds it.
class LoopRig {
 public:
  LoopRig(io::CanBus& bus, const LoopConfig& config)
      : configs(testing::test_drive_configs()),
        bank(bus, configs),
        trajectory(SinesSpec{}, Vec2::Zero()),
        params(twolink_default_params(config.rate_hz)),
        workspace(std::make_unique<ControllerWorkspace<2>>()),
        telemetry(4096) {
    const Trajectory<2>* trajectories[] = {&trajectory};
    init_workspace(*workspace, trajectories, 1, Vec2(Vec2::Zero()));
    loop = std::make_unique<ControlLoop<2, TwoLinkModel>>(config, params, *workspace, bank, bus, mailbox,
                                                          telemetry);
  }

  std::vector<TelemetryRecord<2>> records() {
    std::vector<TelemetryRecord<2>> out;
    TelemetryRecord<2> r;
    while (telemetry.pop(r)) out.push_back(r);
    return out;
  }

  std::array<DriveConfig, 2> configs;
  DriveBank<2> bank;
  SinesTrajectory<2> trajectory;
  ControllerParams<2, TwoLinkModel> params;
  std::unique_ptr<ControllerWorkspace<2>> workspace;
  OperatorMailbox mailbox;
  SpscQueue<TelemetryRecord<2>> telemetry;
  std::unique_ptr<ControlLoop<2, TwoLinkModel>> loop;
};

LoopConfig lockstep(int64_t ticks, double timeout_s) {
  LoopConfig c;
  c.clock = ClockMode::kLockstep;
  c.ticks = ticks;
  c.lockstep_timeout_s = timeout_s;
  return c;
}

TEST(ControlLoopRun, LockstepTicksOncePerSimSync) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  constexpr int kSteps = 50;
  LoopRig rig(*buses.firmware, lockstep(kSteps, 2.0));

  // The simulator: one step, then wait for both torques before the next.
  std::atomic<int> served{0};
  std::thread simulator([&, configs = rig.configs] {
    testing::LockstepDrives drives(*buses.drives, configs);
    Vec2 tau = Vec2::Zero();
    for (int k = 0; k < kSteps; ++k) {
      drives.send_step(static_cast<uint32_t>(k), Vec2::Zero(), Vec2::Zero(), k == 0);
      if (!drives.receive_torques(tau, 2s)) return;
      served.store(k + 1);
    }
  });
  const LoopStats stats = rig.loop->run(false);
  simulator.join();

  EXPECT_EQ(stats.ticks, kSteps);
  EXPECT_FALSE(stats.ended_by_timeout);
  EXPECT_EQ(stats.lockstep_timeouts, 0);
  EXPECT_EQ(served.load(), kSteps) << "every step got its torques";
  const auto records = rig.records();
  ASSERT_EQ(records.size(), static_cast<size_t>(kSteps));
  for (int k = 0; k < kSteps; ++k) {
    EXPECT_EQ(records[k].tick, k);
    EXPECT_EQ(records[k].sync_step, static_cast<uint32_t>(k)) << "tick " << k << " answered another step";
  }
  EXPECT_EQ(rig.bank.counters().sync_frames, static_cast<uint64_t>(kSteps));
}

TEST(ControlLoopRun, LockstepEndsByTimeoutWhenNoSimSyncComes) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  LoopRig rig(*buses.firmware, lockstep(100, 0.05));
  const LoopStats stats = rig.loop->run(false);
  EXPECT_EQ(stats.ticks, 0);
  EXPECT_TRUE(stats.ended_by_timeout);
  EXPECT_EQ(stats.lockstep_timeouts, 1);
  EXPECT_GE(stats.wall_s, 0.05);
  EXPECT_TRUE(rig.records().empty());
}

TEST(ControlLoopRun, PendingFirstSyncRunsTheFirstTickWithoutWaiting) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  LoopRig rig(*buses.firmware, lockstep(100, 0.05));
  const LoopStats stats = rig.loop->run(/*first_sync_pending=*/true);
  EXPECT_EQ(stats.ticks, 1) << "tick 0 ran on the sync arm() consumed, tick 1 timed out";
  EXPECT_TRUE(stats.ended_by_timeout);
  EXPECT_EQ(rig.records().size(), 1u);
}

TEST(ControlLoopRun, StopRequestEndsTheRunBeforeTheNextTick) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  volatile std::sig_atomic_t stop = 1;
  LoopConfig config = lockstep(100, 5.0);
  config.stop_requested = &stop;
  LoopRig rig(*buses.firmware, config);
  const LoopStats stats = rig.loop->run(true);
  EXPECT_EQ(stats.ticks, 0);
  EXPECT_TRUE(stats.ended_by_signal);
  EXPECT_FALSE(stats.ended_by_timeout);
  EXPECT_LT(stats.wall_s, 1.0) << "it did not wait for a Sim_Sync";
}

TEST(ControlLoopRun, RealtimeKeepsThePeriodAndFaultsSafelyOnASilentBus) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  LoopConfig config;
  config.clock = ClockMode::kRealtime;
  config.rate_hz = 1000.0;
  config.ticks = 50;
  LoopRig rig(*buses.firmware, config);
  const int64_t run_start_ns = monotonic_ns();
  const LoopStats stats = rig.loop->run(false);

  EXPECT_EQ(stats.ticks, 50);
  EXPECT_GE(stats.wall_s, 0.049);
  EXPECT_EQ(stats.output_guard_trips, 0u);
  const auto records = rig.records();
  ASSERT_EQ(records.size(), 50u);
  // Absolute deadlines: tick k never starts before its deadline, k + 1
  // periods after run() began (later when the machine is busy).
  for (size_t k = 0; k < records.size(); ++k) {
    EXPECT_EQ(records[k].tick, static_cast<int64_t>(k));
    EXPECT_GE(records[k].monotonic_ns - run_start_ns, static_cast<int64_t>(k + 1) * 1'000'000)
        << "tick " << k << " started before its deadline";
  }
  // No drive ever spoke: the encoder is stale from the first tick and no torque goes out.
  EXPECT_NE(rig.workspace->faults & fault::kEncoderStale, 0u);
  EXPECT_EQ(rig.workspace->mode, LoopMode::kFault);
  for (const auto& r : records) {
    EXPECT_EQ(r.tau[0], 0.0);
    EXPECT_EQ(r.tau[1], 0.0);
  }
}

}  // namespace
}  // namespace armloop::app
