// The learned inverse dynamics as the control core sees it: a recurrent
// network tau_NN = f(q, qd, qdd) (Patel et al. eq. 14) that carries state
// from one tick to the next. The core knows nothing of how it computes; the
// app adapts the NN runtime (firmware/nn) to this interface.
//
// Ownership: the net owns its state and scratch, allocated at set-up; the
// workspace only points at it (LearnedNets), so the core never creates or
// destroys one (hence the protected, non-virtual destructor: no delete
// through this type, no allocator symbol in the tick).
#pragma once

#include <cstdint>

#include "armloop/core/types.hpp"

namespace armloop {

template <int N>
class InverseDynamicsNet {
 public:
  // Real-time (called inside the tick): noexcept, no allocation, no system
  // calls, bounded time.
  //
  // Clears the carried state (zeros). The tick calls it on every mode or
  // controller change, where the ASMC integrators reset.
  virtual void reset() noexcept = 0;
  // One network step: q (rad), dq (rad/s), ddq (rad/s^2) in, tau (N m,
  // joint side) out. False when the net could not produce an output (tau is
  // then unspecified); a true return may still carry a non-finite or absurd
  // tau, which the tick checks itself.
  virtual bool step(const Vec<N>& q, const Vec<N>& dq, const Vec<N>& ddq, Vec<N>& tau) noexcept = 0;

 protected:
  InverseDynamicsNet() = default;
  InverseDynamicsNet(const InverseDynamicsNet&) = default;
  InverseDynamicsNet& operator=(const InverseDynamicsNet&) = default;
  ~InverseDynamicsNet() = default;
};

// The nets available to the loop, one per cell, owned elsewhere (set-up).
// A null pointer: that cell's controllers cannot be selected.
template <int N>
struct LearnedNets {
  InverseDynamicsNet<N>* lstm = nullptr;
  InverseDynamicsNet<N>* gru = nullptr;
};

// What the net is fed each tick (ControllerParams::nn_input).
enum class NetInput : int8_t {
  // Measured (q, qd) and the sliding reference acceleration qdd_r: the
  // arguments of the model part it replaces, tau_model = M(q) qdd_r +
  // C(q, qd) qd_r + G(q) (eq. 10, 13), as closely as f(q, qd, qdd) allows.
  kMeasuredReference = 0,
  // The desired trajectory (q_d, qd_d, qdd_d): a feed-forward torque.
  kDesired = 1,
};

}  // namespace armloop
