#include "armloop/sim/twolink_ode.hpp"

#include <ode/ode.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

static_assert(std::is_same<dReal, double>::value,
              "the simulator needs ODE built in double precision (dDOUBLE)");

namespace armloop::sim {
namespace {

constexpr double kTwoPi = 6.283185307179586476925286766559;

// dInitODE2 / dCloseODE exactly once per process: the first TwoLinkOde
// initialises the library, static destruction closes it after main().
class OdeLibrary {
 public:
  static void ensure_initialised_for_this_thread() {
    static OdeLibrary library;
    if (dAllocateODEDataForThread(dAllocateFlagBasicData) == 0) {
      throw std::runtime_error("ODE: dAllocateODEDataForThread failed for this thread");
    }
  }

 private:
  OdeLibrary() {
    if (dInitODE2(0) == 0) throw std::runtime_error("ODE: dInitODE2 failed");
  }
  ~OdeLibrary() { dCloseODE(); }
};

// Pose and velocity of one planar body (its frame sits at its centre of mass).
struct PlanarBody {
  Eigen::Vector2d position;
  double angle;  // rad, about +z
  Eigen::Vector2d velocity;
  double angular_velocity;
};

struct ArmPlacement {
  PlanarBody link1;
  PlanarBody body_e;
  Eigen::Vector2d elbow;
};

Eigen::Vector2d direction(double angle) { return {std::cos(angle), std::sin(angle)}; }
// omega x r for a rotation about +z.
Eigen::Vector2d cross_z(double omega, const Eigen::Vector2d& r) { return {-omega * r.y(), omega * r.x()}; }

// Forward kinematics of TwoLinkModel's arm: where the bodies are at (q, dq).
ArmPlacement place_arm(const TwoLinkParams& p, const Vec2& q, const Vec2& dq) {
  ArmPlacement a;
  a.elbow = p.l1 * direction(q(0));
  const Eigen::Vector2d link1_com = p.lc1 * direction(q(0));
  const Eigen::Vector2d e_offset = p.lce * direction(q(0) + q(1) - p.delta_e);
  a.link1 = {link1_com, q(0), cross_z(dq(0), link1_com), dq(0)};
  const double omega_e = dq(0) + dq(1);
  a.body_e = {a.elbow + e_offset, q(0) + q(1),
              cross_z(dq(0), a.elbow) + cross_z(omega_e, e_offset), omega_e};
  return a;
}

void put_body(dBodyID body, const PlanarBody& b) {
  dBodySetPosition(body, b.position.x(), b.position.y(), 0.0);
  dMatrix3 R;
  dRFromAxisAndAngle(R, 0.0, 0.0, 1.0, b.angle);
  dBodySetRotation(body, R);
  dBodySetLinearVel(body, b.velocity.x(), b.velocity.y(), 0.0);
  dBodySetAngularVel(body, 0.0, 0.0, b.angular_velocity);
}

dBodyID make_body(dWorldID world, double mass, double inertia_zz) {
  dBodyID body = dBodyCreate(world);
  dMass m;
  // Only Izz acts (the hinges keep every rotation about z); the other axes get
  // the same value so the inertia is valid and no gyroscopic term appears.
  dMassSetParameters(&m, mass, 0.0, 0.0, 0.0, inertia_zz, inertia_zz, inertia_zz, 0.0, 0.0, 0.0);
  dBodySetMass(body, &m);
  // Exact rotation update for a constant angular velocity over a substep,
  // instead of ODE's first-order quaternion increment.
  dBodySetFiniteRotationMode(body, 1);
  return body;
}

// A +z hinge whose motor (target velocity 0, force limit Fc) is the joint's
// Coulomb friction.
dJointID make_hinge(dWorldID world, dBodyID body1, dBodyID body2, const Eigen::Vector2d& anchor,
                    double coulomb_nm, dJointFeedback* feedback) {
  dJointID j = dJointCreateHinge(world, nullptr);
  dJointAttach(j, body1, body2);
  dJointSetHingeAnchor(j, anchor.x(), anchor.y(), 0.0);
  dJointSetHingeAxis(j, 0.0, 0.0, 1.0);  // records the zero angle: bodies are at q = 0 now
  dJointSetHingeParam(j, dParamVel, 0.0);
  dJointSetHingeParam(j, dParamFMax, coulomb_nm);
  dJointSetFeedback(j, feedback);
  return j;
}

void require(bool ok, const char* field, const std::string& why) {
  if (!ok) throw std::invalid_argument(std::string("TwoLinkOdeConfig.") + field + ": " + why);
}
bool positive(double v) { return std::isfinite(v) && v > 0.0; }
bool non_negative(double v) { return std::isfinite(v) && v >= 0.0; }

}  // namespace

void TwoLinkOdeConfig::validate() const {
  const TwoLinkParams& p = params;
  require(positive(p.m1), "params.m1", "must be finite and > 0, got " + std::to_string(p.m1));
  require(positive(p.me), "params.me", "must be finite and > 0, got " + std::to_string(p.me));
  require(positive(p.I1), "params.I1", "must be finite and > 0, got " + std::to_string(p.I1));
  require(positive(p.Ie), "params.Ie", "must be finite and > 0, got " + std::to_string(p.Ie));
  require(positive(p.l1), "params.l1", "must be finite and > 0, got " + std::to_string(p.l1));
  require(non_negative(p.lc1), "params.lc1", "must be finite and >= 0, got " + std::to_string(p.lc1));
  require(non_negative(p.lce), "params.lce", "must be finite and >= 0, got " + std::to_string(p.lce));
  require(std::isfinite(p.delta_e), "params.delta_e", "must be finite");
  require(std::isfinite(p.g), "params.g", "must be finite");
  for (int j = 0; j < 2; ++j) {
    require(non_negative(friction.viscous(j)), "friction.viscous",
            "must be finite and >= 0, got " + std::to_string(friction.viscous(j)));
    require(non_negative(friction.coulomb(j)), "friction.coulomb",
            "must be finite and >= 0, got " + std::to_string(friction.coulomb(j)));
    require(std::isfinite(disturbance.torque(j)), "disturbance.torque", "must be finite");
  }
  require(positive(physics_dt) && physics_dt <= kMaxPhysicsDt, "physics_dt",
          "must be in (0, " + std::to_string(kMaxPhysicsDt) + "] s, got " + std::to_string(physics_dt));
  require(std::isfinite(disturbance.start_time_s), "disturbance.start_time_s", "must be finite");
}

// The whole ODE side in one place: world, two bodies, two hinges.
struct TwoLinkOde::Ode {
  explicit Ode(const TwoLinkOdeConfig& c) {
    OdeLibrary::ensure_initialised_for_this_thread();
    world = dWorldCreate();
    dWorldSetGravity(world, 0.0, -c.params.g, 0.0);
    const TwoLinkParams& p = c.params;
    link1 = make_body(world, p.m1, p.I1);
    body_e = make_body(world, p.me, p.Ie);
    // Hinges are created with the arm at q = 0, which makes that their zero.
    const ArmPlacement zero = place_arm(p, Vec2::Zero(), Vec2::Zero());
    put_body(link1, zero.link1);
    put_body(body_e, zero.body_e);
    // Joint 1: link 1 against the world. Joint 2: body e against link 1, so
    // that ODE's angle and rate (body1 relative to body2) are q2 and dq2, and
    // a positive hinge torque turns body e forward and link 1 back.
    shoulder = make_hinge(world, link1, nullptr, Eigen::Vector2d::Zero(), c.friction.coulomb(0), &feedback[0]);
    elbow = make_hinge(world, body_e, link1, zero.elbow, c.friction.coulomb(1), &feedback[1]);
  }
  ~Ode() { dWorldDestroy(world); }  // destroys the bodies and joints too
  Ode(const Ode&) = delete;
  Ode& operator=(const Ode&) = delete;

  dJointID hinge(int j) const { return j == 0 ? shoulder : elbow; }
  // Body1 of hinge j: the body whose torque feedback carries the motor torque.
  dBodyID body1(int j) const { return j == 0 ? link1 : body_e; }

  dWorldID world = nullptr;
  dBodyID link1 = nullptr;
  dBodyID body_e = nullptr;
  dJointID shoulder = nullptr;
  dJointID elbow = nullptr;
  dJointFeedback feedback[2] = {};
};

TwoLinkOde::TwoLinkOde(const TwoLinkOdeConfig& config) : config_(config) {
  config_.validate();
  ode_ = std::make_unique<Ode>(config_);
  set_state(Vec2::Zero(), Vec2::Zero());
}

TwoLinkOde::~TwoLinkOde() = default;

void TwoLinkOde::set_state(const Vec2& q, const Vec2& dq) noexcept {
  const ArmPlacement a = place_arm(config_.params, q, dq);
  put_body(ode_->link1, a.link1);
  put_body(ode_->body_e, a.body_e);
  state_.q = q;
  read_joint_state();
}

void TwoLinkOde::read_joint_state() noexcept {
  for (int j = 0; j < kJoints; ++j) {
    // ODE reports the hinge angle in (-pi, pi]; the state is continuous, so
    // take the representative nearest the previous angle (a substep never
    // turns a joint by anything close to pi).
    const double wrapped = dJointGetHingeAngle(ode_->hinge(j));
    state_.q(j) += std::remainder(wrapped - state_.q(j), kTwoPi);
    state_.dq(j) = dJointGetHingeAngleRate(ode_->hinge(j));
  }
}

bool TwoLinkOde::disturbance_on(double t) const noexcept {
  // Times within 1 ns count as reached: t accumulates rounding over thousands
  // of steps and a step at 7 s must not start one substep late.
  return config_.disturbance.enabled && t + 1e-9 >= config_.disturbance.start_time_s;
}

int TwoLinkOde::substeps_for(double control_dt) const noexcept {
  // The 1e-9 keeps an exact multiple (1 ms / 0.25 ms) from rounding up.
  const double n = std::ceil(control_dt / config_.physics_dt - 1e-9);
  if (!(control_dt > 0.0) || !(n <= kMaxSubsteps)) return 0;
  return std::max(1, static_cast<int>(n));
}

bool TwoLinkOde::step(const Vec2& tau_joint, double control_dt) noexcept {
  const int n = substeps_for(control_dt);
  if (n == 0 || !all_finite(tau_joint)) return false;
  const double h = control_dt / n;
  const JointFriction& f = config_.friction;
  StepTorques sum;
  for (int i = 0; i < n; ++i) {
    const Vec2 viscous = -f.viscous.cwiseProduct(state_.dq);
    const Vec2 d = disturbance_on(time_s_) ? config_.disturbance.torque : Vec2::Zero();
    const Vec2 explicit_torque = tau_joint - d + viscous;
    // Lever arm of each hinge's point constraint about its body1's centre of
    // mass, as the solver will use it (positions before the step).
    Eigen::Vector2d lever[kJoints];
    for (int j = 0; j < kJoints; ++j) {
      dJointAddHingeTorque(ode_->hinge(j), explicit_torque(j));
      dVector3 anchor;
      dJointGetHingeAnchor(ode_->hinge(j), anchor);
      const dReal* com = dBodyGetPosition(ode_->body1(j));
      lever[j] = {anchor[0] - com[0], anchor[1] - com[1]};
    }
    dWorldStep(ode_->world, h);
    time_s_ += h;
    Vec2 coulomb;
    for (int j = 0; j < kJoints; ++j) {
      // The feedback torque on body1 is the motor torque plus the moment of
      // the anchor force (the other constraint torques are about x and y).
      const dJointFeedback& fb = ode_->feedback[j];
      const double anchor_moment = lever[j].x() * fb.f1[1] - lever[j].y() * fb.f1[0];
      coulomb(j) = fb.t1[2] - anchor_moment;
    }
    read_joint_state();
    sum.applied += tau_joint;
    sum.friction += viscous + coulomb;
    sum.disturbance += d;
  }
  last_.applied = sum.applied / n;
  last_.friction = sum.friction / n;
  last_.disturbance = sum.disturbance / n;
  return true;
}

}  // namespace armloop::sim
