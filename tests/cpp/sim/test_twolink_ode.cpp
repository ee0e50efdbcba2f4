// The ODE arm is the paper's arm: its motion agrees with the closed form
//   M(q) qdd + C(q, qd) qd + G(q) + Fv qd + Fc sign(qd) + d = tau
// of armloop::TwoLinkModel, and friction, the disturbance and the joint
// angles behave as documented.
//
// How the comparison is made honest. ODE integrates maximal coordinates at
// the velocity level (semi-implicit Euler): the hinge constraint is imposed
// on the new velocities with the current Jacobian, so the centripetal J-dot v
// term only shows up through the Jacobian's change from one substep to the
// next. From a freshly set state the first substep has no history and drops
// it completely: its acceleration is M^-1 (tau - F - G), missing M^-1 C qd
// (ColdStartDropsExactlyTheVelocityProductTerm measures that; it is tens of
// rad/s^2 at a few rad/s). The position drift that first substep leaves is
// then pulled back by the joint error reduction (ERP 0.2 per substep), so the
// transient decays as 0.8^k. Hence: set a random state, let the solver run
// kWarmUpSubsteps (10 ms, 0.8^40 ~ 1e-4), then compare the finite-difference
// acceleration of the hinge rates over one substep with the closed form at
// that substep's start state. What remains is the integrator's O(h) error
// (AccelerationErrorIsFirstOrderInTheStep shows it halves with h).
//
// Measured at h = 0.25 ms over 400 seeded states (|q| <= pi, 1 <= |qd_j| <= 5
// rad/s, |tau| <= 30 / 15 N m, both joints sliding): max |qdd error| 0.068
// rad/s^2, at most 0.28 % of the state's largest |qdd|. Asserted: 0.1 rad/s^2
// and 0.5 %.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "armloop/core/twolink_model.hpp"
#include "armloop/sim/twolink_ode.hpp"
#include "malloc_guard.hpp"

namespace armloop::sim {
namespace {

constexpr int kWarmUpSubsteps = 40;
constexpr int kSamples = 400;

Vec2 friction_torque(const JointFriction& f, const Vec2& dq) {
  return -f.viscous.cwiseProduct(dq) - f.coulomb.cwiseProduct(dq.cwiseSign());
}

// qdd of the closed form with the configured (sliding) friction added.
Vec2 closed_form_qdd(const TwoLinkModel& model, const JointFriction& f, const Vec2& q, const Vec2& dq,
                     const Vec2& tau) {
  return model.forward_dynamics(q, dq, tau + friction_torque(f, dq));
}

double energy(const TwoLinkModel& model, const Vec2& q, const Vec2& dq) {
  Mat2 M;
  model.mass_matrix(q, M);
  const double potential = model.a5 * std::sin(q(0)) + model.a6 * std::sin(q(0) + q(1) - model.params.delta_e);
  return 0.5 * dq.dot(M * dq) + potential;
}

struct RandomCase {
  Vec2 q, dq, tau;
};

class CaseGenerator {
 public:
  explicit CaseGenerator(uint32_t seed) : rng_(seed) {}
  RandomCase next() {
    RandomCase c;
    c.q = Vec2(kPi * u(), kPi * u());
    do {
      c.dq = Vec2(5.0 * u(), 5.0 * u());
    } while (c.dq.cwiseAbs().minCoeff() < 1.0);  // sliding, well away from stick
    c.tau = Vec2(30.0 * u(), 15.0 * u());
    return c;
  }

 private:
  double u() { return dist_(rng_); }
  std::mt19937 rng_;
  std::uniform_real_distribution<double> dist_{-1.0, 1.0};
};

struct AccuracyResult {
  double max_abs = 0.0;  // rad/s^2
  double max_rel = 0.0;  // error / max|qdd| of the state
  double max_friction_error = 0.0;
  int used = 0;
};

// Warm up from each random state, then measure one substep (see file comment).
AccuracyResult measure_warm_accuracy(double physics_dt, uint32_t seed) {
  TwoLinkOdeConfig config;
  config.physics_dt = physics_dt;
  TwoLinkOde arm(config);
  const TwoLinkModel model(config.params);
  CaseGenerator gen(seed);
  AccuracyResult r;
  while (r.used < kSamples) {
    const RandomCase c = gen.next();
    arm.set_state(c.q, c.dq);
    const int warm_up = static_cast<int>(std::lround(kWarmUpSubsteps * config.kMaxPhysicsDt / physics_dt));
    bool slid_throughout = true;
    for (int i = 0; i < warm_up; ++i) {
      arm.step(c.tau, physics_dt);
      slid_throughout &= arm.state().dq.cwiseSign() == c.dq.cwiseSign();
    }
    const TwoLinkState before = arm.state();
    arm.step(c.tau, physics_dt);
    const TwoLinkState after = arm.state();
    // Coulomb friction is only sign(qd) while the joint slides.
    if (!slid_throughout || after.dq.cwiseSign() != c.dq.cwiseSign()) continue;
    ++r.used;
    const Vec2 ode_qdd = (after.dq - before.dq) / physics_dt;
    const Vec2 exact_qdd = closed_form_qdd(model, config.friction, before.q, before.dq, c.tau);
    const double err = (ode_qdd - exact_qdd).cwiseAbs().maxCoeff();
    r.max_abs = std::max(r.max_abs, err);
    r.max_rel = std::max(r.max_rel, err / exact_qdd.cwiseAbs().maxCoeff());
    const Vec2 reported = arm.last_step_torques().friction;
    r.max_friction_error = std::max(
        r.max_friction_error, (reported - friction_torque(config.friction, before.dq)).cwiseAbs().maxCoeff());
  }
  return r;
}

TEST(TwoLinkOde, HingeAnglesAndRatesFollowSetStateForAnyAngle) {
  TwoLinkOde arm(TwoLinkOdeConfig{});
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> wide(-20.0, 20.0);
  for (int i = 0; i < 200; ++i) {
    const Vec2 q(wide(rng), wide(rng));
    const Vec2 dq(wide(rng), wide(rng));
    arm.set_state(q, dq);
    EXPECT_NEAR(arm.state().q(0), q(0), 1e-9);
    EXPECT_NEAR(arm.state().q(1), q(1), 1e-9);
    EXPECT_NEAR(arm.state().dq(0), dq(0), 1e-9);
    EXPECT_NEAR(arm.state().dq(1), dq(1), 1e-9);
  }
}

TEST(TwoLinkOde, AnglesStayContinuousOverFullTurns) {
  // No gravity or friction and a constant elbow torque: the elbow spins up
  // through +-pi many times; its angle must be the integral of its rate.
  TwoLinkOdeConfig config;
  config.params.g = 0.0;
  config.friction = JointFriction{Vec2::Zero(), Vec2::Zero()};
  TwoLinkOde arm(config);
  arm.set_state(Vec2(0.0, 3.0), Vec2::Zero());
  const double dt = 1e-3;
  double integral = arm.state().q(1);
  for (int k = 0; k < 1000; ++k) {
    const double rate_before = arm.state().dq(1);
    arm.step(Vec2(0.0, 20.0), dt);
    integral += 0.5 * (rate_before + arm.state().dq(1)) * dt;
  }
  EXPECT_GT(arm.state().q(1), 3.0 + 4.0 * kPi);  // two full turns: through +-pi twice
  EXPECT_NEAR(arm.state().q(1), integral, 1e-2);
}

TEST(TwoLinkOde, ColdStartDropsExactlyTheVelocityProductTerm) {
  // The caution of the file comment, measured: from a freshly set state the
  // first substep's acceleration is the closed form without C(q, qd) qd.
  const TwoLinkOdeConfig config;
  TwoLinkOde arm(config);
  const TwoLinkModel model(config.params);
  CaseGenerator gen(5);
  double max_vs_no_coriolis = 0.0, max_vs_full = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    const RandomCase c = gen.next();
    arm.set_state(c.q, c.dq);
    arm.step(c.tau, config.physics_dt);
    const Vec2 ode_qdd = (arm.state().dq - c.dq) / config.physics_dt;
    Mat2 M, C;
    Vec2 G;
    model.compute(c.q, c.dq, M, C, G);
    const Vec2 no_coriolis = M.inverse() * (c.tau + friction_torque(config.friction, c.dq) - G);
    max_vs_no_coriolis = std::max(max_vs_no_coriolis, (ode_qdd - no_coriolis).cwiseAbs().maxCoeff());
    max_vs_full = std::max(max_vs_full,
                           (ode_qdd - closed_form_qdd(model, config.friction, c.q, c.dq, c.tau)).cwiseAbs().maxCoeff());
  }
  std::cout << "cold first substep: max |qdd - closed form| = " << max_vs_full
            << " rad/s^2; max |qdd - closed form without C qd| = " << max_vs_no_coriolis << " rad/s^2\n";
  EXPECT_LT(max_vs_no_coriolis, 1e-3);
  EXPECT_GT(max_vs_full, 10.0);  // why the accuracy test warms up first
}

TEST(TwoLinkOde, AccelerationsMatchClosedFormAfterWarmUp) {
  const AccuracyResult r = measure_warm_accuracy(TwoLinkOdeConfig::kMaxPhysicsDt, 7);
  std::cout << "warm substep (h = 0.25 ms, " << r.used << " states): max |qdd error| = " << r.max_abs
            << " rad/s^2, max relative = " << 100.0 * r.max_rel << " %\n";
  EXPECT_EQ(r.used, kSamples);
  EXPECT_LT(r.max_abs, 0.1);
  EXPECT_LT(r.max_rel, 0.005);
  // The friction the arm reports is the configured viscous + Coulomb.
  EXPECT_LT(r.max_friction_error, 1e-9);
}

TEST(TwoLinkOde, AccelerationErrorIsFirstOrderInTheStep) {
  // The residual is the integrator's, not a modelling error: it halves with h.
  const AccuracyResult coarse = measure_warm_accuracy(TwoLinkOdeConfig::kMaxPhysicsDt, 3);
  const AccuracyResult fine = measure_warm_accuracy(TwoLinkOdeConfig::kMaxPhysicsDt / 2.0, 3);
  const double ratio = coarse.max_abs / fine.max_abs;
  std::cout << "max |qdd error|: h = 0.25 ms " << coarse.max_abs << ", h = 0.125 ms " << fine.max_abs
            << " (ratio " << ratio << ")\n";
  EXPECT_GT(ratio, 1.7);
  EXPECT_LT(ratio, 2.3);
}

TEST(TwoLinkOde, TrajectoriesFromRestMatchRk4OfTheClosedForm) {
  // Whole trajectories, friction included: 0.5 s swings from rest (no cold
  // start error at zero velocity) against RK4 at 10 us on the closed form.
  const TwoLinkOdeConfig config;
  TwoLinkOde arm(config);
  const TwoLinkModel model(config.params);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  struct X {
    Vec2 q, dq;
  };
  double max_q_err = 0.0, max_dq_err = 0.0;
  for (int s = 0; s < 20; ++s) {
    const Vec2 q0(kPi * u(rng), kPi * u(rng));
    const Vec2 tau(10.0 * u(rng), 5.0 * u(rng));
    auto f = [&](const X& x) { return X{x.dq, closed_form_qdd(model, config.friction, x.q, x.dq, tau)}; };
    X x{q0, Vec2::Zero()};
    const double h = 1e-5;
    for (int i = 0; i < 50000; ++i) {
      const X k1 = f(x);
      const X k2 = f({x.q + h / 2 * k1.q, x.dq + h / 2 * k1.dq});
      const X k3 = f({x.q + h / 2 * k2.q, x.dq + h / 2 * k2.dq});
      const X k4 = f({x.q + h * k3.q, x.dq + h * k3.dq});
      x.q += h / 6 * (k1.q + 2 * k2.q + 2 * k3.q + k4.q);
      x.dq += h / 6 * (k1.dq + 2 * k2.dq + 2 * k3.dq + k4.dq);
    }
    arm.set_state(q0, Vec2::Zero());
    for (int k = 0; k < 500; ++k) arm.step(tau, 1e-3);
    max_q_err = std::max(max_q_err, (arm.state().q - x.q).cwiseAbs().maxCoeff());
    max_dq_err = std::max(max_dq_err, (arm.state().dq - x.dq).cwiseAbs().maxCoeff());
  }
  std::cout << "0.5 s from rest vs RK4: max |q error| = " << max_q_err << " rad, max |dq error| = " << max_dq_err
            << " rad/s\n";
  EXPECT_LT(max_q_err, 3e-3);
  EXPECT_LT(max_dq_err, 1e-2);
}

TEST(TwoLinkOde, FrictionlessSwingConservesEnergy) {
  TwoLinkOdeConfig config;
  config.friction = JointFriction{Vec2::Zero(), Vec2::Zero()};
  TwoLinkOde arm(config);
  const TwoLinkModel model(config.params);
  arm.set_state(Vec2(0.0, 0.0), Vec2::Zero());  // both links horizontal-ish: a big swing
  const double e0 = energy(model, arm.state().q, arm.state().dq);
  double max_kinetic = 0.0, max_drift = 0.0;
  for (int k = 0; k < 3000; ++k) {
    arm.step(Vec2::Zero(), 1e-3);
    const TwoLinkState& s = arm.state();
    const double e = energy(model, s.q, s.dq);
    max_drift = std::max(max_drift, std::abs(e - e0));
    Mat2 M;
    model.mass_matrix(s.q, M);
    max_kinetic = std::max(max_kinetic, 0.5 * s.dq.dot(M * s.dq));
  }
  std::cout << "frictionless 3 s swing: max |E - E0| = " << max_drift << " J of max kinetic " << max_kinetic
            << " J\n";
  EXPECT_GT(max_kinetic, 10.0);  // it really swung
  EXPECT_LT(max_drift, 1e-3 * max_kinetic);
}

TEST(TwoLinkOde, FrictionDissipatesWhatItReports) {
  const TwoLinkOdeConfig config;
  TwoLinkOde arm(config);
  const TwoLinkModel model(config.params);
  arm.set_state(Vec2(0.0, 0.0), Vec2::Zero());
  const double dt = 1e-3;
  double e_prev = energy(model, arm.state().q, arm.state().dq);
  const double e0 = e_prev;
  double dissipated = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const Vec2 dq_before = arm.state().dq;
    arm.step(Vec2::Zero(), dt);
    const TwoLinkState& s = arm.state();
    const double e = energy(model, s.q, s.dq);
    EXPECT_LE(e, e_prev + 1e-4) << "friction added energy at step " << k;
    // Power of the reported friction torque, trapezoidal over the step.
    dissipated -= arm.last_step_torques().friction.dot(0.5 * (dq_before + s.dq)) * dt;
    e_prev = e;
  }
  std::cout << "with friction: energy lost " << e0 - e_prev << " J, reported friction work " << dissipated
            << " J\n";
  EXPECT_GT(dissipated, 1.0);
  EXPECT_NEAR(e0 - e_prev, dissipated, 0.01 * dissipated);
}

TEST(TwoLinkOde, JointSticksBelowCoulombAndSlipsAbove) {
  const TwoLinkOdeConfig config;
  const TwoLinkModel model(config.params);
  const Vec2 pose(0.3, 0.7);
  Vec2 gravity;
  model.gravity(pose, gravity);
  for (int j = 0; j < 2; ++j) {
    const double fc = config.friction.coulomb(j);
    for (double fraction : {0.9, 1.1}) {
      TwoLinkOde arm(config);
      arm.set_state(pose, Vec2::Zero());
      Vec2 tau = gravity;
      tau(j) += fraction * fc;
      for (int k = 0; k < 1000; ++k) arm.step(tau, 1e-3);
      const double moved = std::abs(arm.state().q(j) - pose(j));
      if (fraction < 1.0) {
        EXPECT_LT(moved, 1e-6) << "joint " << j << " slipped under " << fraction << " Fc";
        EXPECT_NEAR(arm.last_step_torques().friction(j), -fraction * fc, 1e-6);
      } else {
        EXPECT_GT(moved, 1e-2) << "joint " << j << " stuck under " << fraction << " Fc";
      }
    }
  }
}

TEST(TwoLinkOde, DisturbanceActsFromItsTimeOn) {
  TwoLinkOdeConfig config;
  config.friction = JointFriction{Vec2::Zero(), Vec2::Zero()};
  config.disturbance.enabled = true;
  config.disturbance.start_time_s = 0.0105;  // half way into the 11th 1 ms step
  TwoLinkOde arm(config);
  const TwoLinkModel model(config.params);
  const Vec2 pose(0.2, -0.4);
  Vec2 gravity;
  model.gravity(pose, gravity);
  arm.set_state(pose, Vec2::Zero());
  for (int k = 0; k < 10; ++k) {
    arm.step(gravity, 1e-3);  // gravity compensated: at rest
    EXPECT_EQ(arm.last_step_torques().disturbance, Vec2::Zero()) << "step " << k;
  }
  EXPECT_LT(arm.state().dq.norm(), 1e-9);
  arm.step(gravity, 1e-3);  // 2 of its 4 substeps are past 10.5 ms
  EXPECT_LT((arm.last_step_torques().disturbance - 0.5 * config.disturbance.torque).norm(), 1e-12);
  arm.set_state(pose, Vec2::Zero());
  const double h = config.physics_dt;
  arm.step(gravity, h);
  EXPECT_EQ(arm.last_step_torques().disturbance, config.disturbance.torque);
  // At rest the first substep has no velocity terms to miss: qdd = M^-1 (-d),
  // up to the softness of ODE's constraints (CFM 1e-10).
  const Vec2 expected = model.forward_dynamics(pose, Vec2::Zero(), gravity - config.disturbance.torque);
  EXPECT_LT(((arm.state().dq / h) - expected).cwiseAbs().maxCoeff(), 1e-5 * expected.norm());
}

TEST(TwoLinkOde, StepsAreRateConsistent) {
  TwoLinkOde arm(TwoLinkOdeConfig{});
  EXPECT_EQ(arm.substeps_for(1e-3), 4);
  EXPECT_EQ(arm.substeps_for(0.25e-3), 1);
  EXPECT_EQ(arm.substeps_for(1.0 / 3000.0), 2);  // two substeps of 0.167 ms
  for (int k = 0; k < 3000; ++k) arm.step(Vec2::Zero(), 1.0 / 3000.0);
  EXPECT_NEAR(arm.time(), 1.0, 1e-12);
}

TEST(TwoLinkOde, RejectsNonFiniteTorqueAndBadPeriod) {
  TwoLinkOde arm(TwoLinkOdeConfig{});
  arm.set_state(Vec2(0.1, 0.2), Vec2(0.3, 0.4));
  const TwoLinkState before = arm.state();
  EXPECT_FALSE(arm.step(Vec2(std::nan(""), 0.0), 1e-3));
  EXPECT_FALSE(arm.step(Vec2::Zero(), 0.0));
  EXPECT_FALSE(arm.step(Vec2::Zero(), -1e-3));
  EXPECT_FALSE(arm.step(Vec2::Zero(), std::numeric_limits<double>::infinity()));
  EXPECT_FALSE(arm.step(Vec2::Zero(), 1e9));  // beyond kMaxSubsteps
  EXPECT_EQ(arm.state().q, before.q);
  EXPECT_EQ(arm.time(), 0.0);
  EXPECT_TRUE(arm.step(Vec2::Zero(), 1e-3));
}

TEST(TwoLinkOde, StepDoesNotAllocateOnceRunning) {
  TwoLinkOde arm(TwoLinkOdeConfig{});
  arm.set_state(Vec2(0.1, 0.2), Vec2(1.0, -1.0));
  arm.step(Vec2(1.0, 1.0), 1e-3);  // ODE sizes its step arena on the first step
  armloop::testing::MallocGuard guard;
  for (int k = 0; k < 100; ++k) arm.step(Vec2(1.0, 1.0), 1e-3);
  EXPECT_EQ(guard.allocations(), 0u);
}

TEST(TwoLinkOdeConfig, ValidationNamesTheField) {
  TwoLinkOdeConfig config;
  config.physics_dt = 1e-3;
  try {
    config.validate();
    FAIL() << "physics_dt 1e-3 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("physics_dt"), std::string::npos) << e.what();
  }
  config = TwoLinkOdeConfig{};
  config.friction.coulomb(1) = -1.0;
  EXPECT_THROW(TwoLinkOde{config}, std::invalid_argument);
  config = TwoLinkOdeConfig{};
  config.params.me = 0.0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace armloop::sim
