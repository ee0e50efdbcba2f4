// The tick allocates nothing. Two independent witnesses:
//   - MallocGuard counts every malloc/new made by this thread;
//   - this binary and the core linked into it are built with
//     EIGEN_RUNTIME_NO_MALLOC and assertions on, so any Eigen heap
//     allocation while set_is_malloc_allowed(false) aborts.
// 10,000 ticks run through tracking, both trajectory kinds, faults, clear
// and the end of a trajectory, so every branch of the tick is exercised;
// then 10,000 more through every learned controller (TickTestNet stand-ins,
// an allocation-free unit-test net), both net inputs and every fallback.
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "build this test with EIGEN_RUNTIME_NO_MALLOC (see tests/cpp/core/CMakeLists.txt)"
#endif
#ifdef NDEBUG
#error "build this test without NDEBUG: eigen_assert must be live"
#endif

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <map>
#include <cmath>
#include <memory>
#include <vector>

#include "armloop/core/controller.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "malloc_guard.hpp"
#include "no_alloc_witnesses.hpp"
#include "temp_dir.hpp"
#include "tick_test_net.hpp"

namespace armloop {
namespace {

ARMLOOP_NO_ALLOC_WITNESS_TESTS(NoAllocation);

TEST(NoAllocation, TenThousandTicksAllocateNothing) {
  const testing::TempDir dir;
  const Vec2 anchor(0.0, 0.0);
  const auto sines = make_trajectory<2>("sines:1", anchor);
  write_trajectory_csv(*sines, 1000.0, 2.0, dir.file("sines1.csv"));
  const auto csv = make_trajectory<2>(dir.file("sines1.csv"), anchor);
  const Trajectory<2>* trajectories[] = {sines.get(), csv.get()};

  const auto params = twolink_default_params(1000.0);
  auto ws = std::make_unique<ControllerWorkspace<2>>();
  init_workspace(*ws, trajectories, 2, anchor);
  JointFeedback<2> feedback;
  feedback.q = anchor;
  feedback.axis_state.fill(8);
  ControlOutput<2> out;
  int ticks_in_mode[4] = {};
  int estops_sent = 0;

  // Operator script: tick -> request.
  std::map<int, OperatorRequest> script;
  script[0].start = true;            // track sines:1
  script[3000].estop = true;         // FAULT
  script[3001].clear_faults = true;  // HOLD where the arm is
  script[3002].select_trajectory = 1;
  script[3500].set_controller = 0;   // no controller
  script[3501].set_controller = 1;
  script[3600].clear_faults = true;  // after the NaN below: HOLD at the anchor
  script[3601].start = true;         // track the CSV copy (2 s) to its end and HOLD
  script[9000].stop = true;
  std::vector<OperatorRequest> requests(10000);  // built before the guard
  for (const auto& [tick, request] : script) requests[tick] = request;

  testing::MallocGuard guard;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int tick = 0; tick < 10000; ++tick) {
    if (tick == 3599) feedback.q(0) = NAN;  // kNonfiniteState, cleared next tick
    if (tick == 3600) feedback.q = anchor;
    control_step(params, *ws, feedback, requests[tick], out);
    feedback.q = out.mode == LoopMode::kTrack ? out.q_desired : feedback.q;  // a perfect arm
    ++ticks_in_mode[static_cast<int>(out.mode)];
    estops_sent += out.send_estop ? 1 : 0;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(guard.allocations(), 0u);

  // The script went where it was meant to.
  EXPECT_GT(ticks_in_mode[static_cast<int>(LoopMode::kTrack)], 3000 + 2000);
  EXPECT_GT(ticks_in_mode[static_cast<int>(LoopMode::kHold)], 1000);
  EXPECT_EQ(ticks_in_mode[static_cast<int>(LoopMode::kFault)], 2);
  EXPECT_EQ(estops_sent, 1);
  EXPECT_EQ(ws->selected_trajectory, 1);
  EXPECT_EQ(ws->rejected_starts, 0);
}

TEST(NoAllocation, LearnedControllersAllocateNothing) {
  const Vec2 anchor(0.0, 0.0);
  const auto sines = make_trajectory<2>("sines:1", anchor);
  const Trajectory<2>* trajectories[] = {sines.get()};
  auto params = twolink_default_params(1000.0);
  testing::TickTestNet lstm, gru;
  auto ws = std::make_unique<ControllerWorkspace<2>>();
  init_workspace(*ws, trajectories, 1, anchor, LearnedNets<2>{&lstm, &gru}, ControllerKind::kLstmAsmc);
  JointFeedback<2> feedback;
  feedback.q = anchor;
  feedback.axis_state.fill(8);
  ControlOutput<2> out;
  using Bad = testing::TickTestNet::Bad;
  auto set = [](ControllerKind k) {
    OperatorRequest r;
    r.set_controller = static_cast<int8_t>(k);
    return r;
  };
  std::map<int, OperatorRequest> script;
  script[0].start = true;
  script[2000] = set(ControllerKind::kGru);
  script[3000] = set(ControllerKind::kGruAsmc);
  script[4000] = set(ControllerKind::kLstm);
  script[5000].clear_faults = true;  // warnings only
  script[6000].estop = true;
  script[6001].clear_faults = true;
  script[6002].start = true;
  script[8000].stop = true;
  std::vector<OperatorRequest> requests(10000);
  for (const auto& [tick, request] : script) requests[tick] = request;
  int fallbacks = 0;

  testing::MallocGuard guard;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int tick = 0; tick < 10000; ++tick) {
    params.nn_input = tick < 7000 ? NetInput::kMeasuredReference : NetInput::kDesired;
    if (tick % 997 == 500) lstm.fail_next = gru.fail_next = static_cast<Bad>(1 + (tick / 997) % 4);
    control_step(params, *ws, feedback, requests[tick], out);
    feedback.q = out.mode == LoopMode::kTrack ? out.q_desired : feedback.q;
    fallbacks += out.nn_fallback ? 1 : 0;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(guard.allocations(), 0u);

  EXPECT_EQ(ws->faults, 0u);
  EXPECT_EQ(ws->nn_fallback_ticks, fallbacks);
  EXPECT_GE(fallbacks, 8);
  EXPECT_GT(lstm.steps, 5000);
  EXPECT_GT(gru.steps, 1500);
  EXPECT_EQ(ws->controller, ControllerKind::kLstm);
}

}  // namespace
}  // namespace armloop
