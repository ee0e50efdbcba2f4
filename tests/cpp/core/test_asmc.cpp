// ASMC (Patel et al. eq. 10-12) against values worked out longhand here,
// joint by joint in scalars, from the paper's formulas and the Slotine-Li
// numbers; the code under test is only called, never reused.
#include <gtest/gtest.h>

#include <cmath>

#include "armloop/core/asmc.hpp"
#include "armloop/core/twolink_model.hpp"

namespace armloop {
namespace {

constexpr double kDt = 1e-3;
const Vec2 kTauMax(350.0, 150.0);

// The lumped parameters of eq. (29) from m1 = 1, l1 = 1, me = 2, I1 = 0.12,
// lc1 = 0.5, Ie = 0.25, lce = 0.6, delta_e = 30 deg, g = 9.81.
const double kDeltaE = 30.0 * kPi / 180.0;
const double a1 = 0.12 + 1.0 * 0.25 + 0.25 + 2.0 * 0.36 + 2.0 * 1.0;  // 3.34
const double a2 = 0.25 + 2.0 * 0.36;                                    // 0.97
const double a3 = 2.0 * 1.0 * 0.6 * std::cos(kDeltaE);
const double a4 = 2.0 * 1.0 * 0.6 * std::sin(kDeltaE);                  // 0.6
const double a5 = (1.0 * 0.5 + 2.0 * 1.0) * 9.81;                       // 24.525
const double a6 = 2.0 * 0.6 * 9.81;                                     // 11.772

struct LonghandState {
  double int_e[2], int_S[2];
};

// One ASMC tick, eq. (10)-(12), with the anti-windup clamp |Gamma int S| <= tau_max.
// Gravity uses the centre of mass at q1 + q2 - delta_e (see twolink_model.hpp).
void longhand_asmc(const double q[2], const double dq[2], const double qd[2], const double dqd[2],
                   const double ddqd[2], LonghandState& st, double tau[2], double S[2]) {
  const double K[2] = {400.0, 200.0}, Gamma[2] = {20000.0, 10000.0}, Lambda = 50.0;
  double dqr[2], ddqr[2];
  for (int i = 0; i < 2; ++i) {
    const double e = q[i] - qd[i], de = dq[i] - dqd[i];
    st.int_e[i] += e * kDt;
    S[i] = de + 2.0 * Lambda * e + Lambda * Lambda * st.int_e[i];
    dqr[i] = dqd[i] - 2.0 * Lambda * e - Lambda * Lambda * st.int_e[i];
    ddqr[i] = ddqd[i] - 2.0 * Lambda * de - Lambda * Lambda * e;
    st.int_S[i] += S[i] * kDt;
    const double bound = kTauMax(i) / Gamma[i];
    st.int_S[i] = std::fmin(bound, std::fmax(-bound, st.int_S[i]));
  }
  const double c2 = std::cos(q[1]), s2 = std::sin(q[1]);
  const double M11 = a1 + 2.0 * a3 * c2 + 2.0 * a4 * s2, M12 = a2 + a3 * c2 + a4 * s2, M22 = a2;
  const double h = a3 * s2 - a4 * c2;
  const double C11 = -h * dq[1], C12 = -h * (dq[0] + dq[1]), C21 = h * dq[0], C22 = 0.0;
  const double g_e = a6 * std::cos(q[0] + q[1] - kDeltaE);
  const double g1 = a5 * std::cos(q[0]) + g_e, g2 = g_e;
  const double tau_m[2] = {M11 * ddqr[0] + M12 * ddqr[1] + C11 * dqr[0] + C12 * dqr[1] + g1,
                           M12 * ddqr[0] + M22 * ddqr[1] + C21 * dqr[0] + C22 * dqr[1] + g2};
  for (int i = 0; i < 2; ++i) tau[i] = tau_m[i] - K[i] * S[i] - Gamma[i] * st.int_S[i];
}

Reference<2> reference(const double qd[2], const double dqd[2], const double ddqd[2]) {
  Reference<2> r;
  r.q << qd[0], qd[1];
  r.dq << dqd[0], dqd[1];
  r.ddq << ddqd[0], ddqd[1];
  return r;
}

TEST(Asmc, MatchesLonghandValuesOverSeveralTicks) {
  const TwoLinkModel model;
  const AsmcGains<2> gains = paper_asmc_gains(kTauMax);
  struct Case {
    double q[2], dq[2], qd[2], dqd[2], ddqd[2];
  };
  const Case cases[] = {
      {{0.31, -0.42}, {0.5, -1.1}, {0.30, -0.40}, {0.45, -1.0}, {2.0, -3.0}},
      {{-1.05, 1.9}, {-0.2, 0.7}, {-1.052, 1.897}, {-0.25, 0.68}, {-0.5, 1.5}},
  };
  for (const Case& c : cases) {
    AsmcState<2> state;
    LonghandState expected_state{{0, 0}, {0, 0}};
    for (int tick = 0; tick < 3; ++tick) {  // three ticks: the integrators carry over
      AsmcOutput<2> out;
      asmc_step(gains, model, kDt, state, Vec2(c.q[0], c.q[1]), Vec2(c.dq[0], c.dq[1]),
                reference(c.qd, c.dqd, c.ddqd), out);
      double tau[2], S[2];
      longhand_asmc(c.q, c.dq, c.qd, c.dqd, c.ddqd, expected_state, tau, S);
      for (int i = 0; i < 2; ++i) {
        EXPECT_NEAR(out.tau(i), tau[i], 1e-9 * (1.0 + std::fabs(tau[i]))) << "tick " << tick;
        EXPECT_NEAR(out.sliding.S(i), S[i], 1e-12);
        EXPECT_NEAR(state.int_e(i), expected_state.int_e[i], 1e-15);
        EXPECT_NEAR(state.int_S(i), expected_state.int_S[i], 1e-15);
      }
    }
  }
}

TEST(Asmc, IntegratorsAccumulateRectanglesAndReset) {
  const AsmcGains<2> gains = paper_asmc_gains(kTauMax);
  AsmcState<2> state;
  SlidingTerms<2> out;
  Reference<2> ref;
  const Vec2 e(1e-4, -2e-4);  // small: the clamp must not engage
  for (int tick = 1; tick <= 5; ++tick) {
    sliding_step<2>(gains, kDt, state, e, Vec2::Zero(), ref, out);
    EXPECT_NEAR(state.int_e(0), tick * e(0) * kDt, 1e-18);
    EXPECT_NEAR(state.int_e(1), tick * e(1) * kDt, 1e-18);
  }
  // int S = sum over ticks of (2 Lambda e + Lambda^2 int e) dt.
  double expected_int_S0 = 0.0;
  for (int tick = 1; tick <= 5; ++tick) expected_int_S0 += (100.0 * e(0) + 2500.0 * tick * e(0) * kDt) * kDt;
  EXPECT_NEAR(state.int_S(0), expected_int_S0, 1e-15);
  state.reset();
  EXPECT_TRUE(state.int_e.isZero(0.0));
  EXPECT_TRUE(state.int_S.isZero(0.0));
}

TEST(Asmc, AntiWindupClampsTheIntegralTorqueAndReleasesAtOnce) {
  const AsmcGains<2> gains = paper_asmc_gains(kTauMax);
  AsmcState<2> state;
  SlidingTerms<2> out;
  Reference<2> ref;
  for (int tick = 0; tick < 2000; ++tick) {  // a persistent error far beyond what tau_max can fix
    sliding_step<2>(gains, kDt, state, Vec2(0.2, -0.2), Vec2::Zero(), ref, out);
  }
  EXPECT_DOUBLE_EQ(gains.Gamma(0) * state.int_S(0), kTauMax(0));
  EXPECT_DOUBLE_EQ(gains.Gamma(1) * state.int_S(1), -kTauMax(1));
  EXPECT_DOUBLE_EQ(out.tau_pi(0), -gains.K(0) * out.S(0) - kTauMax(0));
  // The first tick with S of the other sign leaves the clamp: nothing was stored beyond it.
  state.int_e.setZero();
  sliding_step<2>(gains, kDt, state, Vec2(-0.01, 0.01), Vec2::Zero(), ref, out);
  EXPECT_LT(gains.Gamma(0) * state.int_S(0), kTauMax(0));
  EXPECT_GT(gains.Gamma(1) * state.int_S(1), -kTauMax(1));
}

TEST(Asmc, ModelTorqueIsInverseDynamicsWhenTheReferenceIsFollowedExactly) {
  const TwoLinkModel model;
  const AsmcGains<2> gains = paper_asmc_gains(kTauMax);
  Reference<2> ref;
  ref.q << 0.4, -1.1;
  ref.dq << 1.2, -0.6;
  ref.ddq << -3.0, 4.5;
  AsmcState<2> state;
  AsmcOutput<2> out;
  asmc_step(gains, model, kDt, state, ref.q, ref.dq, ref, out);
  const Vec2 expected = model.inverse_dynamics(ref.q, ref.dq, ref.ddq);
  EXPECT_LT((out.tau_model - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(out.sliding.tau_pi.isZero(0.0));
  EXPECT_LT((out.tau - expected).cwiseAbs().maxCoeff(), 1e-12);
}

}  // namespace
}  // namespace armloop
