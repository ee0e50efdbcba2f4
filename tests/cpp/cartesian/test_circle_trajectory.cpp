// The Cartesian circle reference (firmware/cartesian): q_r solved by the IK
// each sample must put the tool point on the path, its rates must be the
// derivatives of q_r, failures hold a finite reference, nothing allocates.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "armloop/cartesian/circle_trajectory.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/core/twolink_defaults.hpp"
#include "armloop/core/warnings.hpp"
#include "malloc_guard.hpp"

namespace armloop::cartesian {
namespace {

const Vec2 kAnchor(-1.0, 1.5);  // elbow bent; the sim's default Cartesian start pose
constexpr double kDt = 1e-3;    // s, the loop's period

CircleSpec spec_of(double radius, double period) {
  CircleSpec s;
  s.radius_m = radius;
  s.period_s = period;
  return s;
}

TEST(CircleTrajectory, StartsAtTheAnchorAtRest) {
  CircleTrajectory c(spec_of(0.3, 3.0), kAnchor);
  Reference<2> r;
  c.sample(0.0, r);
  EXPECT_LT((r.q - kAnchor).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_EQ(r.dq.norm(), 0.0);
  EXPECT_LT(r.ddq.norm(), 1e-12);
  EXPECT_FALSE(c.last_sample_held());
  EXPECT_TRUE(std::isinf(c.duration()));
  EXPECT_EQ(c.name(), "cartesian:circle:0.3:3");
}

TEST(CircleTrajectory, ForwardKinematicsOfTheReferenceIsThePath) {
  CircleTrajectory c(spec_of(0.3, 3.0), kAnchor);
  Reference<2> r;
  double worst = 0.0;
  for (int k = 0; k <= 10000; ++k) {
    const double t = k * kDt;
    c.sample(t, r);
    ASSERT_FALSE(c.last_sample_held()) << "t = " << t;
    ik::Vec3 x, xd, xdd;
    c.path(t, x, xd, xdd);
    const ik::Vec3 p = ik::fk_position(c.ik_model().chain, r.q);
    worst = std::max(worst, (p - x).norm());
    // The path really is the circle.
    ASSERT_NEAR((x - c.centre()).norm(), 0.3, 1e-12);
  }
  EXPECT_LT(worst, 1e-6);
  const CartesianStats& s = c.stats();
  EXPECT_EQ(s.samples, 10001);
  EXPECT_EQ(s.held, 0);
  EXPECT_EQ(s.singular_guard, 0);
  EXPECT_LE(s.max_iterations, 8);
  std::printf("[ cartesian ] 10 s at 1 kHz: max |FK(q_r) - x| %.2e m, %.2f FK+J evaluations per sample "
              "(max %d)\n",
              worst, static_cast<double>(s.iterations_total) / static_cast<double>(s.samples), s.max_iterations);
}

TEST(CircleTrajectory, RatesAreTheDerivativesOfTheReference) {
  // Central differences of q_r and qd_r, each from its own trajectory object
  // sampled at increasing times (the warm start is state).
  CircleTrajectory c(spec_of(0.3, 3.0), kAnchor);
  const double h = 1e-3;
  double worst_dq = 0.0, worst_ddq = 0.0, peak_dq = 0.0, peak_ddq = 0.0;
  for (double t = 0.2; t < 6.0; t += 0.0371) {  // the fade-in and full speed
    Reference<2> before, here, after;
    c.sample(t - h, before);
    c.sample(t, here);
    c.sample(t + h, after);
    const Vec2 fd_dq = (after.q - before.q) / (2 * h);
    const Vec2 fd_ddq = (after.dq - before.dq) / (2 * h);
    worst_dq = std::max(worst_dq, (fd_dq - here.dq).cwiseAbs().maxCoeff());
    worst_ddq = std::max(worst_ddq, (fd_ddq - here.ddq).cwiseAbs().maxCoeff());
    peak_dq = std::max(peak_dq, here.dq.cwiseAbs().maxCoeff());
    peak_ddq = std::max(peak_ddq, here.ddq.cwiseAbs().maxCoeff());
  }
  // Central-difference truncation ~h^2/6 |q'''|, IK noise ~1e-9 / h.
  EXPECT_LT(worst_dq, 1e-4);
  EXPECT_LT(worst_ddq, 1e-3);
  EXPECT_GT(peak_dq, 0.3);  // it moves
  EXPECT_GT(peak_ddq, 0.3);
  std::printf("[ cartesian ] |qd_r - FD| %.2e rad/s (peak qd %.2f), |qdd_r - FD| %.2e rad/s^2 (peak %.2f)\n",
              worst_dq, peak_dq, worst_ddq, peak_ddq);
}

template <int N>
void expect_bias_matches_jacobian_differences(const ik::AxisChain<N>& chain, const Vec<N>& q, const Vec<N>& qd) {
  // Jdot qd = d/dh J(q + h qd) qd at h = 0.
  const double h = 1e-6;
  ik::Vec3 p;
  ik::Jacobian<N> jp, jm;
  ik::fk_jacobian(chain, Vec<N>(q + h * qd), p, jp);
  ik::fk_jacobian(chain, Vec<N>(q - h * qd), p, jm);
  const ik::Vec3 fd = (jp - jm) * qd / (2 * h);
  const ik::Vec3 exact = bias_acceleration<N>(chain, q, qd);
  EXPECT_LT((fd - exact).norm(), 1e-6 * (1.0 + exact.norm())) << exact.transpose() << " vs " << fd.transpose();
}

TEST(BiasAcceleration, MatchesJacobianDifferencesForBothArms) {
  const auto two = ik::to_axis_chain<2>(ik::twolink_dh());
  const auto seven = ik::to_axis_chain<7>(ik::tsai7_dh());
  expect_bias_matches_jacobian_differences<2>(two, Vec2(-1.0, 1.5), Vec2(0.7, -2.1));
  expect_bias_matches_jacobian_differences<2>(two, Vec2(0.3, -0.4), Vec2(-1.3, 0.2));
  Vec<7> q, qd;
  q << 0.1, -0.5, 0.9, -1.2, 0.4, 0.3, -0.2;
  qd << 0.5, -1.0, 0.3, 0.8, -0.6, 1.1, 0.4;
  expect_bias_matches_jacobian_differences<7>(seven, q, qd);
}

TEST(CircleTrajectory, SamplingAllocatesNothing) {
  CircleTrajectory c(spec_of(0.3, 3.0), kAnchor);
  Reference<2> r;
  c.sample(0.0, r);
  uint64_t allocations = 0;
  const auto start = std::chrono::steady_clock::now();
  {
    testing::MallocGuard guard;
    for (int k = 1; k <= 10000; ++k) c.sample(k * kDt, r);
    allocations = guard.allocations();
  }
  const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(allocations, 0u);
  std::printf("[ cartesian ] %.2f us per sample (IK + rates), mean of 10000\n", us / 10000);
}

TEST(CircleTrajectory, AFailedSolveHoldsTheLastGoodReferenceAtRest) {
  CircleTrajectory c(spec_of(0.3, 3.0), kAnchor);
  Reference<2> good, r;
  for (int k = 0; k <= 1500; ++k) c.sample(k * kDt, good);
  // A non-finite time gives a non-finite target: invalid for the IK.
  c.sample(std::nan(""), r);
  EXPECT_TRUE(c.last_sample_held());
  EXPECT_EQ(r.q, good.q);
  EXPECT_EQ(r.dq.norm(), 0.0);
  EXPECT_EQ(r.ddq.norm(), 0.0);
  // A time jump far along the circle: the nearest solution is too far from
  // the warm start for one tick (a branch jump looks the same): held.
  c.sample(1.5, good);
  ASSERT_FALSE(c.last_sample_held());
  c.sample(2.9, r);
  EXPECT_TRUE(c.last_sample_held());
  EXPECT_EQ(r.q, good.q);
  EXPECT_TRUE(all_finite(r.q));
  EXPECT_EQ(c.stats().held, 2);
  // Time going back (a new CMD_START) restarts from the anchor.
  c.sample(0.0, r);
  EXPECT_LT((r.q - kAnchor).cwiseAbs().maxCoeff(), 1e-8);
}

TEST(CircleTrajectory, TheTickLatchesReferenceHeldAndKeepsTracking) {
  CircleTrajectory c(spec_of(0.3, 3.0), kAnchor);
  const auto params = twolink_default_params(1000.0);
  ControllerWorkspace<2> ws;
  const Trajectory<2>* list[] = {&c};
  init_workspace(ws, list, 1, kAnchor);
  JointFeedback<2> fb;
  fb.q = kAnchor;
  fb.axis_state.fill(8);  // CLOSED_LOOP_CONTROL
  ControlOutput<2> out;
  OperatorRequest start;
  start.start = true;
  control_step(params, ws, fb, start, out);
  ASSERT_EQ(out.mode, LoopMode::kTrack);
  EXPECT_EQ(out.warnings, 0u);
  // Make the next sample fail: a time jump the warm start cannot follow.
  ws.track_ticks = 2000;
  control_step(params, ws, fb, {}, out);
  EXPECT_EQ(out.warnings & warning::kReferenceHeld, warning::kReferenceHeld);
  EXPECT_EQ(out.mode, LoopMode::kTrack);
  EXPECT_EQ(ws.reference_held_ticks, 1);
  EXPECT_TRUE(all_finite(out.q_desired));
  EXPECT_TRUE(all_finite(out.tau));
  // Latched until CMD_CLEAR_FAULTS, also over good ticks (time going back
  // restarts the warm start from the anchor: good again).
  ws.track_ticks = 3;
  control_step(params, ws, fb, {}, out);
  EXPECT_EQ(ws.reference_held_ticks, 1);
  EXPECT_EQ(out.warnings & warning::kReferenceHeld, warning::kReferenceHeld);
  OperatorRequest clear;
  clear.clear_faults = true;
  control_step(params, ws, fb, clear, out);
  EXPECT_EQ(out.warnings, 0u);
}

TEST(CircleTrajectory, RefusesCirclesTheArmCannotFollow) {
  EXPECT_THROW(CircleTrajectory(spec_of(0.3, 3.0), Vec2(-1.0, 0.0)), std::invalid_argument);  // straight elbow
  EXPECT_THROW(CircleTrajectory(spec_of(0.8, 3.0), kAnchor), std::invalid_argument);  // folds the elbow
  EXPECT_THROW(CircleTrajectory(spec_of(0.0, 3.0), kAnchor), std::invalid_argument);
  EXPECT_THROW(CircleTrajectory(spec_of(0.3, -1.0), kAnchor), std::invalid_argument);
  EXPECT_THROW(CircleTrajectory(spec_of(0.3, 3.0), Vec2(std::nan(""), 1.0)), std::invalid_argument);
  try {
    CircleTrajectory(spec_of(0.3, 3.0), Vec2(-1.0, 0.01));
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("elbow"), std::string::npos) << e.what();
  }
  // The spec is checked before the IK model is built from it: its own message.
  for (const int iterations : {0, 101}) {
    CircleSpec spec = spec_of(0.3, 3.0);
    spec.max_iterations = iterations;
    try {
      CircleTrajectory(spec, kAnchor);
      FAIL() << "no throw for max_iterations " << iterations;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("cartesian:circle: max_iterations must be 1..100"), std::string::npos)
          << e.what();
    }
  }
}

TEST(ReferenceFactory, ParsesCartesianSpecsAndPassesTheRestOn) {
  auto c = make_reference_trajectory("cartesian:circle:0.25:5", kAnchor);
  EXPECT_EQ(c->name(), "cartesian:circle:0.25:5");
  EXPECT_EQ(make_reference_trajectory("cartesian:circle", kAnchor)->name(), "cartesian:circle:0.2:4");
  EXPECT_EQ(make_reference_trajectory("sines:3", kAnchor)->name(), "sines:3");
  for (const char* bad : {"cartesian:", "cartesian:square", "cartesian:circle:abc", "cartesian:circle:0.2:4:9",
                          "cartesian:circle:0.2x"}) {
    EXPECT_THROW(make_reference_trajectory(bad, kAnchor), std::invalid_argument) << bad;
  }
}

}  // namespace
}  // namespace armloop::cartesian
