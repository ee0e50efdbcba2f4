// The plant: the paper's two-link arm (eq. 29, Slotine-Li parameters) as an
// ODE rigid-body system, plus the joint friction and the external disturbance
// the controller does not know about.
//
// Geometry is armloop::TwoLinkModel's: the arm moves in the x-y plane, gravity
// is -y, both hinges turn about +z, q1 is link 1's angle from the horizontal
// and q2 body e's angle relative to link 1; body e's centre of mass sits at
// lce along the direction q1 + q2 - delta_e from the elbow. So, with friction
// F and disturbance d,
//
//   M(q) qdd + C(q, qd) qd + G(q) + F(qd) + d(t) = tau            (paper eq. 1)
//   F(qd) = Fv qd + Fc sign(qd)        (sliding; |F| <= Fc while stuck)
//
// How each term is produced, and why:
//   - rigid bodies and hinges: ODE, maximal coordinates, dWorldStep (the exact
//     LCP solver, not QuickStep's iterations), fixed physics_dt substeps;
//   - tau, -d and the viscous -Fv qd: explicit hinge torques, held constant over
//     a substep (viscous from the substep's start velocity);
//   - Coulomb: each hinge's own motor with target velocity 0 and force limit
//     Fc. ODE solves it inside the LCP with the constraints, so the joint really
//     sticks below Fc and slides with exactly Fc opposing the motion otherwise;
//     an explicit -Fc sign(qd) torque would chatter around qd = 0 instead.
//
// ODE's semi-implicit, velocity-level step sees the centripetal (J-dot v)
// term one substep late: from a freshly set state the first substep misses it
// entirely. Callers comparing against the closed form should let the solver
// run a few substeps first (tests/cpp/sim/test_twolink_ode.cpp measures it).
//
// Threading: create and step a TwoLinkOde on one thread (ODE keeps per-thread
// data; the constructor registers the calling thread).
#pragma once

#include <memory>

#include "armloop/core/twolink_model.hpp"
#include "armloop/core/types.hpp"

namespace armloop::sim {

// Joint friction, per joint. Friction opposes motion; values are >= 0.
struct JointFriction {
  Vec2 viscous = Vec2(2.0, 1.0);  // Fv, N m s/rad
  Vec2 coulomb = Vec2(1.5, 0.8);  // Fc, N m
};

// d(t) of eq. (1): zero before start_time_s, `torque` from then on.
struct StepDisturbance {
  bool enabled = false;
  double start_time_s = 7.0;             // s, the paper's disturbance time
  Vec2 torque = Vec2(250.0, 100.0);      // N m; enters the dynamics as tau - d
};

// Model side of the Model/Data split: built once, never changed by stepping.
struct TwoLinkOdeConfig {
  static constexpr double kMaxPhysicsDt = 0.25e-3;  // s

  TwoLinkParams params = TwoLinkParams::slotine_li();
  JointFriction friction;
  double physics_dt = kMaxPhysicsDt;  // s, upper bound of one ODE substep
  StepDisturbance disturbance;

  // Throws std::invalid_argument naming the offending field.
  void validate() const;
};

struct TwoLinkState {
  Vec2 q = Vec2::Zero();   // rad, unwrapped (continuous over full turns)
  Vec2 dq = Vec2::Zero();  // rad/s
};

// Joint torques (N m) over the last step, averaged over its substeps: the
// constant impulse-equivalent torque that acted during the step.
struct StepTorques {
  Vec2 applied = Vec2::Zero();      // the held tau
  Vec2 friction = Vec2::Zero();     // viscous + Coulomb, signed as acting on the joint
  Vec2 disturbance = Vec2::Zero();  // d(t), signed as in eq. (1) (acts as -d)
};

class TwoLinkOde {
 public:
  static constexpr int kJoints = 2;

  // Throws std::invalid_argument for a bad config, std::runtime_error when
  // ODE cannot be initialised.
  explicit TwoLinkOde(const TwoLinkOdeConfig& config);
  ~TwoLinkOde();
  TwoLinkOde(const TwoLinkOde&) = delete;
  TwoLinkOde& operator=(const TwoLinkOde&) = delete;

  // Places both bodies at the configuration q with joint rates dq (any q: the
  // hinge angles follow, unwrapped). Keeps time(). Set-up / reset call.
  void set_state(const Vec2& q, const Vec2& dq) noexcept;

  // Advances by control_dt with tau_joint (N m) held over the whole period
  // (zero-order hold), in substeps_for(control_dt) equal substeps of at most
  // physics_dt. Returns false, and does nothing, when substeps_for() is 0
  // or tau_joint is not finite.
  // Real-time: noexcept, no allocation after the first call (ODE keeps its
  // step arena), no system calls.
  bool step(const Vec2& tau_joint, double control_dt) noexcept;

  const TwoLinkState& state() const noexcept { return state_; }
  double time() const noexcept { return time_s_; }
  const StepTorques& last_step_torques() const noexcept { return last_; }

  // Substeps one control period takes: the fewest equal substeps of at most
  // physics_dt, so every control period is integrated exactly. 0 when
  // control_dt is not positive and finite or needs more than kMaxSubsteps.
  static constexpr int kMaxSubsteps = 1'000'000;
  int substeps_for(double control_dt) const noexcept;

 private:
  struct Ode;  // the ODE world, bodies, hinges (twolink_ode.cpp)

  void read_joint_state() noexcept;
  bool disturbance_on(double t) const noexcept;

  TwoLinkOdeConfig config_;
  std::unique_ptr<Ode> ode_;
  TwoLinkState state_;
  double time_s_ = 0.0;
  StepTorques last_;
};

}  // namespace armloop::sim
