// Template definitions of solver.hpp. Instantiated for N = 2 and N = 7 in
// src/solver.cpp; include this for other joint counts.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "armloop/core/splitmix64.hpp"
#include "armloop/ik/solver.hpp"

namespace armloop::ik {
namespace detail {

inline void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("ik model: " + what);
}

template <int N>
Vec<N> clamp_to(const JointLimits<N>& l, const Vec<N>& q) noexcept {
  return q.cwiseMax(l.lower).cwiseMin(l.upper);
}

template <int N>
void cap_norm(Vec<N>& dq, double max_norm) noexcept {
  const double n = dq.norm();
  if (n > max_norm) dq *= max_norm / n;
}

// dq = J^T (J J^T + lambda I)^-1 e: the 3 x 3 form of the damped least
// squares step (N >= 3 joints, one 3 x 3 Cholesky). Real-time.
template <int N>
Vec<N> dls_step(const Jacobian<N>& jac, const Vec3& e, double lambda) noexcept {
  Mat3 a = jac * jac.transpose();
  a.diagonal().array() += lambda;
  const Vec3 y = a.llt().solve(e);
  return jac.transpose() * y;
}

// One projected step from q. A joint the free step would push past a limit
// is held at that limit (its move to the bound is subtracted from the error,
// its Jacobian column zeroed) and the other joints re-solve once, so the
// step does not waste the error on a joint that cannot move. Then the
// result is clamped (a second crossing is clamped, not re-solved). Real-time.
template <int N>
Vec<N> projected_step(const IkModel<N>& m, IkWorkspace<N>& ws, const Vec<N>& q, const Vec3& e,
                      double lambda) noexcept {
  const auto& lim = m.limits;
  Vec<N> dq = dls_step<N>(ws.jacobian, e, lambda);
  cap_norm<N>(dq, m.options.max_step_rad);
  const Vec<N> free = q + dq;
  Vec<N> held = Vec<N>::Zero();
  Vec3 rest = e;
  bool any = false;
  ws.masked = ws.jacobian;
  for (int j = 0; j < N; ++j) {
    const double bound = free[j] > lim.upper[j] ? lim.upper[j] : (free[j] < lim.lower[j] ? lim.lower[j] : free[j]);
    if (bound != free[j]) {
      held[j] = bound - q[j];
      rest -= ws.jacobian.col(j) * held[j];
      ws.masked.col(j).setZero();
      any = true;
    }
  }
  if (!any) return free;
  Vec<N> dq2 = dls_step<N>(ws.masked, rest, lambda);
  cap_norm<N>(dq2, m.options.max_step_rad);
  return clamp_to<N>(lim, q + held + dq2);
}

}  // namespace detail

template <int N>
IkModel<N> make_model(const AxisChain<N>& chain, const JointLimits<N>& limits, const IkOptions& options,
                      const SeedNet* seed_net) {
  using detail::require;
  IkModel<N> m;
  m.chain = chain;
  require(all_finite(chain.base), "chain.base must be finite");
  for (int i = 0; i < N; ++i) {
    const std::string row = "chain.rows[" + std::to_string(i) + "]";
    require(all_finite(chain.rows[i].axis) && all_finite(chain.rows[i].offset), row + " must be finite");
    const double n = chain.rows[i].axis.norm();
    require(n > 1e-12, row + ".axis must be nonzero");
    m.chain.rows[i].axis /= n;
    require(std::isfinite(limits.lower[i]) && std::isfinite(limits.upper[i]) && limits.lower[i] < limits.upper[i],
            "limits of joint " + std::to_string(i + 1) + " must be finite with lower < upper");
  }
  const IkOptions& o = options;
  require(std::isfinite(o.tolerance_m) && o.tolerance_m > 0.0, "options.tolerance_m must be finite and > 0");
  require(o.max_iterations >= 1 && o.max_iterations <= 10000, "options.max_iterations must be in 1..10000");
  require(o.max_restarts >= 0 && o.max_restarts <= 1000, "options.max_restarts must be in 0..1000");
  require(o.mu_initial > 0.0 && o.mu_min > 0.0 && o.mu_max >= o.mu_initial && o.mu_min <= o.mu_initial &&
              std::isfinite(o.mu_max),
          "options need 0 < mu_min <= mu_initial <= mu_max < inf");
  require(o.mu_down > 0.0 && o.mu_down < 1.0 && o.mu_up > 1.0 && std::isfinite(o.mu_up),
          "options need 0 < mu_down < 1 < mu_up < inf");
  require(o.lambda_min >= 0.0 && std::isfinite(o.lambda_min), "options.lambda_min must be finite and >= 0");
  require(o.max_step_rad > 0.0 && std::isfinite(o.max_step_rad), "options.max_step_rad must be finite and > 0");
  require(o.stall_ratio >= 0.0 && o.stall_ratio < 1.0 && o.stall_window >= 1,
          "options need 0 <= stall_ratio < 1 and stall_window >= 1");
  require(seed_net == nullptr || (seed_net->n_joints == N && seed_net->run != nullptr),
          "seed net must have " + std::to_string(N) + " joints and a run function");
  m.limits = limits;
  m.options = options;
  m.home = 0.5 * (limits.lower + limits.upper);
  m.reach_m = reach_radius(m.chain);
  m.seed_net = seed_net;
  return m;
}

template <int N>
IkWorkspace<N> make_workspace(const IkModel<N>& model) {
  IkWorkspace<N> ws;
  if (model.seed_net != nullptr) {
    const std::size_t bytes = std::max<std::size_t>(model.seed_net->scratch_bytes, 64);
    ws.seed_scratch.reset(new (std::align_val_t(64)) std::byte[bytes]);
  }
  return ws;
}

// Real-time: noexcept, no allocation; at most attempts * max_iterations
// FK + Jacobian evaluations (see solver.hpp).
template <int N>
IkStatus solve(const IkModel<N>& m, IkWorkspace<N>& ws, const Vec3& target,
               const typename NonDeduced<Vec<N>>::type* seed_q, IkResult<N>& out) noexcept {
  const IkOptions& o = m.options;
  out.iterations = 0;
  out.restarts = 0;
  out.net_seeded = false;
  if (!all_finite(target) || (seed_q != nullptr && !all_finite(*seed_q))) {
    out.err_m = std::numeric_limits<double>::infinity();
    out.status = IkStatus::kInvalidInput;
    return out.status;
  }
  // Outside the sphere no attempt can converge: one attempt gives the
  // closest reach, restarts would only burn time.
  const bool outside = (target - m.chain.base).norm() > m.reach_m + o.tolerance_m;
  const int attempts = outside ? 1 : 1 + o.max_restarts;

  Vec<N> q = m.home;
  if (seed_q != nullptr) {
    q = detail::clamp_to<N>(m.limits, *seed_q);
  } else if (m.seed_net != nullptr && ws.seed_scratch) {
    const float t[3] = {static_cast<float>(target.x()), static_cast<float>(target.y()),
                        static_cast<float>(target.z())};
    float qf[N];
    if (m.seed_net->run(m.seed_net->model, ws.seed_scratch.get(), t, qf)) {
      Vec<N> qn;
      for (int j = 0; j < N; ++j) qn[j] = static_cast<double>(qf[j]);
      if (all_finite(qn)) {
        q = detail::clamp_to<N>(m.limits, qn);
        out.net_seeded = true;
      }
    }
  }

  SplitMix64 rng(o.restart_seed);
  Vec<N> best_q = q;
  Vec3 best_p = Vec3::Zero();
  double best_err = std::numeric_limits<double>::infinity();
  int iterations = 0;
  int attempt = 0;
  for (; attempt < attempts; ++attempt) {
    if (attempt > 0) {
      for (int j = 0; j < N; ++j) q[j] = rng.next_in(m.limits.lower[j], m.limits.upper[j]);
    }
    Vec3 p;
    fk_jacobian(m.chain, q, p, ws.jacobian);
    ++iterations;
    double err = (target - p).norm();
    double mu = o.mu_initial;
    int accepted = 0;
    double window_start_err = err;
    for (int it = 1; it < o.max_iterations && err > o.tolerance_m; ++it) {
      const Vec3 e = target - p;
      const double lambda = mu * err * err + o.lambda_min;
      const Vec<N> q_try = detail::projected_step<N>(m, ws, q, e, lambda);
      Vec3 p_try;
      fk_jacobian(m.chain, q_try, p_try, ws.trial);
      ++iterations;
      const double err_try = (target - p_try).norm();
      if (err_try < err) {
        q = q_try;
        p = p_try;
        ws.jacobian = ws.trial;
        err = err_try;
        mu = std::max(mu * o.mu_down, o.mu_min);
        if (++accepted == o.stall_window) {
          if (err > (1.0 - o.stall_ratio) * window_start_err) break;
          accepted = 0;
          window_start_err = err;
        }
      } else {
        mu *= o.mu_up;
        if (mu > o.mu_max) break;
      }
    }
    if (err < best_err) {
      best_err = err;
      best_q = q;
      best_p = p;
    }
    if (best_err <= o.tolerance_m) break;
  }
  out.q = best_q;
  out.reached_m = best_p;
  out.err_m = best_err;
  out.iterations = iterations;
  out.restarts = std::min(attempt, attempts - 1);
  out.status = best_err <= o.tolerance_m ? IkStatus::kConverged
               : outside                 ? IkStatus::kUnreachable
                                         : IkStatus::kNotConverged;
  return out.status;
}

}  // namespace armloop::ik
