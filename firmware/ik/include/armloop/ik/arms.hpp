// The arms the IK knows by name (docs/ik_firmware.md):
//   tsai7   the 7-DOF arm of Tsai et al. Table 1 (standard DH, table in mm,
//           here in m) with the project's joint limits (humanoid-arm-like,
//           the elbow q4 flexes one way).
//   twolink the planar two-link arm the control loop runs, in the x-y plane,
//           joint axes along z, q = 0 along +x; limits +-170 deg. Link 1 is
//           armloop::TwoLinkParams::l1 = 1 m; link 2 carries a lumped body,
//           not a length, so its tool point is a choice: 1 m along link 2.
#pragma once

#include <string_view>

#include "armloop/ik/kinematics.hpp"

namespace armloop::ik {

template <int N>
struct JointLimits {
  Vec<N> lower = Vec<N>::Constant(-kPi);  // rad, on q (not theta)
  Vec<N> upper = Vec<N>::Constant(kPi);   // rad
};

inline constexpr double deg(double d) noexcept { return d * kPi / 180.0; }

// Tsai Table 1: offset (deg), d (mm), a (mm), alpha (deg).
inline DhChain<7> tsai7_dh() noexcept {
  DhChain<7> c;
  const double mm = 1e-3;
  c.rows = {{{deg(-90), 0.0, 0.0, deg(-90)},
             {deg(-90), 0.0, 0.0, deg(-90)},
             {deg(0), 250 * mm, 0.0, deg(90)},
             {deg(0), 0.0, 0.0, deg(-90)},
             {deg(90), 254 * mm, 0.0, deg(90)},
             {deg(90), -20 * mm, 197 * mm, deg(90)},
             {deg(0), 1.5 * mm, 0.0, deg(0)}}};
  return c;
}

// The contract's limits (degrees on q): q1 +-170, q2 +-100, q3 +-170,
// q4 [-150, 0], q5 +-170, q6 +-90, q7 +-170.
inline JointLimits<7> tsai7_limits() noexcept {
  JointLimits<7> l;
  l.lower << deg(-170), deg(-100), deg(-170), deg(-150), deg(-170), deg(-90), deg(-170);
  l.upper << deg(170), deg(100), deg(170), deg(0), deg(170), deg(90), deg(170);
  return l;
}

// Link lengths of the control loop's two-link arm (see the top).
inline constexpr double kTwoLinkL1 = 1.0;  // m
inline constexpr double kTwoLinkL2 = 1.0;  // m

inline DhChain<2> twolink_dh() noexcept {
  DhChain<2> c;
  c.rows = {{{0.0, 0.0, kTwoLinkL1, 0.0}, {0.0, 0.0, kTwoLinkL2, 0.0}}};
  return c;
}

inline JointLimits<2> twolink_limits() noexcept {
  JointLimits<2> l;
  l.lower << deg(-170), deg(-170);
  l.upper << deg(170), deg(170);
  return l;
}

}  // namespace armloop::ik
