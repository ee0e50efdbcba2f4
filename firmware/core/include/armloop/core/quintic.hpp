// Quintic polynomials shared by the trajectories: the C2 smoothstep that
// fades the built-in family in from rest, and the quintic Hermite segment
// that interpolates CSV knots matching q, qd and qdd at both ends.
//
// Real-time: noexcept, allocation-free, <cmath>-free arithmetic only.
#pragma once

#include "armloop/core/types.hpp"

namespace armloop {

// w(s) = 10 s^3 - 15 s^4 + 6 s^5 on s = t / ramp in [0, 1], and its time
// derivatives; w = 1 and both derivatives vanish for t >= ramp, and all
// three vanish at t = 0.
struct Smoothstep {
  double w, dw, ddw;  // 1, 1/s, 1/s^2
};

inline Smoothstep quintic_smoothstep(double t, double ramp) noexcept {
  if (t >= ramp) return {1.0, 0.0, 0.0};
  if (t <= 0.0) return {0.0, 0.0, 0.0};
  const double s = t / ramp;
  const double s2 = s * s;
  return {s2 * s * (10.0 + s * (-15.0 + 6.0 * s)),
          s2 * (30.0 + s * (-60.0 + 30.0 * s)) / ramp,
          s * (60.0 + s * (-180.0 + 120.0 * s)) / (ramp * ramp)};
}

// The quintic p on [t0, t0 + h] with p, p', p'' equal to (q0, v0, a0) at t0
// and (q1, v1, a1) at t0 + h, evaluated at t0 + tau. Coefficients in the
// normalised time s = tau / h; out holds p, p', p''.
template <int N>
inline void quintic_hermite(const Vec<N>& q0, const Vec<N>& v0, const Vec<N>& a0,
                            const Vec<N>& q1, const Vec<N>& v1, const Vec<N>& a1, double h,
                            double tau, Vec<N>& q, Vec<N>& v, Vec<N>& a) noexcept {
  const double s = tau / h;
  const double h2 = h * h;
  const Vec<N> dq = q1 - q0;
  const Vec<N> hv0 = h * v0, hv1 = h * v1;
  const Vec<N> h2a0 = h2 * a0, h2a1 = h2 * a1;
  // p(s) = c0 + c1 s + c2 s^2 + c3 s^3 + c4 s^4 + c5 s^5
  const Vec<N> c2 = 0.5 * h2a0;
  const Vec<N> c3 = 10.0 * dq - 6.0 * hv0 - 4.0 * hv1 - 1.5 * h2a0 + 0.5 * h2a1;
  const Vec<N> c4 = -15.0 * dq + 8.0 * hv0 + 7.0 * hv1 + 1.5 * h2a0 - h2a1;
  const Vec<N> c5 = 6.0 * dq - 3.0 * hv0 - 3.0 * hv1 - 0.5 * h2a0 + 0.5 * h2a1;
  // Written so that s = 0 returns the knot bit for bit (h v0 / h may not be v0).
  q = q0 + s * (hv0 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
  v = v0 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5))) / h;
  a = a0 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5)) / h2;
}

}  // namespace armloop
