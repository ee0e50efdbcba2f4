// Construction of SinesTrajectory<N> (set-up: allocates, throws). The
// core library instantiates N = 2; include this for other N.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>

#include "armloop/core/impl/sines_trajectory_sample.hpp"
#include "armloop/core/splitmix64.hpp"
#include "armloop/core/trajectory.hpp"

namespace armloop {

namespace detail {

inline void check_sines_spec(const SinesSpec& spec, int joints) {
  const auto fail = [&](const std::string& what) {
    throw std::invalid_argument("sines:" + std::to_string(spec.seed) + ": " + what);
  };
  if (spec.terms < 1) fail("terms must be >= 1, got " + std::to_string(spec.terms));
  if (!(std::isfinite(spec.min_freq_hz) && std::isfinite(spec.max_freq_hz) &&
        spec.min_freq_hz > 0.0 && spec.min_freq_hz <= spec.max_freq_hz)) {
    fail("frequencies must satisfy 0 < min_freq_hz <= max_freq_hz, got [" +
         std::to_string(spec.min_freq_hz) + ", " + std::to_string(spec.max_freq_hz) + "]");
  }
  for (int j = 0; j < joints; ++j) {
    const double a = spec.amplitude_rad[j];
    if (!(std::isfinite(a) && a >= 0.0)) {
      fail("amplitude_rad[" + std::to_string(j) + "] must be finite and >= 0, got " +
           std::to_string(a));
    }
  }
  if (!(std::isfinite(spec.ramp_s) && spec.ramp_s > 0.0)) {
    fail("ramp_s must be finite and > 0, got " + std::to_string(spec.ramp_s));
  }
}

}  // namespace detail

template <int N>
SinesTrajectory<N>::SinesTrajectory(const SinesSpec& spec, const Vec<N>& anchor)
    : anchor_(anchor), ramp_s_(spec.ramp_s), terms_(N), name_("sines:" + std::to_string(spec.seed)) {
  detail::check_sines_spec(spec, N);
  if (!all_finite(anchor)) throw std::invalid_argument(name_ + ": anchor is not finite");
  SplitMix64 rng(spec.seed);
  for (int j = 0; j < N; ++j) {
    std::vector<Term>& joint_terms = terms_[j];
    joint_terms.resize(spec.terms);
    double weight_sum = 0.0, offset = 0.0;  // sum u_k, sum u_k sin phi_k
    for (Term& term : joint_terms) {
      term.omega = 2.0 * kPi * rng.next_in(spec.min_freq_hz, spec.max_freq_hz);
      term.phase = rng.next_in(0.0, 2.0 * kPi);
      term.amplitude = rng.next_in(0.5, 1.0);
      term.sin_phase = std::sin(term.phase);
      weight_sum += term.amplitude;
      offset += term.amplitude * term.sin_phase;
    }
    // |sum u_k (sin(omega_k t + phi_k) - sin phi_k)| <= weight_sum + |offset|,
    // with equality approached over time for incommensurate frequencies.
    const double scale = spec.amplitude_rad[j] / (weight_sum + std::fabs(offset));
    for (Term& term : joint_terms) term.amplitude *= scale;
  }
}

}  // namespace armloop
