// SinesTrajectory<N>::sample and duration: the part the tick calls.
// <cmath> and Eigen only.
#pragma once

#include <cmath>

#include "armloop/core/quintic.hpp"
#include "armloop/core/trajectory.hpp"

namespace armloop {

// Real-time: noexcept, no allocation (reads the terms built at set-up).
template <int N>
void SinesTrajectory<N>::sample(double t, Reference<N>& out) const noexcept {
  const Smoothstep fade = quintic_smoothstep(t, ramp_s_);
  for (int j = 0; j < N; ++j) {
    // f = sum a (sin(omega t + phi) - sin phi) and its time derivatives.
    double f = 0.0, df = 0.0, ddf = 0.0;
    for (const Term& term : terms_[j]) {
      const double angle = term.omega * t + term.phase;
      const double sin_angle = std::sin(angle), cos_angle = std::cos(angle);
      f += term.amplitude * (sin_angle - term.sin_phase);
      df += term.amplitude * term.omega * cos_angle;
      ddf -= term.amplitude * term.omega * term.omega * sin_angle;
    }
    out.q(j) = anchor_(j) + fade.w * f;
    out.dq(j) = fade.dw * f + fade.w * df;
    out.ddq(j) = fade.ddw * f + 2.0 * fade.dw * df + fade.w * ddf;
  }
}

template <int N>
double SinesTrajectory<N>::duration() const noexcept {
  return HUGE_VAL;
}

}  // namespace armloop
