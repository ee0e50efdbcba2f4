// The app tick allocates nothing: DriveBank + ControlLoop over a real UDP
// CAN bus, ticked by the test in lockstep (it plays the drives and the
// simulator's clock on the other endpoint, in this same thread). After a
// warm-up, 2000 ticks of {begin_tick, drain_until_sync, control_and_send},
// together with the test's own side, run inside a MallocGuard.
//
// The played drives follow the loop's previous reference exactly, so the
// loop stays in MODE_TRACK with no fault: the guard covers the full
// tracking path, not the cheap zero-torque fault path. It runs once per
// controller: the ASMC, and the learned ones over the committed models
// (FirmwareNets: the NN runtime behind TimedNets, as main() builds them).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

#include "app_test_bus.hpp"
#include "armloop/app/control_loop.hpp"
#include "armloop/app/drive_bank.hpp"
#include "armloop/app/firmware_nets.hpp"
#include "armloop/app/operator_mailbox.hpp"
#include "armloop/app/rt_clock.hpp"
#include "armloop/app/spsc_queue.hpp"
#include "armloop/app/telemetry.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/core/trajectory.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/twolink_model.hpp"
#include "lockstep_drives.hpp"
#include "malloc_guard.hpp"
#include "test_drive_configs.hpp"

namespace armloop::app {
namespace {

using namespace std::chrono_literals;

// What happened over a run of ticks; plain counters, so filling them
// inside the guard allocates nothing.
struct Tally {
  int ticks = 0;
  int send_failures = 0;      // the test's frames the bus refused
  int missed_syncs = 0;       // drain_until_sync timed out
  int missed_torques = 0;     // not every drive got its Set_Input_Torque
  int nonfinite_torques = 0;
  int records = 0;            // telemetry records popped
  int ticks_without_one_record = 0;
  int sync_step_mismatches = 0;
};

struct TickCase {
  const char* name;
  ControllerKind controller;
  learned::Precision precision;
};

class AppTickNoAllocation : public ::testing::TestWithParam<TickCase> {};

TEST_P(AppTickNoAllocation, TwoThousandBusDrivenTicksAllocateNothing) {
  ARMLOOP_APP_BUS_OR_SKIP(buses);
  FirmwareNets nets(GetParam().precision);
  const auto configs = testing::test_drive_configs();
  DriveBank<2> bank(*buses.firmware, configs);
  testing::LockstepDrives drives(*buses.drives, configs);

  const Vec2 q_start(0.3, -0.6);
  const SinesTrajectory<2> trajectory(SinesSpec{}, q_start);
  const Trajectory<2>* trajectories[] = {&trajectory};
  const auto params = twolink_default_params(1000.0);
  auto workspace = std::make_unique<ControllerWorkspace<2>>();
  init_workspace(*workspace, trajectories, 1, q_start, nets.nets(), GetParam().controller);
  OperatorMailbox mailbox;
  mailbox.post_start();
  SpscQueue<TelemetryRecord<2>> telemetry(8);
  LoopConfig config;
  config.nn_timer = nets.timer();
  ControlLoop<2, TwoLinkModel> loop(config, params, *workspace, bank, *buses.firmware, mailbox,
                                    telemetry);
  int64_t nn_ticks = 0;

  Vec2 q = q_start, dq = Vec2::Zero();
  auto tick = [&](uint32_t step, Tally& t) noexcept {
    if (!drives.send_step(step, q, dq, step % 50 == 0)) ++t.send_failures;
    bank.begin_tick();
    const int64_t start_ns = monotonic_ns();
    if (!loop.drain_until_sync(1'000'000'000)) ++t.missed_syncs;
    loop.control_and_send(start_ns, monotonic_ns());

    Vec2 motor_torque = Vec2::Zero();
    if (!drives.receive_torques(motor_torque, 1s)) {
      ++t.missed_torques;
    } else if (!all_finite(motor_torque)) {
      ++t.nonfinite_torques;
    }
    TelemetryRecord<2> r, latest;
    int popped = 0;
    while (telemetry.pop(r)) {
      latest = r;
      ++popped;
      if (r.nn_ns > 0) ++nn_ticks;
    }
    t.records += popped;
    if (popped != 1) ++t.ticks_without_one_record;
    if (popped > 0) {
      if (latest.sync_step != step) ++t.sync_step_mismatches;
      // The arm follows the reference perfectly, one tick late.
      q = Vec2(latest.q_desired[0], latest.q_desired[1]);
      dq = Vec2(latest.dq_desired[0], latest.dq_desired[1]);
    }
    ++t.ticks;
  };

  constexpr uint32_t kWarmUp = 200, kMeasured = 2000;
  Tally warm_up, measured;
  for (uint32_t step = 0; step < kWarmUp; ++step) tick(step, warm_up);
  ASSERT_EQ(warm_up.missed_syncs, 0) << "the loop never saw the test's Sim_Sync";
  ASSERT_EQ(warm_up.missed_torques, 0);
  ASSERT_EQ(workspace->mode, LoopMode::kTrack) << "faults 0x" << std::hex << workspace->faults;

  uint64_t allocations = 0;
  {
    armloop::testing::MallocGuard guard;
    for (uint32_t step = kWarmUp; step < kWarmUp + kMeasured; ++step) tick(step, measured);
    allocations = guard.allocations();
  }

  EXPECT_EQ(allocations, 0u) << "heap allocations in " << kMeasured << " ticks";
  EXPECT_EQ(measured.ticks, static_cast<int>(kMeasured));
  EXPECT_EQ(measured.send_failures, 0);
  EXPECT_EQ(measured.missed_syncs, 0);
  EXPECT_EQ(measured.missed_torques, 0);
  EXPECT_EQ(measured.nonfinite_torques, 0);
  EXPECT_EQ(measured.records, static_cast<int>(kMeasured)) << "one telemetry record per tick";
  EXPECT_EQ(measured.ticks_without_one_record, 0);
  EXPECT_EQ(measured.sync_step_mismatches, 0);
  EXPECT_EQ(telemetry.dropped(), 0u);
  EXPECT_EQ(drives.other_frames(), 0u) << "no e-stop or Get_Error: nothing went wrong";

  // The guarded ticks did real work: tracking, no fault, the arm moved.
  EXPECT_EQ(workspace->mode, LoopMode::kTrack);
  EXPECT_EQ(workspace->faults, 0u);
  EXPECT_GT((q - q_start).cwiseAbs().maxCoeff(), 0.01);
  EXPECT_EQ(bank.counters().bad_frames, 0u);
  EXPECT_EQ(bank.counters().sync_frames, kWarmUp + kMeasured);
  EXPECT_EQ(workspace->controller, GetParam().controller);
  EXPECT_EQ(workspace->nn_fallback_ticks, 0);
  EXPECT_EQ(nn_ticks, uses_net(GetParam().controller) ? kWarmUp + kMeasured : 0u)
      << "a timed net step on every tick of a learned controller";
}

INSTANTIATE_TEST_SUITE_P(
    Controllers, AppTickNoAllocation,
    ::testing::Values(TickCase{"Asmc", ControllerKind::kAsmc, learned::Precision::kF32},
                      TickCase{"LstmAsmcF32", ControllerKind::kLstmAsmc, learned::Precision::kF32},
                      TickCase{"GruAsmcS8", ControllerKind::kGruAsmc, learned::Precision::kS8},
                      TickCase{"LstmS8", ControllerKind::kLstm, learned::Precision::kS8}),
    [](const ::testing::TestParamInfo<TickCase>& param_info) { return std::string(param_info.param.name); });

TEST(AppTickNoAllocationGuard, GuardSeesAllocationsInThisBinary) {
  // The witness works here: replaced allocation functions are linked in.
  armloop::testing::MallocGuard guard;
  auto p = std::make_unique<TelemetryRecord<2>>();
  EXPECT_GE(guard.allocations(), 1u);
}

}  // namespace
}  // namespace armloop::app
