// control_step: the ordered rules of armloop/core/controller.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>

#include "armloop/core/controller.hpp"
#include "armloop/core/faults.hpp"
#include "armloop/core/quintic.hpp"
#include "armloop/core/twolink_defaults.hpp"

namespace armloop {
namespace {

constexpr uint8_t kClosedLoop = 8, kAxisIdle = 1;

// From `from` to `to` in `duration` seconds along a quintic smoothstep.
class RampTrajectory final : public Trajectory<2> {
 public:
  RampTrajectory(const Vec2& from, const Vec2& to, double duration)
      : from_(from), to_(to), duration_(duration) {}
  void sample(double t, Reference<2>& out) const noexcept override {
    const Smoothstep s = quintic_smoothstep(t, duration_);
    out.q = from_ + s.w * (to_ - from_);
    out.dq = s.dw * (to_ - from_);
    out.ddq = s.ddw * (to_ - from_);
  }
  double duration() const noexcept override { return duration_; }
  const std::string& name() const noexcept override { return name_; }

 private:
  Vec2 from_, to_;
  double duration_;
  std::string name_ = "ramp";
};

class ControlStepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    feedback.q = q0;
    feedback.axis_state.fill(kClosedLoop);
    init_workspace(ws, trajectories, 2, q0);
  }

  const ControlOutput<2>& tick(const OperatorRequest& request = {}) {
    control_step(params, ws, feedback, request, out);
    return out;
  }
  static OperatorRequest start() { OperatorRequest r; r.start = true; return r; }
  static OperatorRequest stop() { OperatorRequest r; r.stop = true; return r; }
  static OperatorRequest clear() { OperatorRequest r; r.clear_faults = true; return r; }
  static OperatorRequest estop() { OperatorRequest r; r.estop = true; return r; }
  static OperatorRequest select(int32_t i) { OperatorRequest r; r.select_trajectory = i; return r; }
  static OperatorRequest controller(ControllerKind k) {
    OperatorRequest r;
    r.set_controller = static_cast<int8_t>(k);
    return r;
  }

  // The tick just run started its integrators from zero: one rectangle of
  // this tick's e and S, nothing older.
  void expect_fresh_integrators() const {
    const Vec2 e = feedback.q - out.q_desired;
    EXPECT_LT((ws.asmc.int_e - e * params.dt).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((ws.asmc.int_S - out.sliding * params.dt).cwiseAbs().maxCoeff(), 1e-15);
  }

  // Runs `ticks` ticks in HOLD with a small offset so the integrators fill up.
  void wind_up_integrators(int ticks = 200) {
    feedback.q = ws.hold_q + Vec2(0.004, -0.003);
    for (int i = 0; i < ticks; ++i) tick();
    ASSERT_GT(ws.asmc.int_e.cwiseAbs().minCoeff(), 100 * 0.003 * params.dt);
  }

  void expect_fault_output(uint32_t bit) const {
    EXPECT_NE(out.faults & bit, 0u);
    EXPECT_EQ(out.mode, LoopMode::kFault);
    EXPECT_TRUE(out.tau.isZero(0.0));
    EXPECT_FALSE(out.saturated[0] || out.saturated[1]);
  }

  ControllerParams<2, TwoLinkModel> params = twolink_default_params(1000.0);
  const Vec2 q0{0.3, -0.6};
  const std::unique_ptr<Trajectory<2>> sines = make_trajectory<2>("sines:1", q0);
  const RampTrajectory ramp{q0, q0 + Vec2(0.02, -0.01), 0.05};
  const Trajectory<2>* const trajectories[2] = {sines.get(), &ramp};
  ControllerWorkspace<2> ws;
  JointFeedback<2> feedback;
  ControlOutput<2> out;
};

TEST_F(ControlStepTest, HoldsThePoseAfterInitWithGravityCompensation) {
  EXPECT_EQ(ws.mode, LoopMode::kHold);
  tick();
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(out.controller, ControllerKind::kAsmc);
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(out.q_desired, q0);
  Vec2 gravity;
  params.model.gravity(q0, gravity);
  EXPECT_LT((out.tau - gravity).cwiseAbs().maxCoeff(), 1e-12);
}

// One case per fault source: what breaks, and the bit it must latch.
struct FaultCase {
  const char* name;
  uint32_t bit;
  void (*inject)(JointFeedback<2>&, OperatorRequest&, ControllerParams<2, TwoLinkModel>&);
};

class FaultPaths : public ControlStepTest, public ::testing::WithParamInterface<FaultCase> {};

TEST_P(FaultPaths, LatchWithZeroTorqueOnTheTickAndClearOnlyOnRequest) {
  for (int i = 0; i < 5; ++i) tick();
  ASSERT_EQ(out.faults, 0u);
  const JointFeedback<2> healthy = feedback;
  const ControllerParams<2, TwoLinkModel> healthy_params = params;
  OperatorRequest request;
  GetParam().inject(feedback, request, params);
  tick(request);
  expect_fault_output(GetParam().bit);
  EXPECT_EQ(out.faults, GetParam().bit) << "only the injected cause latches";

  feedback = healthy;  // the cause is gone, the bit stays
  params = healthy_params;
  for (int i = 0; i < 100; ++i) {
    tick();
    expect_fault_output(GetParam().bit);
  }
  tick(start());  // no way out but clear_faults
  expect_fault_output(GetParam().bit);
  tick(stop());
  expect_fault_output(GetParam().bit);

  feedback.q = q0 + Vec2(0.01, 0.02);
  tick(clear());
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(ws.hold_q, feedback.q) << "HOLD at the current pose";
  EXPECT_FALSE(out.tau.isZero());
  expect_fresh_integrators();
}

const uint32_t kStale = 3;  // SafetyLimits::encoder_stale_ticks default

INSTANTIATE_TEST_SUITE_P(
    AllSources, FaultPaths,
    ::testing::Values(
        FaultCase{"EncoderStale", fault::kEncoderStale,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>&) {
                    f.encoder_age_ticks[1] = kStale + 1;
                  }},
        FaultCase{"HeartbeatLost", fault::kHeartbeatLost,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>& p) {
                    f.heartbeat_age_ticks[0] = p.limits.heartbeat_timeout_ticks + 1;
                  }},
        FaultCase{"DriveError", fault::kDriveError,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>&) {
                    f.axis_error[1] = 0x800;
                  }},
        FaultCase{"DriveNotArmed", fault::kDriveNotArmed,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>&) {
                    f.axis_state[0] = kAxisIdle;
                  }},
        FaultCase{"NanPosition", fault::kNonfiniteState,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>&) {
                    f.q(1) = NAN;
                  }},
        FaultCase{"InfVelocity", fault::kNonfiniteState,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>&) {
                    f.dq(0) = -INFINITY;
                  }},
        FaultCase{"Estop", fault::kEstop,
                  [](JointFeedback<2>&, OperatorRequest& r, ControllerParams<2, TwoLinkModel>&) {
                    r.estop = true;
                  }},
        FaultCase{"TrackingLimit", fault::kTrackingLimit,
                  [](JointFeedback<2>& f, OperatorRequest&, ControllerParams<2, TwoLinkModel>& p) {
                    f.q(0) += p.limits.tracking_error_limit_rad + 1e-3;
                  }},
        FaultCase{"NonfiniteOutput", fault::kNonfiniteOutput,
                  [](JointFeedback<2>&, OperatorRequest&, ControllerParams<2, TwoLinkModel>& p) {
                    p.gains.K(1) = NAN;  // a broken controller, not a broken state
                  }}),
    [](const ::testing::TestParamInfo<FaultCase>& param_info) { return std::string(param_info.param.name); });

TEST_F(ControlStepTest, LimitsAreStrictInequalities) {
  feedback.encoder_age_ticks = {kStale, kStale};
  feedback.heartbeat_age_ticks = {params.limits.heartbeat_timeout_ticks,
                                  params.limits.heartbeat_timeout_ticks};
  feedback.q = q0 + Vec2(params.limits.tracking_error_limit_rad - 1e-9, 0.0);
  tick();
  EXPECT_EQ(out.faults, 0u);
}

TEST_F(ControlStepTest, RejectedNonfiniteLatchesAfterMoreThanStaleTicksInARow) {
  feedback.rejected_nonfinite[0] = true;
  for (uint32_t i = 0; i < kStale; ++i) {
    tick();
    ASSERT_EQ(out.faults, 0u) << "tick " << i;
  }
  feedback.rejected_nonfinite[0] = false;  // one good estimate restarts the count
  tick();
  feedback.rejected_nonfinite[0] = true;
  for (uint32_t i = 0; i < kStale; ++i) tick();
  EXPECT_EQ(out.faults, 0u);
  tick();
  expect_fault_output(fault::kNonfiniteState);
}

TEST_F(ControlStepTest, ClearFaultsKeepsBitsWhoseCauseIsStillThere) {
  feedback.heartbeat_age_ticks[1] = params.limits.heartbeat_timeout_ticks + 1;
  tick(estop());
  EXPECT_EQ(out.faults, fault::kHeartbeatLost | fault::kEstop);
  tick(clear());
  expect_fault_output(fault::kHeartbeatLost);
  EXPECT_EQ(out.faults, fault::kHeartbeatLost) << "the e-stop was an event and is gone";
  feedback.heartbeat_age_ticks[1] = 0;
  tick(clear());
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(out.mode, LoopMode::kHold);
}

TEST_F(ControlStepTest, DriveStateOnlyMattersWhileDrivingButClearNeedsArmedDrives) {
  tick(estop());  // the drives drop to IDLE after a CAN e-stop
  feedback.axis_state.fill(kAxisIdle);
  for (int i = 0; i < 10; ++i) tick();
  EXPECT_EQ(out.faults, fault::kEstop) << "kDriveNotArmed is not latched while in FAULT";
  tick(clear());
  expect_fault_output(fault::kDriveNotArmed);
  EXPECT_EQ(out.faults, fault::kDriveNotArmed) << "entering HOLD needs armed drives";
  feedback.axis_state.fill(kClosedLoop);
  tick(clear());
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(out.mode, LoopMode::kHold);
}

TEST_F(ControlStepTest, EstopIsSentOncePerLatch) {
  EXPECT_TRUE(tick(estop()).send_estop);
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(tick(i % 2 ? estop() : OperatorRequest{}).send_estop);
  tick(clear());
  EXPECT_FALSE(out.send_estop);
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_TRUE(tick(estop()).send_estop) << "a new latch after a clear sends again";
  EXPECT_FALSE(tick(estop()).send_estop);
  // An e-stop arriving while already faulted for another reason is still sent.
  tick(clear());
  feedback.axis_error[0] = 1;
  tick();
  EXPECT_FALSE(out.send_estop);
  EXPECT_TRUE(tick(estop()).send_estop);
}

TEST_F(ControlStepTest, NonfiniteFeedbackNeverYieldsNonfiniteTorque) {
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::uniform_int_distribution<int> pick(0, 9);
  const double specials[] = {NAN, INFINITY, -INFINITY, 1e308, -1e308};
  for (int i = 0; i < 20000; ++i) {
    for (int j = 0; j < 2; ++j) {
      feedback.q(j) = pick(rng) == 0 ? specials[pick(rng) % 5] : q0(j) + 0.01 * uniform(rng);
      feedback.dq(j) = pick(rng) == 0 ? specials[pick(rng) % 5] : 0.1 * uniform(rng);
      feedback.rejected_nonfinite[j] = pick(rng) == 0;
    }
    OperatorRequest request;
    request.clear_faults = pick(rng) < 5;
    request.start = pick(rng) == 0;
    tick(request);
    ASSERT_TRUE(all_finite(out.tau)) << "tick " << i;
    ASSERT_LE(out.tau(0), params.limits.tau_max(0));
    ASSERT_GE(out.tau(0), -params.limits.tau_max(0));
    ASSERT_LE(out.tau(1), params.limits.tau_max(1));
    ASSERT_GE(out.tau(1), -params.limits.tau_max(1));
    if (!all_finite(feedback.q) || !all_finite(feedback.dq)) {
      ASSERT_EQ(out.mode, LoopMode::kFault) << "tick " << i;
    }
  }
}

TEST_F(ControlStepTest, SaturatesAtTauMaxAndFlagsTheJoint) {
  feedback.q = q0 + Vec2(0.02, 0.0);  // joint 1 saturates, its coupling into joint 2 does not
  tick();
  EXPECT_EQ(out.tau(0), -params.limits.tau_max(0));
  EXPECT_TRUE(out.saturated[0]);
  EXPECT_FALSE(out.saturated[1]);
  EXPECT_LT(std::fabs(out.tau(1)), params.limits.tau_max(1));
  feedback.q = q0 + Vec2(0.3, -0.3);  // inside the tracking limit, far beyond the torque
  tick();
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(out.tau, Vec2(-params.limits.tau_max(0), params.limits.tau_max(1)));
  EXPECT_TRUE(out.saturated[0] && out.saturated[1]);
}

TEST_F(ControlStepTest, StartIsRefusedAwayFromTheTrajectoryStart) {
  const double tolerance = params.limits.start_pose_tolerance_rad;
  feedback.q = q0 + Vec2(0.0, tolerance + 1e-3);
  tick(start());
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(ws.rejected_starts, 1);
  feedback.q = q0 + Vec2(0.0, tolerance - 1e-3);
  tick(start());
  EXPECT_EQ(out.mode, LoopMode::kTrack);
  EXPECT_EQ(ws.rejected_starts, 1);
}

TEST_F(ControlStepTest, StartIsRefusedInFault) {
  tick(estop());
  tick(start());
  EXPECT_EQ(out.mode, LoopMode::kFault);
  EXPECT_EQ(ws.rejected_starts, 1);
}

TEST_F(ControlStepTest, TracksTheTrajectoryAtTickTimes) {
  tick(start());
  EXPECT_EQ(out.mode, LoopMode::kTrack);
  for (int k = 0; k < 50; ++k) {
    if (k > 0) tick();
    EXPECT_DOUBLE_EQ(out.t_s, k * params.dt);
    Reference<2> expected;
    sines->sample(k * params.dt, expected);
    EXPECT_EQ(out.q_desired, expected.q);
    EXPECT_EQ(out.dq_desired, expected.dq);
  }
}

TEST_F(ControlStepTest, HoldsTheFinalPoseWhenTheTrajectoryEnds) {
  tick(select(1));
  EXPECT_EQ(ws.selected_trajectory, 1);
  wind_up_integrators();
  feedback.q = q0;
  tick(start());
  int ticks = 1;
  while (out.mode == LoopMode::kTrack && ticks < 1000) {
    feedback.q = out.q_desired + Vec2(0.002, -0.001);  // an arm that lags a little
    tick();
    ++ticks;
  }
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_NEAR(ticks, ramp.duration() / params.dt + 2, 1.0);
  EXPECT_EQ(ws.hold_q, q0 + Vec2(0.02, -0.01));
  EXPECT_EQ(out.q_desired, ws.hold_q);
  EXPECT_TRUE(out.dq_desired.isZero(0.0));
  expect_fresh_integrators();
}

TEST_F(ControlStepTest, StopHoldsTheMeasuredPose) {
  tick(start());
  for (int i = 0; i < 500; ++i) {
    feedback.q = out.q_desired + Vec2(0.002, -0.001);
    tick();
  }
  feedback.q = out.q_desired + Vec2(0.001, 0.0);
  tick(stop());
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(ws.hold_q, feedback.q);
  expect_fresh_integrators();
}

TEST_F(ControlStepTest, EveryModeOrControllerChangeResetsTheIntegrators) {
  wind_up_integrators();
  feedback.q = q0;
  tick(start());
  EXPECT_EQ(out.mode, LoopMode::kTrack);
  expect_fresh_integrators();

  for (int i = 0; i < 100; ++i) tick();  // tracking from a standing arm fills them again
  tick(stop());
  expect_fresh_integrators();

  wind_up_integrators();
  tick(controller(ControllerKind::kNone));
  EXPECT_EQ(out.controller, ControllerKind::kNone);
  EXPECT_TRUE(out.tau.isZero(0.0)) << "no controller, no torque";
  EXPECT_TRUE(ws.asmc.int_e.isZero(0.0));
  tick(controller(ControllerKind::kAsmc));
  EXPECT_EQ(out.controller, ControllerKind::kAsmc);
  expect_fresh_integrators();

  wind_up_integrators();
  tick(estop());
  tick(clear());
  expect_fresh_integrators();
}

TEST_F(ControlStepTest, SelectionAndControllerRequestsAreValidated) {
  tick(select(2));  // only 0 and 1 exist
  tick(select(-7));
  EXPECT_EQ(ws.selected_trajectory, 0);
  EXPECT_EQ(ws.rejected_requests, 2);
  tick(start());
  tick(select(1));  // not while tracking
  EXPECT_EQ(ws.selected_trajectory, 0);
  EXPECT_EQ(ws.rejected_requests, 3);
  OperatorRequest bad_controller;
  bad_controller.set_controller = 6;  // no such controller
  tick(bad_controller);
  EXPECT_EQ(ws.controller, ControllerKind::kAsmc);
  EXPECT_EQ(ws.rejected_requests, 4);
  tick(controller(ControllerKind::kGruAsmc));  // exists, but this workspace has no nets
  EXPECT_EQ(ws.controller, ControllerKind::kAsmc);
  EXPECT_EQ(ws.rejected_requests, 5);
  tick(controller(ControllerKind::kAsmc));  // already active: accepted, nothing changes
  EXPECT_EQ(ws.rejected_requests, 5);
}

TEST(InitWorkspace, RejectsBadInput) {
  ControllerWorkspace<2> ws;
  const RampTrajectory ramp(Vec2::Zero(), Vec2::Ones(), 1.0);
  const Trajectory<2>* one[1] = {&ramp};
  const Trajectory<2>* with_null[2] = {&ramp, nullptr};
  EXPECT_THROW(init_workspace<2>(ws, one, -1, Vec2::Zero()), std::invalid_argument);
  EXPECT_THROW(init_workspace<2>(ws, one, kMaxTrajectories + 1, Vec2::Zero()), std::invalid_argument);
  EXPECT_THROW(init_workspace<2>(ws, nullptr, 1, Vec2::Zero()), std::invalid_argument);
  EXPECT_THROW(init_workspace<2>(ws, with_null, 2, Vec2::Zero()), std::invalid_argument);
  EXPECT_THROW(init_workspace<2>(ws, one, 1, Vec2(0.0, NAN)), std::invalid_argument);
  init_workspace<2>(ws, nullptr, 0, Vec2(0.1, 0.2));  // no trajectories: hold only
  EXPECT_EQ(ws.mode, LoopMode::kHold);
  EXPECT_EQ(ws.hold_q, Vec2(0.1, 0.2));
}

TEST(InitWorkspace, StartWithoutTrajectoriesIsRefused) {
  const auto params = twolink_default_params(1000.0);
  ControllerWorkspace<2> ws;
  init_workspace<2>(ws, nullptr, 0, Vec2::Zero());
  JointFeedback<2> feedback;
  feedback.axis_state.fill(kClosedLoop);
  OperatorRequest request;
  request.start = true;
  ControlOutput<2> out;
  control_step(params, ws, feedback, request, out);
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(ws.rejected_starts, 1);
}

TEST(TwoLinkDefaultParams, ArePaperGainsAndTheDocumentedLimits) {
  const auto p = twolink_default_params(500.0);
  EXPECT_DOUBLE_EQ(p.dt, 2e-3);
  EXPECT_EQ(p.limits.tau_max, Vec2(350.0, 150.0));
  EXPECT_EQ(p.gains.K, Vec2(400.0, 200.0));
  EXPECT_EQ(p.gains.Gamma, Vec2(20000.0, 10000.0));
  EXPECT_EQ(p.gains.Lambda, Vec2(50.0, 50.0));
  EXPECT_EQ(p.gains.integral_torque_limit, p.limits.tau_max);
  EXPECT_EQ(p.limits.heartbeat_timeout_ticks, 125u);
  EXPECT_EQ(twolink_default_params(1000.0).limits.heartbeat_timeout_ticks, 250u);
  EXPECT_THROW(twolink_default_params(0.0), std::invalid_argument);
  EXPECT_THROW(twolink_default_params(NAN), std::invalid_argument);
}

}  // namespace
}  // namespace armloop
