// The two arm descriptions agree, and the analytic position Jacobian is the
// derivative of the position (central differences), for the 7-DOF arm, the
// planar two-link arm and a random 5-joint arm given only in axis form.
#include <gtest/gtest.h>

#include "armloop/core/splitmix64.hpp"
#include "armloop/ik/arms.hpp"
#include "armloop/ik/kinematics.hpp"
#include "ik_test_support.hpp"

namespace armloop::ik {
namespace {

using test::random_q;

template <int N, typename Chain>
Jacobian<N> numeric_jacobian(const Chain& chain, const Vec<N>& q) {
  const double h = 1e-6;
  Jacobian<N> jac;
  for (int j = 0; j < N; ++j) {
    Vec<N> a = q, b = q;
    a[j] += h;
    b[j] -= h;
    jac.col(j) = (fk_position(chain, a) - fk_position(chain, b)) / (2 * h);
  }
  return jac;
}

TEST(IkKinematics, Tsai7ZeroPoseMatchesTable1ByHand) {
  // q = 0: theta = offsets; worked by hand from Table 1 (mm): the arm hangs
  // along -y with the 197 mm link along -y too and the -20 mm d6 along -z.
  const Vec3 p = fk_position(tsai7_dh(), Vec<7>::Zero().eval());
  EXPECT_NEAR(p.x(), -0.0015, 1e-12);
  EXPECT_NEAR(p.y(), -0.701, 1e-12);
  EXPECT_NEAR(p.z(), -0.020, 1e-12);
}

TEST(IkKinematics, DhAndAxisFormGiveTheSamePositions) {
  const auto dh = tsai7_dh();
  const auto axis = to_axis_chain(dh);
  SplitMix64 rng(7);
  for (int k = 0; k < 2000; ++k) {
    const Vec<7> q = random_q<7>(rng, tsai7_limits());
    const Vec3 a = fk_position(dh, q), b = fk_position(axis, q);
    ASSERT_LT((a - b).cwiseAbs().maxCoeff(), 1e-12) << "q = " << q.transpose();
  }
}

TEST(IkKinematics, DhAndAxisFormGiveTheSameJacobians) {
  const auto dh = tsai7_dh();
  const auto axis = to_axis_chain(dh);
  SplitMix64 rng(8);
  for (int k = 0; k < 500; ++k) {
    const Vec<7> q = random_q<7>(rng, tsai7_limits());
    Vec3 pa, pb;
    Jacobian<7> ja, jb;
    fk_jacobian(dh, q, pa, ja);
    fk_jacobian(axis, q, pb, jb);
    ASSERT_LT((ja - jb).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_LT((pa - fk_position(dh, q)).norm(), 1e-15);
  }
}

TEST(IkKinematics, AnalyticJacobianMatchesCentralDifferences) {
  const auto dh = tsai7_dh();
  const auto axis = to_axis_chain(dh);
  SplitMix64 rng(9);
  for (int k = 0; k < 300; ++k) {
    const Vec<7> q = random_q<7>(rng, tsai7_limits());
    Vec3 p;
    Jacobian<7> ja, jb;
    fk_jacobian(dh, q, p, ja);
    fk_jacobian(axis, q, p, jb);
    const Jacobian<7> jn = numeric_jacobian<7>(dh, q);
    ASSERT_LT((ja - jn).cwiseAbs().maxCoeff(), 1e-8);
    ASSERT_LT((jb - jn).cwiseAbs().maxCoeff(), 1e-8);
  }
}

TEST(IkKinematics, Joint7DoesNotMoveTheEndPoint) {
  Vec3 p;
  Jacobian<7> jac;
  SplitMix64 rng(10);
  const Vec<7> q = random_q<7>(rng, tsai7_limits());
  fk_jacobian(tsai7_dh(), q, p, jac);
  EXPECT_LT(jac.col(6).norm(), 1e-15);
}

TEST(IkKinematics, TwoLinkIsThePlanarArm) {
  const auto dh = twolink_dh();
  const auto axis = to_axis_chain(dh);
  SplitMix64 rng(11);
  for (int k = 0; k < 200; ++k) {
    const Vec<2> q = random_q<2>(rng, twolink_limits());
    const Vec3 expected(kTwoLinkL1 * std::cos(q[0]) + kTwoLinkL2 * std::cos(q[0] + q[1]),
                        kTwoLinkL1 * std::sin(q[0]) + kTwoLinkL2 * std::sin(q[0] + q[1]), 0.0);
    ASSERT_LT((fk_position(dh, q) - expected).norm(), 1e-12);
    ASSERT_LT((fk_position(axis, q) - expected).norm(), 1e-12);
    Vec3 p;
    Jacobian<2> jac;
    fk_jacobian(axis, q, p, jac);
    ASSERT_LT((jac - numeric_jacobian<2>(axis, q)).cwiseAbs().maxCoeff(), 1e-8);
  }
}

TEST(IkKinematics, AxisFormOfAnyJointCountHasTheRightJacobian) {
  // Revez: an arm is just axes and link offsets; no DH needed. The axes are
  // normalised here as the solver's make_model would.
  SplitMix64 rng(12);
  AxisChain<5> chain;
  chain.base = Vec3(0.1, -0.2, 0.3);
  for (auto& row : chain.rows) {
    row.axis = Vec3(rng.next_in(-1, 1), rng.next_in(-1, 1), rng.next_in(-1, 1)).normalized();
    row.offset = Vec3(rng.next_in(-0.3, 0.3), rng.next_in(-0.3, 0.3), rng.next_in(-0.3, 0.3));
  }
  JointLimits<5> lim;
  for (int k = 0; k < 200; ++k) {
    const Vec<5> q = random_q<5>(rng, lim);
    Vec3 p;
    Jacobian<5> jac;
    fk_jacobian(chain, q, p, jac);
    ASSERT_LT((jac - numeric_jacobian<5>(chain, q)).cwiseAbs().maxCoeff(), 1e-8);
    ASSERT_LE((p - chain.base).norm(), reach_radius(chain) + 1e-12);
  }
}

TEST(IkKinematics, RodriguesIsARotationAboutTheAxis) {
  const Vec3 u = Vec3(1, 2, -0.5).normalized();
  const Mat3 r = rodrigues(u, 0.7);
  EXPECT_LT((r * r.transpose() - Mat3::Identity()).norm(), 1e-15);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-15);
  EXPECT_LT((r * u - u).norm(), 1e-15);
  const Mat3 expected = Eigen::AngleAxisd(0.7, u).toRotationMatrix();
  EXPECT_LT((r - expected).norm(), 1e-15);
}

}  // namespace
}  // namespace armloop::ik
