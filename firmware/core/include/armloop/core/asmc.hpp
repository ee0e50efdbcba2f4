// Adaptive sliding mode control of Patel et al. eq. (10)-(12), for N joints
// fixed at compile time.
//
//   e   = q - q_d,  e' = qd - qd_d                                   (12)
//   S   = e' + 2 Lambda e + Lambda^2 int(e)                          (11)
//   qd_r  = qd_d  - 2 Lambda e  - Lambda^2 int(e)    (so that S = qd - qd_r)
//   qdd_r = qdd_d - 2 Lambda e' - Lambda^2 e
//   tau = M^(q) qdd_r + C^(q, qd) qd_r + G^(q)  -  K S - Gamma int(S)  (10)
//         \_____________ tau_model ________/    \____ tau_pi ____/
//
// The sliding part (S, qd_r, qdd_r, tau_pi) is separate from the model part
// so a learned tau_NN can replace tau_model (eq. 15) with the same sliding
// code. Integrals are rectangle rules over the loop period and are state of
// the controller (AsmcState), reset on every mode or controller change.
//
// Real-time rules: everything here is noexcept, allocation-free and
// branch-light; no I/O, no OS calls.
#pragma once

#include "armloop/core/types.hpp"

namespace armloop {

template <int N>
struct AsmcGains {
  Vec<N> K;        // N m s/rad, proportional gain on S
  Vec<N> Gamma;    // N m/rad, integral gain on S
  Vec<N> Lambda;   // 1/s, sliding-surface bandwidth
  // Anti-windup: |Gamma int(S)| is clamped to this (N m) per joint. Set it
  // to the torque limit: beyond it the integral can only wind up.
  Vec<N> integral_torque_limit;
};

// The paper's gains for the two-link arm: K = diag(400, 200),
// Gamma = diag(20000, 10000), Lambda = 50.
inline AsmcGains<2> paper_asmc_gains(const Vec2& torque_limit) {
  AsmcGains<2> g;
  g.K << 400.0, 200.0;
  g.Gamma << 20000.0, 10000.0;
  g.Lambda << 50.0, 50.0;
  g.integral_torque_limit = torque_limit;
  return g;
}

template <int N>
struct AsmcState {
  Vec<N> int_e = Vec<N>::Zero();  // rad s
  Vec<N> int_S = Vec<N>::Zero();  // rad
  void reset() noexcept {
    int_e.setZero();
    int_S.setZero();
  }
};

template <int N>
struct Reference {
  Vec<N> q = Vec<N>::Zero();    // rad
  Vec<N> dq = Vec<N>::Zero();   // rad/s
  Vec<N> ddq = Vec<N>::Zero();  // rad/s^2
};

template <int N>
struct SlidingTerms {
  Vec<N> e = Vec<N>::Zero();       // rad
  Vec<N> de = Vec<N>::Zero();      // rad/s
  Vec<N> S = Vec<N>::Zero();       // rad/s
  Vec<N> dq_r = Vec<N>::Zero();    // rad/s
  Vec<N> ddq_r = Vec<N>::Zero();   // rad/s^2
  Vec<N> tau_pi = Vec<N>::Zero();  // N m, -K S - Gamma int(S)
};

// Advances the integrals by one period dt and evaluates the sliding terms.
template <int N>
inline void sliding_step(const AsmcGains<N>& gains, double dt, AsmcState<N>& state,
                         const Vec<N>& q, const Vec<N>& dq, const Reference<N>& ref,
                         SlidingTerms<N>& out) noexcept {
  out.e = q - ref.q;
  out.de = dq - ref.dq;
  state.int_e += out.e * dt;
  const Vec<N> lambda_sq = gains.Lambda.cwiseProduct(gains.Lambda);
  out.dq_r = ref.dq - 2.0 * gains.Lambda.cwiseProduct(out.e) - lambda_sq.cwiseProduct(state.int_e);
  out.ddq_r = ref.ddq - 2.0 * gains.Lambda.cwiseProduct(out.de) - lambda_sq.cwiseProduct(out.e);
  out.S = dq - out.dq_r;
  state.int_S += out.S * dt;
  // Clamp the integral so that |Gamma int(S)| stays within the limit.
  for (int i = 0; i < N; ++i) {
    const double bound = gains.integral_torque_limit(i) / gains.Gamma(i);
    if (state.int_S(i) > bound) state.int_S(i) = bound;
    if (state.int_S(i) < -bound) state.int_S(i) = -bound;
  }
  out.tau_pi = -gains.K.cwiseProduct(out.S) - gains.Gamma.cwiseProduct(state.int_S);
}

// tau_model = M(q) qdd_r + C(q, qd) qd_r + G(q) for any Model with
// compute(q, dq, M, C, G) on fixed-size types (e.g. TwoLinkModel).
template <int N, class Model>
inline Vec<N> model_torque(const Model& model, const Vec<N>& q, const Vec<N>& dq,
                           const Vec<N>& dq_r, const Vec<N>& ddq_r) noexcept {
  Mat<N> M, C;
  Vec<N> G;
  model.compute(q, dq, M, C, G);
  return M * ddq_r + C * dq_r + G;
}

template <int N>
struct AsmcOutput {
  SlidingTerms<N> sliding;
  Vec<N> tau_model = Vec<N>::Zero();  // N m
  Vec<N> tau = Vec<N>::Zero();        // N m, before saturation
};

// Model-based ASMC, eq. (10).
template <int N, class Model>
inline void asmc_step(const AsmcGains<N>& gains, const Model& model, double dt,
                      AsmcState<N>& state, const Vec<N>& q, const Vec<N>& dq,
                      const Reference<N>& ref, AsmcOutput<N>& out) noexcept {
  sliding_step(gains, dt, state, q, dq, ref, out.sliding);
  out.tau_model = model_torque<N>(model, q, dq, out.sliding.dq_r, out.sliding.ddq_r);
  out.tau = out.tau_model + out.sliding.tau_pi;
}

}  // namespace armloop
