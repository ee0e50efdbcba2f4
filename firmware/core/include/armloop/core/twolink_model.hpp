// Rigid-body dynamics of the planar two-link arm of Patel et al. (eq. 29),
// after Slotine & Li: link 1 (m1, I1, lc1, l1) and a second link with its
// load lumped into one body "e" (me, Ie, lce) whose centre of mass sits at
// angle -delta_e from the link-2 axis. The arm moves in a vertical plane;
// q1 is measured from the horizontal, q2 relative to link 1.
//
//   M(q) qdd + C(q, qd) qd + G(q) = tau          (no friction: nominal model)
//
//   M11 = a1 + 2 a3 cos q2 + 2 a4 sin q2    M12 = M21 = a2 + a3 cos q2 + a4 sin q2
//   M22 = a2                                h = a3 sin q2 - a4 cos q2
//   C = [ -h qd2   -h (qd1 + qd2) ;  h qd1   0 ]
//   G1 = a5 cos q1 + a6 cos(q1 + q2 - delta_e),   G2 = a6 cos(q1 + q2 - delta_e)
//
// with a1 = I1 + m1 lc1^2 + Ie + me lce^2 + me l1^2, a2 = Ie + me lce^2,
// a3 = me l1 lce cos delta_e, a4 = me l1 lce sin delta_e,
// a5 = (m1 lc1 + me l1) g, a6 = me lce g.
//
// M and C are the paper's. Its gravity term writes g2 = a6 cos(q1 + q2) with
// a6 = me lce g / cos(pi/6), which is not the gravity torque of a centre of
// mass offset by delta_e; we use the exact one above, which is what the ODE
// arm (sim/) physically has. The paper's viscous terms v1, v2 are left out:
// friction is the unknown part the controller must reject.
#pragma once

#include <cmath>

#include "armloop/core/types.hpp"

namespace armloop {

struct TwoLinkParams {
  double m1 = 1.0;          // kg, link 1
  double l1 = 1.0;          // m, joint 1 to joint 2
  double me = 2.0;          // kg, link 2 with its load
  double delta_e = 30.0 * kPi / 180.0;  // rad, angle of the e-body COM below the link-2 axis
  double I1 = 0.12;         // kg m^2, link 1 about its COM
  double lc1 = 0.5;         // m, joint 1 to link-1 COM
  double Ie = 0.25;         // kg m^2, body e about its COM
  double lce = 0.6;         // m, joint 2 to body-e COM
  double g = 9.81;          // m/s^2

  // The Slotine-Li values the paper uses.
  static TwoLinkParams slotine_li() { return TwoLinkParams{}; }
};

// Lumped parameters a1..a6 of eq. (29), computed once from TwoLinkParams.
struct TwoLinkModel {
  static constexpr int kJoints = 2;

  explicit TwoLinkModel(const TwoLinkParams& p = TwoLinkParams::slotine_li())
      : params(p),
        a1(p.I1 + p.m1 * p.lc1 * p.lc1 + p.Ie + p.me * p.lce * p.lce + p.me * p.l1 * p.l1),
        a2(p.Ie + p.me * p.lce * p.lce),
        a3(p.me * p.l1 * p.lce * std::cos(p.delta_e)),
        a4(p.me * p.l1 * p.lce * std::sin(p.delta_e)),
        a5((p.m1 * p.lc1 + p.me * p.l1) * p.g),
        a6(p.me * p.lce * p.g) {}

  TwoLinkParams params;
  double a1, a2, a3, a4, a5, a6;

  void mass_matrix(const Vec2& q, Mat2& M) const noexcept {
    const double c2 = std::cos(q(1)), s2 = std::sin(q(1));
    M(0, 0) = a1 + 2.0 * a3 * c2 + 2.0 * a4 * s2;
    M(0, 1) = a2 + a3 * c2 + a4 * s2;
    M(1, 0) = M(0, 1);
    M(1, 1) = a2;
  }

  void coriolis(const Vec2& q, const Vec2& dq, Mat2& C) const noexcept {
    const double h = a3 * std::sin(q(1)) - a4 * std::cos(q(1));
    C(0, 0) = -h * dq(1);
    C(0, 1) = -h * (dq(0) + dq(1));
    C(1, 0) = h * dq(0);
    C(1, 1) = 0.0;
  }

  void gravity(const Vec2& q, Vec2& G) const noexcept {
    const double ce = std::cos(q(0) + q(1) - params.delta_e);
    G(0) = a5 * std::cos(q(0)) + a6 * ce;
    G(1) = a6 * ce;
  }

  // All three at once, the form the controllers use.
  void compute(const Vec2& q, const Vec2& dq, Mat2& M, Mat2& C, Vec2& G) const noexcept {
    mass_matrix(q, M);
    coriolis(q, dq, C);
    gravity(q, G);
  }

  // tau = M qdd + C qd + G
  Vec2 inverse_dynamics(const Vec2& q, const Vec2& dq, const Vec2& ddq) const noexcept {
    Mat2 M, C;
    Vec2 G;
    compute(q, dq, M, C, G);
    return M * ddq + C * dq + G;
  }

  // qdd = M^-1 (tau - C qd - G); M is 2x2 SPD, solved in closed form.
  Vec2 forward_dynamics(const Vec2& q, const Vec2& dq, const Vec2& tau) const noexcept {
    Mat2 M, C;
    Vec2 G;
    compute(q, dq, M, C, G);
    const Vec2 rhs = tau - C * dq - G;
    const double det = M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0);
    Vec2 ddq;
    ddq(0) = (M(1, 1) * rhs(0) - M(0, 1) * rhs(1)) / det;
    ddq(1) = (-M(1, 0) * rhs(0) + M(0, 0) * rhs(1)) / det;
    return ddq;
  }
};

}  // namespace armloop
