// Definition of control_step<N, Model> (declared in armloop/core/controller.hpp).
// The core library instantiates <2, TwoLinkModel>; include this for other
// N or models. Nothing here may include more than <cmath>, <cstdint>,
// <array> and Eigen: it is the tick.
#pragma once

#include <array>
#include <cstdint>

#include "armloop/core/asmc.hpp"
#include "armloop/core/controller.hpp"
#include "armloop/core/faults.hpp"
#include "armloop/core/impl/learned_step.hpp"
#include "armloop/core/warnings.hpp"

namespace armloop {
namespace detail {

inline constexpr uint8_t kAxisStateClosedLoopControl = 8;  // ODrive AxisState

// What this tick's feedback and request say, before any mode logic.
struct TickConditions {
  uint32_t faults = 0;    // fault bits whose cause is present now (kDriveNotArmed excluded)
  bool all_armed = true;  // every drive reports CLOSED_LOOP_CONTROL
};

template <int N>
TickConditions tick_conditions(const SafetyLimits<N>& limits, const JointFeedback<N>& feedback,
                               const OperatorRequest& request,
                               std::array<uint32_t, N>& nonfinite_ticks) noexcept {
  TickConditions now;
  for (int j = 0; j < N; ++j) {
    if (feedback.encoder_age_ticks[j] > limits.encoder_stale_ticks) now.faults |= fault::kEncoderStale;
    if (feedback.heartbeat_age_ticks[j] > limits.heartbeat_timeout_ticks) {
      now.faults |= fault::kHeartbeatLost;
    }
    if (feedback.axis_error[j] != 0) now.faults |= fault::kDriveError;
    if (feedback.axis_state[j] != kAxisStateClosedLoopControl) now.all_armed = false;
    uint32_t& streak = nonfinite_ticks[j];
    if (!feedback.rejected_nonfinite[j]) {
      streak = 0;
    } else if (streak < UINT32_MAX) {
      ++streak;
    }
    if (streak > limits.encoder_stale_ticks) now.faults |= fault::kNonfiniteState;
  }
  if (!all_finite(feedback.q) || !all_finite(feedback.dq)) now.faults |= fault::kNonfiniteState;
  if (request.estop) now.faults |= fault::kEstop;
  return now;
}

// Every mode and controller change goes through here: stale integrators
// would kick the arm, and a net's state is the history of another motion.
template <int N>
void reset_controller_state(ControllerWorkspace<N>& ws) noexcept {
  ws.asmc.reset();
  if (InverseDynamicsNet<N>* net = net_of(ws.nets, ws.controller)) net->reset();
}

template <int N>
void enter_mode(ControllerWorkspace<N>& ws, LoopMode mode) noexcept {
  ws.mode = mode;
  reset_controller_state(ws);
}

template <int N>
void enter_hold(ControllerWorkspace<N>& ws, const Vec<N>& pose) noexcept {
  ws.hold_q = pose;
  enter_mode(ws, LoopMode::kHold);
}

template <int N, class Model>
bool start_allowed(const ControllerParams<N, Model>& params, const ControllerWorkspace<N>& ws,
                   const Vec<N>& q) noexcept {
  if (ws.mode != LoopMode::kHold && ws.mode != LoopMode::kTrack) return false;
  if (ws.selected_trajectory < 0 || ws.selected_trajectory >= ws.num_trajectories) return false;
  Reference<N> start;
  ws.trajectories[ws.selected_trajectory]->sample(0.0, start);
  return (q - start.q).cwiseAbs().maxCoeff() <= params.limits.start_pose_tolerance_rad;
}

template <int N, class Model>
void apply_requests(const ControllerParams<N, Model>& params, const JointFeedback<N>& feedback,
                    const OperatorRequest& request, const TickConditions& now,
                    ControllerWorkspace<N>& ws) noexcept {
  // Warnings have no lasting cause: a new fallback this tick latches again.
  if (request.clear_faults) ws.warnings = 0;
  if (request.clear_faults && ws.faults != 0) {
    // A bit clears only once its cause is gone, and HOLD needs armed drives:
    // clearing never buys a tick of torque under a live fault.
    ws.faults = now.faults | (now.all_armed ? 0u : fault::kDriveNotArmed);
    if ((ws.faults & fault::kEstop) == 0) ws.estop_sent = false;
    if (ws.faults == 0) enter_hold(ws, feedback.q);
  }
  if (request.select_trajectory != -1) {
    const bool valid = request.select_trajectory >= 0 && request.select_trajectory < ws.num_trajectories;
    if (valid && ws.mode != LoopMode::kTrack) {
      ws.selected_trajectory = request.select_trajectory;
    } else {
      ++ws.rejected_requests;
    }
  }
  if (request.start) {
    if (start_allowed(params, ws, feedback.q)) {
      ws.track_ticks = 0;
      enter_mode(ws, LoopMode::kTrack);
    } else {
      ++ws.rejected_starts;
    }
  }
  if (request.stop && ws.mode == LoopMode::kTrack) enter_hold(ws, feedback.q);
  if (request.set_controller != -1) {
    const ControllerKind kind = static_cast<ControllerKind>(request.set_controller);
    const bool valid = is_controller_kind(request.set_controller) &&
                       (!uses_net(kind) || net_of(ws.nets, kind) != nullptr);
    if (!valid) {
      ++ws.rejected_requests;
    } else if (kind != ws.controller) {
      ws.controller = kind;
      reset_controller_state(ws);
    }
  }
}

// The reference of this tick; false when the mode has none (IDLE, FAULT).
template <int N, class Model>
bool reference_of_tick(const ControllerParams<N, Model>& params, ControllerWorkspace<N>& ws,
                       Reference<N>& ref, double& t_s) noexcept {
  t_s = 0.0;
  if (ws.mode == LoopMode::kTrack) {
    const Trajectory<N>& trajectory = *ws.trajectories[ws.selected_trajectory];
    const double t = static_cast<double>(ws.track_ticks) * params.dt;
    if (t > trajectory.duration()) {
      trajectory.sample(trajectory.duration(), ref);
      enter_hold(ws, ref.q);  // the final pose
    } else {
      trajectory.sample(t, ref);
      if (trajectory.last_sample_held()) {
        ws.warnings |= warning::kReferenceHeld;
        ++ws.reference_held_ticks;
      }
      t_s = t;
      ++ws.track_ticks;
      return true;
    }
  }
  if (ws.mode == LoopMode::kHold) {
    ref.q = ws.hold_q;
    ref.dq.setZero();
    ref.ddq.setZero();
    return true;
  }
  return false;
}

}  // namespace detail

// The tick. Real-time rules, for this function and everything it calls:
//   - noexcept; no allocation (fixed-size Eigen only, scratch lives in the
//     workspace), no locks, no system calls, no logging, no exceptions;
//   - bounded time: no loops beyond N joints and the trajectory's segment
//     search (O(1) at a fixed rate);
//   - problems latch bits in ws.faults; any latched bit gives zero torque
//     and MODE_FAULT until request.clear_faults finds its cause gone;
//   - every torque leaving the call is finite and within +-tau_max;
//   - one caller at a time: ws and the trajectories (CsvTrajectory's
//     cursor) belong to the loop thread.
// tests/cpp/core checks the first rule twice: test_core_no_alloc (malloc
// counter and EIGEN_RUNTIME_NO_MALLOC over 10,000 ticks) and
// core_tick_undefined_symbols (the tick's object code calls libm only).
// Order: feedback faults, operator requests, reference, controller,
// output guard (see controller.hpp).
template <int N, class Model>
void control_step(const ControllerParams<N, Model>& params, ControllerWorkspace<N>& ws,
                  const JointFeedback<N>& feedback, const OperatorRequest& request,
                  ControlOutput<N>& out) noexcept {
  // 1. Faults from the feedback and the e-stop request. kDriveNotArmed only
  //    counts while the loop drives the arm.
  const detail::TickConditions now =
      detail::tick_conditions<N>(params.limits, feedback, request, ws.nonfinite_ticks);
  ws.faults |= now.faults;
  const bool driving = ws.mode == LoopMode::kHold || ws.mode == LoopMode::kTrack;
  if (driving && !now.all_armed) ws.faults |= fault::kDriveNotArmed;
  if (ws.faults != 0) ws.mode = LoopMode::kFault;

  // 2. Operator requests.
  detail::apply_requests(params, feedback, request, now, ws);

  // 3. Reference.
  Reference<N> ref;
  const bool has_reference = detail::reference_of_tick(params, ws, ref, out.t_s);

  // 4. Controller and its checks. The ASMC runs under every controller:
  //    the learned ones need its sliding terms and, to fall back, its torque.
  Vec<N> tau = Vec<N>::Zero();
  out.sliding.setZero();
  out.tau_nn.setZero();
  out.nn_fallback = false;
  if (has_reference) {
    if (ws.controller != ControllerKind::kNone) {
      asmc_step(params.gains, params.model, params.dt, ws.asmc, feedback.q, feedback.dq, ref,
                ws.asmc_out);
      tau = uses_net(ws.controller) ? detail::learned_torque(params, ws, feedback, ref, out)
                                    : ws.asmc_out.tau;
      out.sliding = ws.asmc_out.sliding.S;
      if (!all_finite(tau)) ws.faults |= fault::kNonfiniteOutput;
    }
    if ((feedback.q - ref.q).cwiseAbs().maxCoeff() > params.limits.tracking_error_limit_rad) {
      ws.faults |= fault::kTrackingLimit;
    }
  }

  // 5. Output guard.
  out.saturated.fill(false);
  if (ws.faults != 0) {
    ws.mode = LoopMode::kFault;
    out.tau.setZero();
  } else {
    for (int j = 0; j < N; ++j) {
      const double limit = params.limits.tau_max(j);
      out.saturated[j] = tau(j) > limit || tau(j) < -limit;
      out.tau(j) = tau(j) > limit ? limit : (tau(j) < -limit ? -limit : tau(j));
    }
  }
  out.send_estop = (ws.faults & fault::kEstop) != 0 && !ws.estop_sent;
  if (out.send_estop) ws.estop_sent = true;
  if (has_reference) {
    out.q_desired = ref.q;
    out.dq_desired = ref.dq;
  } else {
    out.q_desired.setZero();
    out.dq_desired.setZero();
  }
  out.faults = ws.faults;
  out.warnings = ws.warnings;
  out.mode = ws.mode;
  out.controller = ws.controller;
}

}  // namespace armloop
