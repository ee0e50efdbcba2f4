// TwoLinkModel against first principles: the kinetic and potential energy
// of the arm written out here from the link geometry, not from a1..a6.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>

#include "armloop/core/twolink_model.hpp"

namespace armloop {
namespace {

const TwoLinkParams kArm = TwoLinkParams::slotine_li();

// Centre-of-mass positions in the vertical plane (x right, y up): link 1 at
// lc1 along its axis, body e at lce from joint 2, delta_e below link 2's axis.
Vec2 com1(const Vec2& q) { return kArm.lc1 * Vec2(std::cos(q(0)), std::sin(q(0))); }
Vec2 com_e(const Vec2& q) {
  const double angle = q(0) + q(1) - kArm.delta_e;
  return kArm.l1 * Vec2(std::cos(q(0)), std::sin(q(0))) +
         kArm.lce * Vec2(std::cos(angle), std::sin(angle));
}

// The time derivative of a point at distance r along a link at angle a.
Vec2 tangent(double r, double a, double da) { return r * da * Vec2(-std::sin(a), std::cos(a)); }

double kinetic_energy(const Vec2& q, const Vec2& dq) {
  const Vec2 v1 = tangent(kArm.lc1, q(0), dq(0));
  const Vec2 ve = tangent(kArm.l1, q(0), dq(0)) +
                  tangent(kArm.lce, q(0) + q(1) - kArm.delta_e, dq(0) + dq(1));
  return 0.5 * kArm.m1 * v1.squaredNorm() + 0.5 * kArm.I1 * dq(0) * dq(0) +
         0.5 * kArm.me * ve.squaredNorm() + 0.5 * kArm.Ie * (dq(0) + dq(1)) * (dq(0) + dq(1));
}

double potential_energy(const Vec2& q) {
  return kArm.g * (kArm.m1 * com1(q)(1) + kArm.me * com_e(q)(1));
}

const Vec2 kPoses[] = {Vec2(0.0, 0.0), Vec2(0.3, -0.7), Vec2(-1.2, 2.1), Vec2(2.5, -2.9),
                       Vec2(-0.4, 1.5707963)};
const Vec2 kRates[] = {Vec2(0.0, 1.0), Vec2(1.3, -0.4), Vec2(-2.0, 3.0)};

TEST(TwoLinkModel, MassMatrixIsSymmetricPositiveDefinite) {
  const TwoLinkModel model;
  for (double q2 = -kPi; q2 <= kPi; q2 += 0.05) {
    Mat2 M;
    model.mass_matrix(Vec2(0.7, q2), M);
    EXPECT_EQ(M(0, 1), M(1, 0));
    const Eigen::SelfAdjointEigenSolver<Mat2> eig(M);
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0) << "q2 = " << q2;
  }
}

TEST(TwoLinkModel, MassMatrixIsTheHessianOfKineticEnergy) {
  const TwoLinkModel model;
  for (const Vec2& q : kPoses) {
    Mat2 M;
    model.mass_matrix(q, M);
    // T(dq) = dq' M dq / 2, so M_ii = 2 T(e_i) and M_01 = T(e_0 + e_1) - T(e_0) - T(e_1).
    const double t0 = kinetic_energy(q, Vec2(1, 0)), t1 = kinetic_energy(q, Vec2(0, 1));
    EXPECT_NEAR(M(0, 0), 2 * t0, 1e-8);
    EXPECT_NEAR(M(1, 1), 2 * t1, 1e-8);
    EXPECT_NEAR(M(0, 1), kinetic_energy(q, Vec2(1, 1)) - t0 - t1, 1e-8);
  }
}

TEST(TwoLinkModel, MdotMinus2CIsSkewSymmetric) {
  const TwoLinkModel model;
  const double h = 1e-6;
  for (const Vec2& q : kPoses) {
    for (const Vec2& dq : kRates) {
      Mat2 M_plus, M_minus, C;
      model.mass_matrix(q + h * dq, M_plus);
      model.mass_matrix(q - h * dq, M_minus);
      model.coriolis(q, dq, C);
      const Mat2 N = (M_plus - M_minus) / (2 * h) - 2 * C;
      EXPECT_LT((N + N.transpose()).cwiseAbs().maxCoeff(), 1e-8);
    }
  }
}

// Skew symmetry does not pin C (C + any skew matrix passes); the Lagrangian
// does: C dq = Mdot dq - d/dq (dq' M dq / 2).
TEST(TwoLinkModel, CoriolisVectorMatchesTheLagrangian) {
  const TwoLinkModel model;
  const double h = 1e-5;
  for (const Vec2& q : kPoses) {
    for (const Vec2& dq : kRates) {
      Mat2 M_plus, M_minus, C;
      model.mass_matrix(q + h * dq, M_plus);
      model.mass_matrix(q - h * dq, M_minus);
      model.coriolis(q, dq, C);
      Vec2 dT_dq;
      for (int i = 0; i < 2; ++i) {
        const Vec2 step = h * Vec2::Unit(i);
        dT_dq(i) = (kinetic_energy(q + step, dq) - kinetic_energy(q - step, dq)) / (2 * h);
      }
      const Vec2 expected = (M_plus - M_minus) / (2 * h) * dq - dT_dq;
      EXPECT_LT((C * dq - expected).cwiseAbs().maxCoeff(), 1e-6);
    }
  }
}

TEST(TwoLinkModel, GravityIsTheGradientOfThePotential) {
  const TwoLinkModel model;
  const double h = 1e-6;
  for (const Vec2& q : kPoses) {
    Vec2 G;
    model.gravity(q, G);
    for (int i = 0; i < 2; ++i) {
      const Vec2 step = h * Vec2::Unit(i);
      EXPECT_NEAR(G(i), (potential_energy(q + step) - potential_energy(q - step)) / (2 * h), 1e-7);
    }
  }
}

TEST(TwoLinkModel, ForwardDynamicsInvertsInverseDynamics) {
  const TwoLinkModel model;
  for (const Vec2& q : kPoses) {
    for (const Vec2& dq : kRates) {
      const Vec2 ddq(2.0, -3.5);
      const Vec2 tau = model.inverse_dynamics(q, dq, ddq);
      EXPECT_LT((model.forward_dynamics(q, dq, tau) - ddq).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

}  // namespace
}  // namespace armloop
