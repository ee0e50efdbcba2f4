// The IK solver: FK targets of random q within the limits are solved to the
// 0.1 mm tolerance within the limits; unreachable and bad targets get their
// status and a closest reach (never garbage); results are deterministic and
// the work is bounded by the options.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "armloop/core/splitmix64.hpp"
#include "armloop/ik/solver.hpp"
#include "ik_test_support.hpp"

namespace armloop::ik {
namespace {

using test::random_q;
using test::random_reachable_target;

template <int N>
void expect_sane(const IkModel<N>& m, const Vec3& target, const IkResult<N>& r) {
  ASSERT_TRUE(all_finite(r.q));
  for (int j = 0; j < N; ++j) {
    EXPECT_GE(r.q[j], m.limits.lower[j]);
    EXPECT_LE(r.q[j], m.limits.upper[j]);
  }
  const Vec3 p = fk_position(m.chain, r.q);
  EXPECT_LT((p - r.reached_m).norm(), 1e-12);
  EXPECT_NEAR(r.err_m, (p - target).norm(), 1e-12);
  EXPECT_LE(r.iterations, (1 + m.options.max_restarts) * m.options.max_iterations);
}

TEST(IkSolver, SolvesFkTargetsWithinTheLimitsToTolerance) {
  const auto model = make_tsai7_model();
  auto ws = make_workspace(model);
  SplitMix64 rng(2026);
  const int n = 1000;
  int solved = 0;
  for (int k = 0; k < n; ++k) {
    const Vec3 target = random_reachable_target(rng, model);
    IkResult<7> r;
    solve(model, ws, target, nullptr, r);
    expect_sane(model, target, r);
    if (r.status == IkStatus::kConverged) {
      ++solved;
      EXPECT_LE(r.err_m, 1e-4);
    } else {
      EXPECT_EQ(r.status, IkStatus::kNotConverged);
      EXPECT_GT(r.err_m, 1e-4);
    }
  }
  // Reachable by construction: the aim is >= 99.9 %; this test allows one miss
  // in 1000 so it tracks the aim without being flaky to a tuning change.
  EXPECT_GE(solved, n - 1) << "solved " << solved << " of " << n;
}

TEST(IkSolver, StartsFromTheGivenSeedAndKeepsQ7There) {
  const auto model = make_tsai7_model();
  auto ws = make_workspace(model);
  SplitMix64 rng(5);
  const Vec<7> q_true = random_q<7>(rng, model.limits);
  const Vec3 target = fk_position(model.chain, q_true);
  Vec<7> seed = q_true;
  seed.head<6>().array() += 0.05;
  IkResult<7> r;
  ASSERT_EQ(solve(model, ws, target, &seed, r), IkStatus::kConverged);
  EXPECT_EQ(r.restarts, 0);
  EXPECT_LT(r.iterations, 10);
  EXPECT_EQ(r.q[6], seed[6]);  // column 7 of the Jacobian is zero
}

TEST(IkSolver, AnExactSeedIsOneEvaluation) {
  const auto model = make_tsai7_model();
  auto ws = make_workspace(model);
  SplitMix64 rng(6);
  const Vec<7> q = random_q<7>(rng, model.limits);
  IkResult<7> r;
  ASSERT_EQ(solve(model, ws, fk_position(model.chain, q), &q, r), IkStatus::kConverged);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_EQ(r.q, q);
}

TEST(IkSolver, OutsideTheReachSphereIsUnreachableWithTheClosestReach) {
  const auto model = make_tsai7_model();
  auto ws = make_workspace(model);
  EXPECT_NEAR(model.reach_m, 0.250 + 0.254 + std::hypot(0.197, 0.020) + 0.0015, 1e-12);
  const Vec3 dir = Vec3(0.3, -0.5, 0.4).normalized();
  const Vec3 target = 2.0 * model.reach_m * dir;
  IkResult<7> r;
  ASSERT_EQ(solve(model, ws, target, nullptr, r), IkStatus::kUnreachable);
  expect_sane(model, target, r);
  EXPECT_EQ(r.restarts, 0);
  // The closest reach is the arm stretched towards the target: within a few
  // cm of the sphere's nearest point (joint limits keep it off the sphere).
  EXPECT_LT(r.err_m, model.reach_m + 0.05);
  EXPECT_GT(r.reached_m.dot(dir), 0.6);
}

TEST(IkSolver, InsideTheSphereButBeyondTheLimitsIsNotConverged) {
  // The elbow bends one way only (q4 in [-150, 0] deg); with every joint
  // limited to a sliver near 0 the end point cannot leave a small patch.
  auto lim = tsai7_limits();
  lim.lower = Vec<7>::Constant(-0.01);
  lim.upper = Vec<7>::Constant(0.01);
  IkOptions o;
  o.max_restarts = 2;
  const auto model = make_model<7>(to_axis_chain(tsai7_dh()), lim, o);
  auto ws = make_workspace(model);
  const Vec3 target(0.3, 0.0, 0.0);
  IkResult<7> r;
  ASSERT_EQ(solve(model, ws, target, nullptr, r), IkStatus::kNotConverged);
  expect_sane(model, target, r);
  EXPECT_EQ(r.restarts, 2);
  EXPECT_GT(r.err_m, 0.1);
}

TEST(IkSolver, NonFiniteInputIsInvalidAndLeavesQAlone) {
  const auto model = make_tsai7_model();
  auto ws = make_workspace(model);
  IkResult<7> r;
  r.q = Vec<7>::Constant(0.125);
  r.reached_m = Vec3(1, 2, 3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const Vec3& t : {Vec3(nan, 0, 0), Vec3(0, inf, 0), Vec3(0, 0, -inf)}) {
    EXPECT_EQ(solve(model, ws, t, nullptr, r), IkStatus::kInvalidInput);
    EXPECT_EQ(r.q, Vec<7>::Constant(0.125));
    EXPECT_EQ(r.reached_m, Vec3(1, 2, 3));
    EXPECT_TRUE(std::isinf(r.err_m));
    EXPECT_EQ(r.iterations, 0);
  }
  Vec<7> bad_seed = Vec<7>::Zero();
  bad_seed[3] = nan;
  EXPECT_EQ(solve(model, ws, Vec3(0.3, 0.0, 0.0), &bad_seed, r), IkStatus::kInvalidInput);
  EXPECT_EQ(r.q, Vec<7>::Constant(0.125));
}

TEST(IkSolver, IsDeterministic) {
  const auto model = make_tsai7_model();
  auto ws = make_workspace(model);
  SplitMix64 rng(77);
  for (int k = 0; k < 50; ++k) {
    const Vec3 t = random_reachable_target(rng, model);
    IkResult<7> a, b;
    solve(model, ws, t, nullptr, a);
    solve(model, ws, Vec3(0.1, 0.2, 0.3), nullptr, b);  // something in between
    solve(model, ws, t, nullptr, b);
    EXPECT_EQ(a.q, b.q);
    EXPECT_EQ(a.iterations, b.iterations);
  }
}

TEST(IkSolver, TheIterationCapBoundsTheWork) {
  IkOptions o;
  o.max_iterations = 3;
  o.max_restarts = 1;
  const auto model = make_tsai7_model(SeedKind::kNone, o);
  auto ws = make_workspace(model);
  SplitMix64 rng(3);
  for (int k = 0; k < 100; ++k) {
    const Vec3 t = random_reachable_target(rng, model);
    IkResult<7> r;
    solve(model, ws, t, nullptr, r);
    EXPECT_LE(r.iterations, 6);
    EXPECT_LE(r.restarts, 1);
    expect_sane(model, t, r);
  }
}

TEST(IkSolver, TwoLinkPlanarArm) {
  const auto model = make_twolink_model();
  auto ws = make_workspace(model);
  SplitMix64 rng(4);
  for (int k = 0; k < 300; ++k) {
    const Vec3 t = random_reachable_target(rng, model);
    IkResult<2> r;
    ASSERT_EQ(solve(model, ws, t, nullptr, r), IkStatus::kConverged) << t.transpose();
    expect_sane(model, t, r);
  }
  IkResult<2> r;
  EXPECT_EQ(solve(model, ws, Vec3(2.5, 0.0, 0.0), nullptr, r), IkStatus::kUnreachable);
  EXPECT_NEAR(r.err_m, 0.5, 1e-3);  // stretched out along +x
  EXPECT_EQ(solve(model, ws, Vec3(1.0, 0.5, 0.2), nullptr, r), IkStatus::kNotConverged);  // off the plane
  EXPECT_NEAR(r.err_m, 0.2, 1e-4);
}

TEST(IkSolver, SetUpRejectsBadModels) {
  auto lim = tsai7_limits();
  lim.lower[2] = lim.upper[2];
  EXPECT_THROW(make_model<7>(to_axis_chain(tsai7_dh()), lim), std::invalid_argument);
  IkOptions o;
  o.tolerance_m = 0.0;
  EXPECT_THROW(make_tsai7_model(SeedKind::kNone, o), std::invalid_argument);
  auto chain = to_axis_chain(tsai7_dh());
  chain.rows[4].axis.setZero();
  EXPECT_THROW(make_model<7>(chain, tsai7_limits()), std::invalid_argument);
}

TEST(IkSolver, SeedNetWhenThisBuildHasOne) {
  const auto model = make_tsai7_model(SeedKind::kNetF32);
  if (model.seed_net == nullptr)
    GTEST_SKIP() << "no tsai7 seed net in this build (firmware/models/tsai7_ik_f32.h not committed yet)";
  auto ws = make_workspace(model);
  SplitMix64 rng(99);
  int solved = 0;
  for (int k = 0; k < 500; ++k) {
    const Vec3 t = random_reachable_target(rng, model);
    IkResult<7> r;
    solved += solve(model, ws, t, nullptr, r) == IkStatus::kConverged;
    EXPECT_TRUE(r.net_seeded);
    expect_sane(model, t, r);
  }
  EXPECT_GE(solved, 499);
}

TEST(IkSolver, StatusNames) {
  EXPECT_STREQ(to_string(IkStatus::kConverged), "converged");
  EXPECT_STREQ(to_string(IkStatus::kNotConverged), "not_converged");
  EXPECT_STREQ(to_string(IkStatus::kUnreachable), "unreachable");
  EXPECT_STREQ(to_string(IkStatus::kInvalidInput), "invalid_input");
  SeedKind k{};
  EXPECT_TRUE(parse_seed_kind("net-s8", k));
  EXPECT_EQ(k, SeedKind::kNetS8);
  EXPECT_FALSE(parse_seed_kind("nets", k));
}

}  // namespace
}  // namespace armloop::ik
