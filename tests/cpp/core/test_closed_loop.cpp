// Closed loop without ODE: the true arm is TwoLinkModel plus viscous and
// (tanh-smoothed) Coulomb friction the controller does not know about,
// integrated by RK4 at 0.25 ms under a 1 kHz zero-order hold of
// control_step's torque. The paper's scenario (Patel et al. Sec. 4,
// Table 2): 10 s of tracking, optionally with the step disturbance
// d = (250, 100) N m from t = 7 s, entering as tau - d.
//
// The state is exact and the torque acts in the tick it was computed for;
// a second case delays it by one tick, as a bus round trip does.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "armloop/core/controller.hpp"
#include "armloop/core/twolink_defaults.hpp"

namespace armloop {
namespace {

constexpr double kRateHz = 1000.0;
constexpr int kSubsteps = 4;            // 0.25 ms RK4 steps per tick
constexpr int kTicks = 10000;           // 10 s
constexpr int kDisturbanceTick = 7000;  // t = 7 s
constexpr int kFadeInTicks = 1000;      // SinesSpec::ramp_s
const Vec2 kDisturbance(250.0, 100.0);  // N m
constexpr double kDeg = 180.0 / kPi;

struct TrueArm {
  TwoLinkModel rigid_body;
  Vec2 viscous{2.0, 1.0};  // N m s/rad
  Vec2 coulomb{1.5, 0.8};  // N m
  double coulomb_velocity = 0.01;  // rad/s, width of the tanh

  Vec2 acceleration(const Vec2& q, const Vec2& dq, const Vec2& tau) const {
    const Vec2 friction = viscous.cwiseProduct(dq) +
                          coulomb.cwiseProduct((dq / coulomb_velocity).array().tanh().matrix());
    return rigid_body.forward_dynamics(q, dq, tau - friction);
  }

  void rk4_step(Vec2& q, Vec2& dq, const Vec2& tau, double h) const {
    const Vec2 k1q = dq, k1v = acceleration(q, dq, tau);
    const Vec2 k2q = dq + 0.5 * h * k1v, k2v = acceleration(q + 0.5 * h * k1q, k2q, tau);
    const Vec2 k3q = dq + 0.5 * h * k2v, k3v = acceleration(q + 0.5 * h * k2q, k3q, tau);
    const Vec2 k4q = dq + h * k3v, k4v = acceleration(q + h * k3q, k4q, tau);
    q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
    dq += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
  }
};

struct LoopRun {
  Vec2 rmse_deg = Vec2::Zero();
  double average_rmse_deg = 0.0;
  double pre_disturbance_peak_deg = 0.0;  // max_j |e_j| over [1 s, 7 s): after the fade-in
  double peak_after_7s_deg = 0.0;         // max_j |e_j| over [7 s, 10 s)
  double recovery_s = 0.0;  // from 7 s until |e| stays within 2x the pre-disturbance peak
  Vec2 peak_tau = Vec2::Zero();
  int saturated_ticks = 0;
  uint32_t faults = 0;
  bool tracked_throughout = true;
};

LoopRun run_closed_loop(uint64_t seed, bool disturbed, bool one_tick_latency = false) {
  const Vec2 anchor(0.0, 0.0);  // both links horizontal: the largest gravity load
  const auto params = twolink_default_params(kRateHz);
  const auto trajectory = make_trajectory<2>("sines:" + std::to_string(seed), anchor);
  const Trajectory<2>* trajectories[] = {trajectory.get()};
  ControllerWorkspace<2> ws;
  init_workspace(ws, trajectories, 1, anchor);

  const TrueArm arm;
  Vec2 q = anchor, dq = Vec2::Zero();
  JointFeedback<2> feedback;
  feedback.axis_state.fill(8);
  ControlOutput<2> out;
  LoopRun run;
  Vec2 squared_error_sum = Vec2::Zero();
  int last_tick_outside_band = -1;
  double error_inf_deg[kTicks];
  Vec2 in_flight = Vec2::Zero();  // the torque sent last tick (latency case)

  for (int k = 0; k < kTicks; ++k) {
    feedback.q = q;
    feedback.dq = dq;
    OperatorRequest request;
    request.start = k == 0;
    control_step(params, ws, feedback, request, out);
    run.tracked_throughout = run.tracked_throughout && out.mode == LoopMode::kTrack;
    run.faults |= out.faults;
    run.saturated_ticks += (out.saturated[0] || out.saturated[1]) ? 1 : 0;
    run.peak_tau = run.peak_tau.cwiseMax(out.tau.cwiseAbs());

    const Vec2 e = q - out.q_desired;
    squared_error_sum += e.cwiseProduct(e);
    error_inf_deg[k] = e.cwiseAbs().maxCoeff() * kDeg;

    const Vec2 commanded = one_tick_latency ? in_flight : out.tau;
    in_flight = out.tau;
    const Vec2 tau = disturbed && k >= kDisturbanceTick ? Vec2(commanded - kDisturbance) : commanded;
    for (int s = 0; s < kSubsteps; ++s) arm.rk4_step(q, dq, tau, params.dt / kSubsteps);
  }

  run.rmse_deg = (squared_error_sum / kTicks).cwiseSqrt() * kDeg;
  run.average_rmse_deg = run.rmse_deg.mean();
  for (int k = kFadeInTicks; k < kDisturbanceTick; ++k) {
    run.pre_disturbance_peak_deg = std::fmax(run.pre_disturbance_peak_deg, error_inf_deg[k]);
  }
  for (int k = kDisturbanceTick; k < kTicks; ++k) {
    run.peak_after_7s_deg = std::fmax(run.peak_after_7s_deg, error_inf_deg[k]);
    if (error_inf_deg[k] > 2.0 * run.pre_disturbance_peak_deg) last_tick_outside_band = k;
  }
  run.recovery_s =
      last_tick_outside_band < 0 ? 0.0 : (last_tick_outside_band + 1 - kDisturbanceTick) / kRateHz;
  return run;
}

void report(uint64_t seed, const char* scenario, const LoopRun& r) {
  std::printf(
      "[closed loop] sines:%llu %-22s RMSE q1 %.5f deg, q2 %.5f deg, average %.5f deg | "
      "peak |e| before 7 s %.5f deg, after %.4f deg, back within 2x in %.3f s | "
      "peak |tau| (%.1f, %.1f) N m, saturated ticks %d\n",
      static_cast<unsigned long long>(seed), scenario, r.rmse_deg(0), r.rmse_deg(1), r.average_rmse_deg, r.pre_disturbance_peak_deg,
      r.peak_after_7s_deg, r.recovery_s, r.peak_tau(0), r.peak_tau(1), r.saturated_ticks);
  const std::string key = "sines" + std::to_string(seed) + "_" + scenario;
  ::testing::Test::RecordProperty(key + "_average_rmse_deg", std::to_string(r.average_rmse_deg));
  ::testing::Test::RecordProperty(key + "_peak_after_7s_deg", std::to_string(r.peak_after_7s_deg));
  ::testing::Test::RecordProperty(key + "_recovery_s", std::to_string(r.recovery_s));
}

// Table 2 of the paper, ASMC rows (average of the joint RMSEs, degrees).
constexpr double kPaperAsmcRmseDeg = 0.0514;
constexpr double kPaperAsmcDisturbedRmseDeg = 0.0557;

class ClosedLoop : public ::testing::TestWithParam<uint64_t> {};

TEST_P(ClosedLoop, TracksTheBuiltInFamilyWithAndWithoutTheStepDisturbance) {
  const uint64_t seed = GetParam();
  const LoopRun calm = run_closed_loop(seed, false);
  const LoopRun disturbed = run_closed_loop(seed, true);
  report(seed, "undisturbed", calm);
  report(seed, "disturbed", disturbed);

  for (const LoopRun* r : {&calm, &disturbed}) {
    EXPECT_TRUE(r->tracked_throughout);
    EXPECT_EQ(r->faults, 0u);
  }
  EXPECT_LT(calm.average_rmse_deg, kPaperAsmcRmseDeg);
  EXPECT_LT(disturbed.average_rmse_deg, kPaperAsmcDisturbedRmseDeg);

  // Regression bounds, ~5x above what this loop measured when written
  // (seeds 1-3: 0.0002-0.0003 deg calm, ~0.009 deg disturbed, peak
  // ~0.155 deg, back within 2x in <= 0.19 s, joint 1 clipped for 14-26 ms).
  EXPECT_LT(calm.average_rmse_deg, 0.0015);
  EXPECT_EQ(calm.saturated_ticks, 0);
  EXPECT_LT(disturbed.average_rmse_deg, 0.045);
  EXPECT_LT(disturbed.peak_after_7s_deg, 0.75);
  EXPECT_LT(disturbed.recovery_s, 1.0);
  EXPECT_LT(disturbed.saturated_ticks, 130);
}

// One tick between measurement and torque, the paper's gains at 1 kHz: the
// fastest mode of the sliding loop, lambda_max(M^-1 K), is 1150-1735 1/s
// for q2 in [0, 0.8] rad, i.e. 1.2-1.7 per tick: inside the zero-order-hold
// bound (< 2 per tick) but past what a one-tick delay tolerates (< 1), so
// the torque chatters between the limits on stretched-elbow poses.
// Measured when written: 0.011-0.045 deg average RMSE, torque clipped on
// 7-55% of ticks. This characterises that limit and checks that the loop
// stays inside its safety limits (no fault latched) without asserting accuracy.
TEST_P(ClosedLoop, OneTickOfLatencyStaysSafe) {
  const uint64_t seed = GetParam();
  const LoopRun delayed = run_closed_loop(seed, false, true);
  report(seed, "undisturbed, 1 tick late", delayed);
  EXPECT_TRUE(delayed.tracked_throughout);
  EXPECT_EQ(delayed.faults, 0u);
}

INSTANTIATE_TEST_SUITE_P(PaperScenario, ClosedLoop, ::testing::Values(1u, 2u, 3u),
                         [](const ::testing::TestParamInfo<uint64_t>& param_info) {
                           return "sines" + std::to_string(param_info.param);
                         });

}  // namespace
}  // namespace armloop
