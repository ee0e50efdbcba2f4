// control_step with the learned controllers (Patel et al. eq. 15, 32-34):
// LSTM/GRU alone and with the ASMC's sliding PI part, the fallback to the
// model-based ASMC on a bad net output, the net's reset rules and what it is
// fed. The nets are TickTestNet stand-ins (tick_test_net.hpp): this is a
// unit test of the tick, not of any network.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <stdexcept>

#include "armloop/core/controller.hpp"
#include "armloop/core/faults.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/warnings.hpp"
#include "tick_test_net.hpp"

namespace armloop {
namespace {

using testing::TickTestNet;
using Bad = TickTestNet::Bad;
constexpr uint8_t kClosedLoop = 8;

OperatorRequest start() { OperatorRequest r; r.start = true; return r; }
OperatorRequest stop() { OperatorRequest r; r.stop = true; return r; }
OperatorRequest clear() { OperatorRequest r; r.clear_faults = true; return r; }
OperatorRequest estop() { OperatorRequest r; r.estop = true; return r; }
OperatorRequest controller(ControllerKind k) {
  OperatorRequest r;
  r.set_controller = static_cast<int8_t>(k);
  return r;
}

// One workspace runs the controller under test; a twin runs the plain ASMC
// on the same feedback and requests, so "the ASMC's torque" of any tick is
// known exactly (the ASMC state evolves identically under every controller).
class LearnedControllerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    feedback.q = q0;
    feedback.axis_state.fill(kClosedLoop);
    init_workspace(ws, trajectories, 1, q0, LearnedNets<2>{&lstm, &gru}, ControllerKind::kLstmAsmc);
    init_workspace(twin, trajectories, 1, q0);
  }

  const ControlOutput<2>& tick(const OperatorRequest& request = {}) {
    control_step(params, ws, feedback, request, out);
    OperatorRequest twin_request = request;
    twin_request.set_controller = -1;
    control_step(params, twin, feedback, twin_request, asmc);
    return out;
  }
  // Tracking with an arm that lags the reference a little, so S and
  // tau_pi are not zero (nor large enough to saturate within ~100 ticks).
  void track(int ticks) {
    for (int i = 0; i < ticks; ++i) {
      feedback.q = out.q_desired + Vec2(0.0005, -0.0004);
      feedback.dq = out.dq_desired + Vec2(-0.002, 0.004);
      tick();
    }
  }

  ControllerParams<2, TwoLinkModel> params = twolink_default_params(1000.0);
  const Vec2 q0{0.3, -0.6};
  const std::unique_ptr<Trajectory<2>> sines = make_trajectory<2>("sines:1", q0);
  const Trajectory<2>* const trajectories[1] = {sines.get()};
  TickTestNet lstm, gru;
  ControllerWorkspace<2> ws, twin;
  JointFeedback<2> feedback;
  ControlOutput<2> out, asmc;
};

TEST_F(LearnedControllerTest, NetPlusAsmcIsTauNnPlusTauPi) {
  tick(start());
  track(100);
  ASSERT_EQ(out.mode, LoopMode::kTrack);
  ASSERT_EQ(out.controller, ControllerKind::kLstmAsmc);
  ASSERT_FALSE(out.saturated[0] || out.saturated[1]);
  const Vec2 tau_pi = ws.asmc_out.sliding.tau_pi;
  ASSERT_GT(tau_pi.cwiseAbs().minCoeff(), 1.0) << "the lagging arm gives a real PI part";
  EXPECT_EQ(out.tau_nn, lstm.output);
  EXPECT_LT((out.tau - (lstm.output + tau_pi)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_FALSE(out.nn_fallback);
  EXPECT_EQ(out.warnings, 0u);
  EXPECT_EQ(lstm.steps, 101) << "one net step per tick";
  EXPECT_EQ(gru.steps, 0);
  EXPECT_EQ(out.sliding, twin.asmc_out.sliding.S) << "the same sliding terms as the ASMC";
}

TEST_F(LearnedControllerTest, NetAloneUsesTauNnOnly) {
  tick(controller(ControllerKind::kGru));
  tick(start());
  track(100);
  ASSERT_EQ(out.controller, ControllerKind::kGru);
  ASSERT_GT(ws.asmc_out.sliding.tau_pi.cwiseAbs().minCoeff(), 1.0);
  EXPECT_EQ(out.tau, gru.output) << "eq. (32): tau = tau_NN, nothing added";
  EXPECT_EQ(out.tau_nn, gru.output);
  EXPECT_EQ(gru.steps, 102);
  EXPECT_EQ(lstm.steps, 0);
}

TEST_F(LearnedControllerTest, SaturationStillAppliesToTheNetsTorque) {
  tick(controller(ControllerKind::kLstm));
  lstm.output = Vec2(1.5 * params.limits.tau_max(0), -0.5);  // within the bound, beyond tau_max
  tick();
  EXPECT_FALSE(out.nn_fallback);
  EXPECT_EQ(out.tau(0), params.limits.tau_max(0));
  EXPECT_TRUE(out.saturated[0]);
  EXPECT_EQ(out.tau_nn(0), 1.5 * params.limits.tau_max(0)) << "tau_nn is what the net said";
}

TEST_F(LearnedControllerTest, NanOutputFallsBackToTheAsmcForThatTickAndLatchesAWarning) {
  tick(start());
  track(60);
  const int resets_before = lstm.resets;
  lstm.fail_next = Bad::kNan;
  track(1);
  EXPECT_TRUE(out.nn_fallback);
  EXPECT_EQ(out.tau, asmc.tau) << "the model-based ASMC's torque, exactly";
  EXPECT_FALSE(out.tau.isZero());
  EXPECT_TRUE(std::isnan(out.tau_nn(1))) << "the rejected output is reported as it was";
  EXPECT_EQ(out.warnings, warning::kNnFallback);
  EXPECT_EQ(out.faults, 0u) << "a fallback is not a fault";
  EXPECT_EQ(out.mode, LoopMode::kTrack) << "the arm keeps moving";
  EXPECT_EQ(ws.nn_fallback_ticks, 1);
  EXPECT_EQ(lstm.resets, resets_before + 1) << "a non-finite output may be a poisoned state";

  track(10);  // the net is fine again: its torque is back, the warning stays latched
  EXPECT_FALSE(out.nn_fallback);
  ASSERT_FALSE(out.saturated[0] || out.saturated[1]);
  EXPECT_LT((out.tau - (lstm.output + ws.asmc_out.sliding.tau_pi)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(out.warnings, warning::kNnFallback);
  EXPECT_EQ(ws.nn_fallback_ticks, 1);
}

TEST_F(LearnedControllerTest, NetAloneFallsBackToTheFullAsmcNotToNothing) {
  tick(controller(ControllerKind::kLstm));
  tick(start());
  track(100);
  lstm.fail_next = Bad::kInf;
  track(1);
  EXPECT_TRUE(out.nn_fallback);
  EXPECT_EQ(out.tau, asmc.tau) << "tau_model + tau_pi";
  EXPECT_EQ(ws.nn_fallback_ticks, 1);
}

TEST_F(LearnedControllerTest, AbsurdOutputFallsBackButKeepsTheNetsState) {
  lstm.drift = Vec2(0.001, 0.0);
  tick();
  const int resets_before = lstm.resets;
  lstm.absurd_nm = params.nn_torque_bound(1) * 1.0001;
  lstm.fail_next = Bad::kAbsurd;
  tick();
  EXPECT_TRUE(out.nn_fallback);
  EXPECT_EQ(out.tau, asmc.tau);
  EXPECT_EQ(out.warnings, warning::kNnFallback);
  EXPECT_EQ(lstm.resets, resets_before) << "finite: the state is kept";
  EXPECT_EQ(lstm.steps_since_reset, 2);

  lstm.absurd_nm = -params.nn_torque_bound(1);  // on the bound is still plausible
  lstm.fail_next = Bad::kAbsurd;
  tick();
  EXPECT_FALSE(out.nn_fallback);
  EXPECT_EQ(ws.nn_fallback_ticks, 1);
}

TEST_F(LearnedControllerTest, AFailedStepFallsBack) {
  tick();
  lstm.fail_next = Bad::kStepFails;
  tick();
  EXPECT_TRUE(out.nn_fallback);
  EXPECT_EQ(out.tau, asmc.tau);
  EXPECT_EQ(ws.nn_fallback_ticks, 1);
}

TEST_F(LearnedControllerTest, DefaultTorqueBoundIsTwiceTauMax) {
  EXPECT_EQ(params.nn_torque_bound, 2.0 * params.limits.tau_max);
  EXPECT_EQ(params.nn_input, NetInput::kMeasuredReference);
}

TEST_F(LearnedControllerTest, ClearFaultsClearsWarningsWithoutAnyFault) {
  lstm.fail_next = Bad::kNan;
  tick();
  ASSERT_EQ(out.warnings, warning::kNnFallback);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(tick().warnings, warning::kNnFallback) << "latched";
  tick(clear());
  EXPECT_EQ(out.warnings, 0u);
  EXPECT_EQ(out.mode, LoopMode::kHold);
  EXPECT_EQ(ws.nn_fallback_ticks, 1) << "the counter is a history, not a latch";
  lstm.fail_next = Bad::kNan;
  EXPECT_EQ(tick(clear()).warnings, warning::kNnFallback) << "a fallback on the clearing tick latches again";
}

TEST_F(LearnedControllerTest, WarningsSurviveAFaultAndClearWithIt) {
  lstm.fail_next = Bad::kNan;
  tick();
  tick(estop());
  EXPECT_EQ(out.mode, LoopMode::kFault);
  EXPECT_EQ(out.warnings, warning::kNnFallback);
  EXPECT_TRUE(out.tau.isZero(0.0));
  tick(clear());
  EXPECT_EQ(out.faults, 0u);
  EXPECT_EQ(out.warnings, 0u);
}

TEST_F(LearnedControllerTest, MeasuredReferenceInputIsMeasuredStateAndQddR) {
  tick(start());
  track(50);
  EXPECT_EQ(lstm.seen_q, feedback.q);
  EXPECT_EQ(lstm.seen_dq, feedback.dq);
  EXPECT_EQ(lstm.seen_ddq, ws.asmc_out.sliding.ddq_r);
  Reference<2> ref;
  sines->sample(out.t_s, ref);
  EXPECT_GT((lstm.seen_ddq - ref.ddq).cwiseAbs().maxCoeff(), 1.0) << "qdd_r, not qdd_d";
}

TEST_F(LearnedControllerTest, DesiredInputIsTheReference) {
  params.nn_input = NetInput::kDesired;
  tick(start());
  track(50);
  Reference<2> ref;
  sines->sample(out.t_s, ref);
  EXPECT_EQ(lstm.seen_q, ref.q);
  EXPECT_EQ(lstm.seen_dq, ref.dq);
  EXPECT_EQ(lstm.seen_ddq, ref.ddq);
  EXPECT_NE(lstm.seen_q, feedback.q);
}

TEST_F(LearnedControllerTest, HoldFeedsTheHeldPoseAtRest) {
  params.nn_input = NetInput::kDesired;
  tick();
  EXPECT_EQ(lstm.seen_q, q0);
  EXPECT_TRUE(lstm.seen_dq.isZero(0.0));
  EXPECT_TRUE(lstm.seen_ddq.isZero(0.0));
}

TEST_F(LearnedControllerTest, EveryModeChangeResetsTheActiveNet) {
  EXPECT_EQ(lstm.resets, 1) << "init_workspace resets every net";
  EXPECT_EQ(gru.resets, 1);
  tick();
  tick();
  ASSERT_EQ(lstm.steps_since_reset, 2);
  tick(start());
  EXPECT_EQ(lstm.resets, 2);
  EXPECT_EQ(lstm.steps_since_reset, 1) << "reset, then this tick's step";
  track(20);
  tick(stop());
  EXPECT_EQ(lstm.resets, 3);
  EXPECT_EQ(lstm.steps_since_reset, 1);
  tick(estop());
  const int steps = lstm.steps;
  tick();
  EXPECT_EQ(lstm.steps, steps) << "no net step in FAULT";
  tick(clear());
  EXPECT_EQ(lstm.resets, 4) << "HOLD after clear";
  EXPECT_EQ(lstm.steps_since_reset, 1);
  EXPECT_EQ(gru.resets, 1) << "the inactive net is left alone";
}

TEST_F(LearnedControllerTest, EveryControllerChangeResetsTheNewNetAndTheIntegrators) {
  lstm.drift = Vec2(0.5, 0.0);
  for (int i = 0; i < 10; ++i) tick();
  feedback.q = q0 + Vec2(0.004, -0.003);
  for (int i = 0; i < 100; ++i) tick();
  ASSERT_GT(ws.asmc.int_e.cwiseAbs().minCoeff(), 0.0);

  tick(controller(ControllerKind::kGruAsmc));
  EXPECT_EQ(out.controller, ControllerKind::kGruAsmc);
  EXPECT_EQ(gru.resets, 2);
  EXPECT_EQ(gru.steps_since_reset, 1);
  const Vec2 e = feedback.q - out.q_desired;
  EXPECT_LT((ws.asmc.int_e - e * params.dt).cwiseAbs().maxCoeff(), 1e-15) << "fresh integrators";

  tick(controller(ControllerKind::kAsmc));
  EXPECT_TRUE(out.tau_nn.isZero(0.0)) << "no net ran";
  const int lstm_steps = lstm.steps;
  tick(controller(ControllerKind::kLstmAsmc));
  EXPECT_EQ(lstm.resets, 2) << "back to the LSTM: it starts afresh";
  EXPECT_EQ(lstm.steps, lstm_steps + 1);
  EXPECT_EQ(out.tau_nn, lstm.output + lstm.drift) << "one step since its reset";
  tick(controller(ControllerKind::kLstm));
  EXPECT_EQ(lstm.resets, 3) << "same net, other controller: still a change";
  tick(controller(ControllerKind::kLstm));
  EXPECT_EQ(lstm.resets, 3) << "already active: nothing changes";
}

TEST_F(LearnedControllerTest, NoNetStepWithoutALearnedController) {
  tick(controller(ControllerKind::kNone));
  tick();
  EXPECT_TRUE(out.tau.isZero(0.0));
  tick(controller(ControllerKind::kAsmc));
  tick();
  EXPECT_EQ(out.tau, asmc.tau);
  EXPECT_EQ(lstm.steps, 0);
  EXPECT_EQ(gru.steps, 0);
}

TEST(LearnedControllerRequests, ALearnedControllerWithoutItsNetIsRejected) {
  const auto params = twolink_default_params(1000.0);
  TickTestNet gru;
  ControllerWorkspace<2> ws;
  init_workspace<2>(ws, nullptr, 0, Vec2::Zero(), LearnedNets<2>{nullptr, &gru});
  JointFeedback<2> feedback;
  feedback.axis_state.fill(kClosedLoop);
  ControlOutput<2> out;
  for (ControllerKind k : {ControllerKind::kLstm, ControllerKind::kLstmAsmc}) {
    control_step(params, ws, feedback, controller(k), out);
    EXPECT_EQ(out.controller, ControllerKind::kAsmc);
  }
  OperatorRequest unknown;
  unknown.set_controller = 6;
  control_step(params, ws, feedback, unknown, out);
  EXPECT_EQ(ws.rejected_requests, 3);
  control_step(params, ws, feedback, controller(ControllerKind::kGru), out);
  EXPECT_EQ(out.controller, ControllerKind::kGru);
  EXPECT_EQ(ws.rejected_requests, 3);
  EXPECT_EQ(gru.steps, 1);
}

TEST(LearnedControllerRequests, InitWorkspaceRefusesAControllerWithoutItsNet) {
  ControllerWorkspace<2> ws;
  TickTestNet lstm;
  const LearnedNets<2> none, lstm_only{&lstm, nullptr};
  EXPECT_THROW(init_workspace<2>(ws, nullptr, 0, Vec2::Zero(), none, ControllerKind::kLstm),
               std::invalid_argument);
  EXPECT_THROW(init_workspace<2>(ws, nullptr, 0, Vec2::Zero(), lstm_only, ControllerKind::kGruAsmc),
               std::invalid_argument);
  EXPECT_THROW(init_workspace<2>(ws, nullptr, 0, Vec2::Zero(), none, static_cast<ControllerKind>(9)),
               std::invalid_argument);
  init_workspace<2>(ws, nullptr, 0, Vec2::Zero(), lstm_only, ControllerKind::kLstm);
  EXPECT_EQ(ws.controller, ControllerKind::kLstm);
  EXPECT_EQ(ws.nets.lstm, &lstm);
  EXPECT_EQ(lstm.resets, 1);
}

TEST(LearnedControllerRequests, ControllerKindPredicates) {
  EXPECT_FALSE(uses_net(ControllerKind::kNone));
  EXPECT_FALSE(uses_net(ControllerKind::kAsmc));
  EXPECT_TRUE(uses_net(ControllerKind::kLstm) && uses_net(ControllerKind::kGru));
  EXPECT_TRUE(uses_net(ControllerKind::kLstmAsmc) && uses_net(ControllerKind::kGruAsmc));
  EXPECT_TRUE(adds_sliding_pi(ControllerKind::kAsmc));
  EXPECT_FALSE(adds_sliding_pi(ControllerKind::kLstm) || adds_sliding_pi(ControllerKind::kGru));
  EXPECT_TRUE(adds_sliding_pi(ControllerKind::kLstmAsmc) && adds_sliding_pi(ControllerKind::kGruAsmc));
  EXPECT_FALSE(is_controller_kind(-1));
  EXPECT_FALSE(is_controller_kind(6));
}

}  // namespace
}  // namespace armloop
