// Position kinematics of serial revolute arms with any number of joints N,
// in two descriptions (docs/ik_firmware.md):
//
//   DhChain<N>   standard Denavit-Hartenberg, one row per joint:
//                T_i = Rot(z, theta_i) Trans(0, 0, d_i) Trans(a_i, 0, 0) Rot(x, alpha_i),
//                theta_i = q_i + theta_offset_i; end point = origin of frame N.
//   AxisChain<N> Revez's joint axes and link offsets: at q = 0 joint i turns
//                about the unit axis u_i through the point s_i, offset_i is the
//                vector from s_i to s_{i+1} (s_{N+1} = end point), all in the
//                base frame. Turning joint i by q_i rotates everything downstream
//                (Rodrigues), so p(q) = base + R_1 (o_1 + R_2 (o_2 + ... R_N o_N)),
//                R_i = Rot(u_i, q_i).
//
// to_axis_chain() converts DH to axis form (frames at the DH offsets, q = 0).
// Every function here is real-time: noexcept, fixed-size Eigen, no allocation.
// Units: metres, radians; the position Jacobian is d(p)/d(q), m/rad, 3 x N.
#pragma once

#include <array>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "armloop/core/types.hpp"

namespace armloop::ik {

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Mat3 = Eigen::Matrix<double, 3, 3>;
template <int N>
using Jacobian = Eigen::Matrix<double, 3, N>;

struct DhRow {
  double theta_offset = 0.0;  // rad, added to q_i
  double d = 0.0;             // m, along z_{i-1}
  double a = 0.0;             // m, along x_i
  double alpha = 0.0;         // rad, about x_i
};

template <int N>
struct DhChain {
  std::array<DhRow, N> rows{};
};

struct AxisRow {
  Vec3 axis = Vec3::UnitZ();   // unit, base frame at q = 0
  Vec3 offset = Vec3::Zero();  // m, s_i -> s_{i+1} at q = 0, base frame
};

template <int N>
struct AxisChain {
  Vec3 base = Vec3::Zero();  // m, s_1: a point on joint 1's axis
  std::array<AxisRow, N> rows{};
};

// Rodrigues: rotation by angle about a unit axis,
// R = cos(a) I + sin(a) [u]x + (1 - cos(a)) u u^T. Real-time.
inline Mat3 rodrigues(const Vec3& unit_axis, double angle) noexcept {
  const double c = std::cos(angle), s = std::sin(angle), v = 1.0 - c;
  const double x = unit_axis.x(), y = unit_axis.y(), z = unit_axis.z();
  Mat3 r;
  r << c + x * x * v, x * y * v - z * s, x * z * v + y * s,
       y * x * v + z * s, c + y * y * v, y * z * v - x * s,
       z * x * v - y * s, z * y * v + x * s, c + z * z * v;
  return r;
}

// Rotation and translation of one DH row at joint angle q. Real-time.
inline void dh_transform(const DhRow& row, double q, Mat3& r, Vec3& t) noexcept {
  const double th = q + row.theta_offset;
  const double ct = std::cos(th), st = std::sin(th);
  const double ca = std::cos(row.alpha), sa = std::sin(row.alpha);
  r << ct, -st * ca, st * sa,
       st, ct * ca, -ct * sa,
       0.0, sa, ca;
  t << row.a * ct, row.a * st, row.d;
}

// End point of a DH chain. Real-time.
template <int N>
Vec3 fk_position(const DhChain<N>& chain, const Vec<N>& q) noexcept {
  Mat3 r = Mat3::Identity(), ri;
  Vec3 p = Vec3::Zero(), ti;
  for (int i = 0; i < N; ++i) {
    dh_transform(chain.rows[i], q[i], ri, ti);
    p += r * ti;
    r = r * ri;
  }
  return p;
}

// End point and position Jacobian of a DH chain: column i is
// z_{i-1} x (p - o_{i-1}), the frame before joint i. Real-time.
template <int N>
void fk_jacobian(const DhChain<N>& chain, const Vec<N>& q, Vec3& p, Jacobian<N>& jac) noexcept {
  std::array<Vec3, N> z, o;
  Mat3 r = Mat3::Identity(), ri;
  Vec3 pos = Vec3::Zero(), ti;
  for (int i = 0; i < N; ++i) {
    z[i] = r.col(2);
    o[i] = pos;
    dh_transform(chain.rows[i], q[i], ri, ti);
    pos += r * ti;
    r = r * ri;
  }
  for (int i = 0; i < N; ++i) jac.col(i) = z[i].cross(pos - o[i]);
  p = pos;
}

// End point of an axis chain. Real-time.
template <int N>
Vec3 fk_position(const AxisChain<N>& chain, const Vec<N>& q) noexcept {
  Mat3 r = Mat3::Identity();
  Vec3 p = chain.base;
  for (int i = 0; i < N; ++i) {
    r = r * rodrigues(chain.rows[i].axis, q[i]);
    p += r * chain.rows[i].offset;
  }
  return p;
}

// The pose q of an axis chain as its derivatives need it: the joint axes
// w_i = R_1..R_{i-1} u_i and joint i's current axis point s_i; returns the
// end point. Shared by fk_jacobian and cartesian::bias_acceleration.
// Real-time.
template <int N>
Vec3 axis_frames(const AxisChain<N>& chain, const Vec<N>& q, std::array<Vec3, N>& w,
                 std::array<Vec3, N>& s) noexcept {
  Mat3 r = Mat3::Identity();
  Vec3 pos = chain.base;
  for (int i = 0; i < N; ++i) {
    w[i] = r * chain.rows[i].axis;
    s[i] = pos;
    r = r * rodrigues(chain.rows[i].axis, q[i]);
    pos += r * chain.rows[i].offset;
  }
  return pos;
}

// End point and position Jacobian of an axis chain: column i is
// w_i x (p - s_i) (axis_frames). Real-time.
template <int N>
void fk_jacobian(const AxisChain<N>& chain, const Vec<N>& q, Vec3& p, Jacobian<N>& jac) noexcept {
  std::array<Vec3, N> w, s;
  const Vec3 pos = axis_frames<N>(chain, q, w, s);
  for (int i = 0; i < N; ++i) jac.col(i) = w[i].cross(pos - s[i]);
  p = pos;
}

// DH -> axis form: evaluate the DH frames at q = 0; joint i's axis is
// z_{i-1}, its point o_{i-1}, its offset o_i - o_{i-1}. Exact (the DH
// offsets are folded into the zero configuration). Set-up or real-time.
template <int N>
AxisChain<N> to_axis_chain(const DhChain<N>& dh) noexcept {
  AxisChain<N> out;
  Mat3 r = Mat3::Identity(), ri;
  Vec3 pos = Vec3::Zero(), ti;
  out.base = pos;
  for (int i = 0; i < N; ++i) {
    out.rows[i].axis = r.col(2);
    dh_transform(dh.rows[i], 0.0, ri, ti);
    const Vec3 next = pos + r * ti;
    out.rows[i].offset = next - pos;
    pos = next;
    r = r * ri;
  }
  return out;
}

// Upper bound of the distance from s_1 (the base point) the end point can
// reach: the sum of the offsets' lengths (triangle inequality), used to call
// a target unreachable before solving. Axes and limits can only shrink it.
template <int N>
double reach_radius(const AxisChain<N>& chain) noexcept {
  double sum = 0.0;
  for (const auto& row : chain.rows) sum += row.offset.norm();
  return sum;
}

}  // namespace armloop::ik
