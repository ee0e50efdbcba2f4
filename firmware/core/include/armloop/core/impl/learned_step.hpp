// The learned controllers' part of the tick (control_step, step 4): one net
// step and the check of its output. Included by impl/control_step.hpp; the
// same include rules hold (<cmath>, <cstdint>, <array>, Eigen only).
#pragma once

#include "armloop/core/asmc.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/core/learned_dynamics.hpp"
#include "armloop/core/warnings.hpp"

namespace armloop::detail {

// True when every |tau(j)| <= bound(j); false for NaN/Inf as well.
template <int N>
bool within_bound(const Vec<N>& tau, const Vec<N>& bound) noexcept {
  for (int j = 0; j < N; ++j) {
    if (!(tau(j) <= bound(j) && tau(j) >= -bound(j))) return false;
  }
  return true;
}

// The torque of a learned controller (ws.controller: uses_net), before
// saturation. Expects ws.asmc_out to hold this tick's ASMC step. Fills
// out.tau_nn and out.nn_fallback. Real-time: one virtual net step, the
// rest fixed-size Eigen.
template <int N, class Model>
Vec<N> learned_torque(const ControllerParams<N, Model>& params, ControllerWorkspace<N>& ws,
                      const JointFeedback<N>& feedback, const Reference<N>& ref,
                      ControlOutput<N>& out) noexcept {
  const SlidingTerms<N>& sliding = ws.asmc_out.sliding;
  InverseDynamicsNet<N>* net = net_of(ws.nets, ws.controller);  // selection checked it is there
  bool produced = false;
  if (net != nullptr) {
    produced = params.nn_input == NetInput::kDesired
                   ? net->step(ref.q, ref.dq, ref.ddq, out.tau_nn)
                   : net->step(feedback.q, feedback.dq, sliding.ddq_r, out.tau_nn);
  }
  const bool finite = produced && all_finite(out.tau_nn);
  if (finite && within_bound<N>(out.tau_nn, params.nn_torque_bound)) {
    return adds_sliding_pi(ws.controller) ? Vec<N>(out.tau_nn + sliding.tau_pi) : out.tau_nn;
  }
  // Fall back to the model-based ASMC for this tick. A non-finite output may
  // come from a poisoned carried state, which would fail every later tick:
  // start the net afresh. An absurd but finite one keeps its state.
  out.nn_fallback = true;
  ws.warnings |= warning::kNnFallback;
  ++ws.nn_fallback_ticks;
  if (net != nullptr && !finite) net->reset();
  return ws.asmc_out.tau;
}

}  // namespace armloop::detail
