// The real-time boundary of the firmware: one call from what the bus layer
// gathered this tick (JointFeedback + OperatorRequest) to what goes back to
// the drives (ControlOutput).
//
//   control_step(const ControllerParams&, ControllerWorkspace&, feedback, request, out)
//
// Pinocchio-style split: ControllerParams is built once at set-up and never
// changes; ControllerWorkspace holds all mutable state and is allocated once.
//
// Rules of the tick (ODrive firmware style; hold for everything this calls):
//   - no allocation, no locks, no system calls, no logging, no exceptions;
//   - problems latch fault bits (armloop/core/faults.hpp); any latched bit
//     forces zero torque and MODE_FAULT until the operator clears faults;
//     problems the loop handles without stopping the arm (a learned net's
//     rejected output) latch warning bits (armloop/core/warnings.hpp)
//     instead, which never touch the torque;
//   - every torque leaving the call is finite and within +-tau_max.
//
// Definitions live in armloop/core/impl/{control_step,init_workspace}.hpp;
// libcore instantiates N = 2 with TwoLinkModel, other N or models include
// those headers. twolink_defaults.hpp builds the paper's ControllerParams.
#pragma once

#include <array>
#include <cstdint>

#include "armloop/core/asmc.hpp"
#include "armloop/core/faults.hpp"
#include "armloop/core/learned_dynamics.hpp"
#include "armloop/core/trajectory.hpp"
#include "armloop/core/types.hpp"
#include "armloop/core/warnings.hpp"

namespace armloop {

// Values equal arm_status_t.MODE_* and CONTROLLER_*.
enum class LoopMode : int8_t { kIdle = 0, kHold = 1, kTrack = 2, kFault = 3 };
enum class ControllerKind : int8_t {
  kNone = 0,       // zero torque
  kAsmc = 1,       // tau = tau_model + tau_pi, eq. (10)
  kLstm = 2,       // tau = tau_NN of the LSTM alone, eq. (32)
  kGru = 3,        // tau = tau_NN of the GRU alone, eq. (32)
  kLstmAsmc = 4,   // tau = tau_NN + tau_pi, eq. (15), (33)
  kGruAsmc = 5,    // tau = tau_NN + tau_pi, eq. (15), (34)
};

// True for the values ControllerKind defines (an operator's request is an int8).
constexpr bool is_controller_kind(int value) noexcept { return value >= 0 && value <= 5; }
// The controllers that run a learned net.
constexpr bool uses_net(ControllerKind kind) noexcept {
  return kind == ControllerKind::kLstm || kind == ControllerKind::kGru ||
         kind == ControllerKind::kLstmAsmc || kind == ControllerKind::kGruAsmc;
}
// The controllers whose torque includes the sliding PI part -K S - Gamma int(S).
constexpr bool adds_sliding_pi(ControllerKind kind) noexcept {
  return kind == ControllerKind::kAsmc || kind == ControllerKind::kLstmAsmc ||
         kind == ControllerKind::kGruAsmc;
}
// The net a controller runs; null for kNone and kAsmc, or when that cell's
// net is absent.
template <int N>
constexpr InverseDynamicsNet<N>* net_of(const LearnedNets<N>& nets, ControllerKind kind) noexcept {
  if (kind == ControllerKind::kLstm || kind == ControllerKind::kLstmAsmc) return nets.lstm;
  if (kind == ControllerKind::kGru || kind == ControllerKind::kGruAsmc) return nets.gru;
  return nullptr;
}

template <int N>
struct SafetyLimits {
  Vec<N> tau_max;                         // N m, joint-side saturation (> 0)
  uint32_t encoder_stale_ticks = 3;       // latch kEncoderStale when a joint's estimate is older
  uint32_t heartbeat_timeout_ticks = 250; // latch kHeartbeatLost when older (ticks)
  double tracking_error_limit_rad = 0.35; // latch kTrackingLimit when |q - q_d| exceeds it
  double start_pose_tolerance_rad = 0.05; // CMD_START refused beyond this (mode unchanged)
};

template <int N, class Model>
struct ControllerParams {
  Model model;            // nominal rigid-body model (no friction)
  AsmcGains<N> gains;
  SafetyLimits<N> limits;
  double dt = 1e-3;       // s, loop period
  // Learned controllers: what the net sees (learned_dynamics.hpp).
  NetInput nn_input = NetInput::kMeasuredReference;
  // N m per joint: a net torque beyond +-this (or non-finite) is absurd and
  // that tick falls back to the model-based ASMC. No torque the drives can
  // exert exceeds tau_max, so neither does any torque the net was trained
  // on; twolink_default_params sets 2 x tau_max, a factor-2 margin for
  // extrapolation at the edge of the training data (saturation handles
  // those ticks), while an overflowing head or a corrupted state lands far
  // beyond it. Zero (unset) rejects every net output: fail safe.
  Vec<N> nn_torque_bound = Vec<N>::Zero();
};

// What the bus layer knows at the start of a tick, already in joint units.
template <int N>
struct JointFeedback {
  Vec<N> q = Vec<N>::Zero();   // rad, latest *valid* encoder estimate per joint
  Vec<N> dq = Vec<N>::Zero();  // rad/s
  // Ticks since that joint's last valid estimate (0 = arrived this tick).
  std::array<uint32_t, N> encoder_age_ticks{};
  // Ticks since that joint's last heartbeat.
  std::array<uint32_t, N> heartbeat_age_ticks{};
  // From the last heartbeat of each drive.
  std::array<uint32_t, N> axis_error{};
  std::array<uint8_t, N> axis_state{};      // ODrive AxisState value
  // A non-finite estimate arrived this tick and was rejected (q/dq keep the
  // previous valid value and encoder_age keeps counting).
  std::array<bool, N> rejected_nonfinite{};
};

// Operator requests that reached the loop since the previous tick (the LCM
// thread posts them through a lock-free mailbox). All default to "nothing".
struct OperatorRequest {
  bool estop = false;
  bool start = false;            // start tracking the selected trajectory at t = 0
  bool stop = false;             // hold the current pose
  bool clear_faults = false;       // also clears the latched warnings
  int32_t select_trajectory = -1;  // index into ControllerWorkspace::trajectories, -1 = keep
  int8_t set_controller = -1;      // ControllerKind value, -1 = keep
};

template <int N>
struct ControlOutput {
  Vec<N> tau = Vec<N>::Zero();        // N m, joint side: finite, saturated, zero in fault
  Vec<N> q_desired = Vec<N>::Zero();  // rad
  Vec<N> dq_desired = Vec<N>::Zero(); // rad/s
  Vec<N> sliding = Vec<N>::Zero();    // S, rad/s
  // N m, what the learned net produced this tick, also when it was rejected
  // (NaN included); zeros when no net ran.
  Vec<N> tau_nn = Vec<N>::Zero();
  double t_s = 0.0;                   // trajectory time of this tick (s)
  uint32_t faults = 0;                // latched fault bits after this tick
  uint32_t warnings = 0;              // latched warning bits after this tick
  bool nn_fallback = false;           // this tick's torque is the ASMC fallback's
  LoopMode mode = LoopMode::kIdle;
  ControllerKind controller = ControllerKind::kNone;
  std::array<bool, N> saturated{};    // tau was clipped on that joint
  bool send_estop = false;            // send CAN Estop to every drive this tick
};

// Maximum number of trajectories the workspace can hold (pointers only).
inline constexpr int kMaxTrajectories = 64;

template <int N>
struct ControllerWorkspace {
  // Trajectories the operator can select, owned elsewhere (set-up); slots
  // beyond num_trajectories are null.
  std::array<const Trajectory<N>*, kMaxTrajectories> trajectories{};
  int num_trajectories = 0;
  int selected_trajectory = 0;

  LoopMode mode = LoopMode::kIdle;
  ControllerKind controller = ControllerKind::kAsmc;
  uint32_t faults = 0;
  bool estop_sent = false;       // CAN Estop goes out once per latch
  int64_t rejected_starts = 0;   // CMD_START refused: arm too far from the trajectory's start
  // Trajectory selection (bad index, or while tracking) or controller value
  // refused (unknown, or a learned controller whose net is absent).
  int64_t rejected_requests = 0;
  LearnedNets<N> nets;           // non-owning; set by init_workspace
  uint32_t warnings = 0;         // latched warning bits (warnings.hpp)
  int64_t nn_fallback_ticks = 0; // ticks whose net output was rejected (ASMC ran instead)
  int64_t reference_held_ticks = 0;  // ticks whose trajectory held its last good reference
  // Per joint, consecutive ticks with rejected_nonfinite set.
  std::array<uint32_t, N> nonfinite_ticks{};
  int64_t track_ticks = 0;       // ticks since CMD_START
  Vec<N> hold_q = Vec<N>::Zero();  // pose held in MODE_HOLD
  AsmcState<N> asmc;
  AsmcOutput<N> asmc_out;        // scratch, kept here so the step allocates nothing
};

// Prepares a workspace: trajectories, the learned nets available (owned by
// the caller, outliving the workspace), the initial controller, initial
// mode kHold at the arm's current pose `q_now` (so the arm is actively held
// until CMD_START); resets every net given. Set-up only; throws
// std::invalid_argument on bad input (too many trajectories, null pointers,
// a controller whose net is absent).
template <int N>
void init_workspace(ControllerWorkspace<N>& ws, const Trajectory<N>* const* trajectories,
                    int count, const Vec<N>& q_now, const LearnedNets<N>& nets = {},
                    ControllerKind controller = ControllerKind::kAsmc);

// The tick. See the rules at the top of this file. Order inside:
//   1. latch faults from feedback (stale encoder, lost heartbeat, drive error,
//      drive not armed while holding/tracking, non-finite) and the request (estop);
//   2. apply operator requests, in this order:
//      clear faults  - a bit whose cause is still present stays latched, and
//                      kDriveNotArmed stays unless every drive is armed;
//                      when none is left: MODE_HOLD at the current pose;
//      select        - refused (rejected_requests) while tracking or out of range;
//      start         - from HOLD or TRACK only, within start_pose_tolerance_rad
//                      of the trajectory's t = 0 pose, else rejected_starts;
//      stop          - MODE_TRACK -> MODE_HOLD at the current pose;
//      controller    - kNone gives zero torque; unknown values and learned
//                      controllers without a net are rejected_requests;
//      every mode or controller change resets the ASMC integrators and the
//      active controller's net state;
//   3. reference: trajectory sample at t = track_ticks * dt (MODE_TRACK; past
//      duration() it switches to MODE_HOLD at the final pose), the held pose
//      at rest (MODE_HOLD), none otherwise;
//   4. controller -> tau. Every controller but kNone runs the ASMC sliding
//      terms and model torque (the NN-only one needs qdd_r, a fallback the
//      model torque); a learned one then steps its net once (input per
//      params.nn_input) and uses tau_NN (+ tau_pi with ASMC). A net output
//      that is non-finite or beyond nn_torque_bound makes that tick's torque
//      the model-based ASMC's, latches warning::kNnFallback and counts
//      nn_fallback_ticks; a non-finite one also resets the net's state.
//      Non-finite tau latches kNonfiniteOutput; tracking error beyond the
//      limit latches kTrackingLimit;
//   5. output guard: any fault -> zero torque and MODE_FAULT; otherwise clip
//      to +-tau_max; send_estop the first tick kEstop is latched.
template <int N, class Model>
void control_step(const ControllerParams<N, Model>& params, ControllerWorkspace<N>& ws,
                  const JointFeedback<N>& feedback, const OperatorRequest& request,
                  ControlOutput<N>& out) noexcept;

}  // namespace armloop
