// A Cartesian reference for the two-link arm the loop controls: the tool
// point (ik::twolink, arms.hpp) follows a circle x(t) in the arm's plane,
// and the joint reference is solved from it every sample, in the tick
// (docs/ik_lcm.md, "Following a Cartesian reference"):
//
//   q_r   = IK(x(t)), damped least squares (armloop::ik::solve), warm-started
//           from the previous sample's q_r, no restarts (a restart could land
//           on the other elbow branch), at most `max_iterations` FK +
//           Jacobian evaluations, tolerance 1e-9 m;
//   qd_r  = J^-1 xd;
//   qdd_r = J^-1 (xdd - Jdot qd_r), Jdot qd_r exact (see bias_acceleration);
//   near a singularity (|det J| < kDetGuard) J^-1 becomes the damped
//   J^T (J J^T + lambda^2 I)^-1, lambda^2 growing as det J shrinks.
//
// The circle passes through the tool point at the arm's start pose (the
// anchor) with its centre `radius` towards the base, so the reference starts
// where the arm is (CMD_START's pose check) and stays inside the workspace;
// the angular rate fades in from rest by the same quintic smoothstep as the
// sines family (SinesSpec::ramp_s), so x, xd, xdd are continuous at t = 0:
//   phi(t) = omega * integral_0^t w(tau / ramp) dtau,  w(s) = 10 s^3 - 15 s^4 + 6 s^5.
//
// An IK failure (not converged, a step larger than kMaxJointStepRad, which
// would be a jump to the other branch, or anything non-finite) holds the
// last good q_r at rest (qd = qdd = 0) and last_sample_held() says so; the
// tick latches warning::kReferenceHeld. The reference is never non-finite.
//
// Construction is set-up (throws std::invalid_argument naming the problem);
// sample() is real-time: noexcept, no allocation, bounded time. The warm
// start is the trajectory's state (mutable, like CsvTrajectory's cursor):
// one caller at a time, the loop thread. A time earlier than the last
// sample's restarts the warm start from the anchor (CMD_START again).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <string>

#include "armloop/core/trajectory.hpp"
#include "armloop/ik/solver.hpp"

namespace armloop::cartesian {

struct CircleSpec {
  double radius_m = 0.2;    // circle radius
  double period_s = 4.0;    // one turn at full speed, after the fade-in
  double ramp_s = 1.0;      // fade-in of the angular rate
  bool clockwise = false;   // seen with +z towards the viewer (x right, y up)
  int max_iterations = 8;   // FK + Jacobian evaluations per sample (bound of the tick's IK)
};

// Clock-free counters of the samples since construction (loop thread only;
// read them after the run).
struct CartesianStats {
  int64_t samples = 0;
  int64_t held = 0;             // samples that held the last good reference
  int64_t singular_guard = 0;   // samples that used the damped inverse
  int64_t iterations_total = 0; // FK + Jacobian evaluations, all samples
  int max_iterations = 0;       // the most one sample took
  double max_err_m = 0.0;       // largest |FK(q_r) - x(t)| of a sample that was not held
};

// Below this |det J| (m^2; l1 l2 |sin q2| for the two-link arm, 1 m links:
// |sin q2| < 0.05, about 2.9 deg from straight) the damped inverse is used.
inline constexpr double kDetGuard = 0.05;
// |sin q2| the whole circle must keep (set-up check): 0.15, 8.6 deg.
inline constexpr double kMinSinElbow = 0.15;
// A converged sample further than this from the previous one (rad, any
// joint) is a branch jump, not tracking: held instead.
inline constexpr double kMaxJointStepRad = 0.2;

// The tool point's bias acceleration Jdot(q, qd) qd of an axis chain, exact
// (not finite differences): with w_i the joint axes and s_i their points in
// the current pose, the point velocity is v = sum_i w_i x (p - s_i) qd_i and
// d/dt w_i = Omega_{i-1} x w_i, d/dt s_i = velocity of s_i, Omega_{i-1} =
// sum_{k<i} w_k qd_k. Real-time.
template <int N>
ik::Vec3 bias_acceleration(const ik::AxisChain<N>& chain, const Vec<N>& q, const Vec<N>& qd) noexcept;

class CircleTrajectory final : public Trajectory<2> {
 public:
  // anchor: the arm's pose at t = 0 (rad). Throws std::invalid_argument on a
  // bad spec (radius, period, ramp not finite and > 0, max_iterations not in
  // 1..100), a non-finite anchor, or a circle that comes closer than
  // kMinSinElbow to a straight or folded elbow (or leaves q2's limits).
  CircleTrajectory(const CircleSpec& spec, const Vec2& anchor);

  void sample(double t, Reference<2>& out) const noexcept override;
  double duration() const noexcept override { return std::numeric_limits<double>::infinity(); }
  const std::string& name() const noexcept override { return name_; }
  bool last_sample_held() const noexcept override { return held_; }

  // The Cartesian reference at t: position (m), velocity (m/s), acceleration
  // (m/s^2) of the tool point, z = 0. Real-time.
  void path(double t, ik::Vec3& x, ik::Vec3& xd, ik::Vec3& xdd) const noexcept;
  const ik::IkModel<2>& ik_model() const noexcept { return model_; }
  const CartesianStats& stats() const noexcept { return stats_; }
  const ik::Vec3& centre() const noexcept { return centre_; }

 private:
  CircleSpec spec_;
  Vec2 anchor_;
  ik::IkModel<2> model_;
  ik::Vec3 centre_ = ik::Vec3::Zero();
  double phase0_ = 0.0;  // rad, angle of the start point seen from the centre
  double omega_ = 0.0;   // rad/s, signed
  std::string name_;
  // Loop-thread state (see the top).
  mutable ik::IkWorkspace<2> ws_;
  mutable Vec2 last_q_ = Vec2::Zero();
  mutable double last_t_ = -std::numeric_limits<double>::infinity();
  mutable bool held_ = false;
  mutable CartesianStats stats_;
};

// Parses "cartesian:circle[:RADIUS_M[:PERIOD_S]]", e.g. "cartesian:circle:0.2:4"
// (defaults of CircleSpec), anchored at `anchor`. Throws std::invalid_argument
// with the spec and what is wrong.
std::unique_ptr<CircleTrajectory> make_cartesian_trajectory(const std::string& spec, const Vec2& anchor);

// Every trajectory spec of the control binary: "cartesian:..." here, the
// rest (sines:SEED, FILE.csv) through armloop::make_trajectory.
std::unique_ptr<Trajectory<2>> make_reference_trajectory(const std::string& spec, const Vec2& anchor);

}  // namespace armloop::cartesian
