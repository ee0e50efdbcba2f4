#include "armloop/cartesian/circle_trajectory.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <vector>

#include <Eigen/LU>

namespace armloop::cartesian {

template <int N>
ik::Vec3 bias_acceleration(const ik::AxisChain<N>& chain, const Vec<N>& q, const Vec<N>& qd) noexcept {
  // Joint axes w_i and axis points s_i in the current pose.
  std::array<ik::Vec3, N> w, s;
  const ik::Vec3 pos = ik::axis_frames<N>(chain, q, w, s);
  ik::Vec3 v = ik::Vec3::Zero();
  for (int i = 0; i < N; ++i) v += w[i].cross(pos - s[i]) * qd[i];
  ik::Vec3 a = ik::Vec3::Zero();
  ik::Vec3 omega = ik::Vec3::Zero();  // angular velocity of the links before joint i
  for (int i = 0; i < N; ++i) {
    ik::Vec3 v_s = ik::Vec3::Zero();  // velocity of the point s_i
    for (int k = 0; k < i; ++k) v_s += w[k].cross(s[i] - s[k]) * qd[k];
    const ik::Vec3 w_dot = omega.cross(w[i]);
    a += (w_dot.cross(pos - s[i]) + w[i].cross(v - v_s)) * qd[i];
    omega += w[i] * qd[i];
  }
  return a;
}

template ik::Vec3 bias_acceleration<2>(const ik::AxisChain<2>&, const Vec<2>&, const Vec<2>&) noexcept;
template ik::Vec3 bias_acceleration<7>(const ik::AxisChain<7>&, const Vec<7>&, const Vec<7>&) noexcept;

namespace {

// The tick's IK: tight tolerance (the reference is a position, not a
// "close enough"), no restarts (random restarts could change branch).
ik::IkOptions tick_options(const CircleSpec& spec) {
  ik::IkOptions o;
  o.tolerance_m = 1e-9;
  o.max_iterations = spec.max_iterations;
  o.max_restarts = 0;
  return o;
}

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// The elbow angle |q2| (rad) that puts the tool point at distance r from the
// base (law of cosines), NaN outside [|l1 - l2|, l1 + l2].
double elbow_for_distance(double l1, double l2, double r) {
  const double c = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
  return c < -1.0 || c > 1.0 ? std::nan("") : std::acos(c);
}

std::invalid_argument bad(const std::string& what) { return std::invalid_argument("cartesian:circle: " + what); }

// Runs before model_ is built from the spec (member order), so a bad
// max_iterations gets this message, not make_model's.
const CircleSpec& checked(const CircleSpec& spec) {
  if (!(std::isfinite(spec.radius_m) && spec.radius_m > 0.0)) throw bad("radius must be finite and > 0 m");
  if (!(std::isfinite(spec.period_s) && spec.period_s > 0.0)) throw bad("period must be finite and > 0 s");
  if (!(std::isfinite(spec.ramp_s) && spec.ramp_s > 0.0)) throw bad("ramp must be finite and > 0 s");
  if (spec.max_iterations < 1 || spec.max_iterations > 100) throw bad("max_iterations must be 1..100");
  return spec;
}

}  // namespace

CircleTrajectory::CircleTrajectory(const CircleSpec& spec, const Vec2& anchor)
    : spec_(checked(spec)), anchor_(anchor), model_(ik::make_twolink_model(tick_options(spec))) {
  if (!all_finite(anchor)) throw bad("the start pose is not finite");
  ws_ = ik::make_workspace(model_);
  name_ = "cartesian:circle:" + fmt(spec.radius_m) + ":" + fmt(spec.period_s);

  const ik::Vec3 p0 = ik::fk_position(model_.chain, anchor);
  const double r0 = p0.head<2>().norm();
  const double l1 = model_.chain.rows[0].offset.norm();
  const double l2 = model_.chain.rows[1].offset.norm();
  // Distances from the base the circle covers: [r0 - 2 R, r0].
  const double r_min = r0 - 2.0 * spec.radius_m;
  const std::string where = "the circle of radius " + fmt(spec.radius_m) + " m from the start pose q = (" +
                            fmt(anchor[0]) + ", " + fmt(anchor[1]) + ") rad (tool point " + fmt(r0) +
                            " m from the base)";
  if (std::abs(std::sin(anchor[1])) < kMinSinElbow) {
    throw bad("the start pose's elbow is (nearly) straight or folded, |sin q2| = " +
              fmt(std::abs(std::sin(anchor[1]))) + " < " + fmt(kMinSinElbow) +
              ": start the arm with the elbow bent (e.g. armloop_sim --q0 -1.0,1.5)");
  }
  const double q2_max = elbow_for_distance(l1, l2, r_min);
  if (!(r_min > 0.0) || !std::isfinite(q2_max) || std::sin(q2_max) < kMinSinElbow ||
      q2_max > model_.limits.upper[1] - 0.05) {
    throw bad(where + " comes within " + fmt(std::max(r_min, 0.0)) +
              " m of the base, which needs the elbow (nearly) folded: use a smaller radius");
  }
  centre_ = p0;
  centre_.head<2>() -= spec.radius_m * p0.head<2>() / r0;
  centre_.z() = 0.0;
  phase0_ = std::atan2(p0.y() - centre_.y(), p0.x() - centre_.x());
  omega_ = (spec.clockwise ? -2.0 : 2.0) * kPi / spec.period_s;

  // Walk one full turn after the fade-in through the same IK, warm-started:
  // anything the analytic checks above missed (joint 1's limits, a branch
  // jump) fails here, at set-up, not in the tick.
  last_q_ = anchor_;
  const int steps = 4000;
  const double t_end = spec.ramp_s + spec.period_s;
  Reference<2> ref;
  for (int k = 0; k <= steps; ++k) {
    const double t = t_end * k / steps;
    sample(t, ref);
    if (held_) {
      throw bad(where + " leaves what the IK can follow at t = " + fmt(t) +
                " s (joint limits of twolink: +-170 deg): use a smaller radius or another start pose");
    }
  }
  last_q_ = anchor_;
  last_t_ = -std::numeric_limits<double>::infinity();
  held_ = false;
  stats_ = CartesianStats{};
}

void CircleTrajectory::path(double t, ik::Vec3& x, ik::Vec3& xd, ik::Vec3& xdd) const noexcept {
  const double ramp = spec_.ramp_s;
  double phi_unit = 0.0, w = 0.0, w_dot = 0.0;  // integral of w (s), w (1), dw/dt (1/s)
  if (t <= 0.0) {
    // At rest at the start point (a time before the start is the start).
  } else if (t < ramp) {
    const double s = t / ramp, s2 = s * s, s3 = s2 * s;
    phi_unit = ramp * s2 * s2 * (2.5 - 3.0 * s + s2);
    w = s3 * (10.0 - 15.0 * s + 6.0 * s2);
    w_dot = s2 * (30.0 - 60.0 * s + 30.0 * s2) / ramp;
  } else {
    phi_unit = 0.5 * ramp + (t - ramp);
    w = 1.0;
  }
  const double phi = phase0_ + omega_ * phi_unit;
  const double phi_d = omega_ * w, phi_dd = omega_ * w_dot;
  const double c = std::cos(phi), s = std::sin(phi), r = spec_.radius_m;
  x = centre_ + ik::Vec3(r * c, r * s, 0.0);
  const ik::Vec3 tangent(-s, c, 0.0), inward(-c, -s, 0.0);
  xd = r * phi_d * tangent;
  xdd = r * phi_dd * tangent + r * phi_d * phi_d * inward;
}

void CircleTrajectory::sample(double t, Reference<2>& out) const noexcept {
  ++stats_.samples;
  // Time going back is a new start: warm start from the anchor again. A NaN
  // time changes nothing (its target is invalid: the sample holds).
  if (t < last_t_) last_q_ = anchor_;
  if (!std::isnan(t)) last_t_ = t;
  ik::Vec3 x, xd, xdd;
  path(t, x, xd, xdd);
  const Vec2 seed = last_q_;
  ik::IkResult<2> r;
  ik::solve(model_, ws_, x, &seed, r);
  stats_.iterations_total += r.iterations;
  if (r.iterations > stats_.max_iterations) stats_.max_iterations = r.iterations;

  bool ok = r.status == ik::IkStatus::kConverged && all_finite(r.q) &&
            (r.q - seed).cwiseAbs().maxCoeff() <= kMaxJointStepRad;
  Vec2 qd = Vec2::Zero(), qdd = Vec2::Zero();
  if (ok) {
    ik::Vec3 p;
    ik::Jacobian<2> j3;
    ik::fk_jacobian(model_.chain, r.q, p, j3);
    const Mat2 j = j3.topRows<2>();  // the planar rows; z is identically 0
    const double det = j.determinant();
    Mat2 j_inv;
    if (std::abs(det) >= kDetGuard) {
      j_inv = j.inverse();
    } else {
      // Damped inverse, damping fading in as det J -> 0 (Nakamura-Hanafusa).
      const double u = det / kDetGuard;
      const double lambda2 = kDetGuard * kDetGuard * (1.0 - u * u);
      j_inv = j.transpose() * (j * j.transpose() + lambda2 * Mat2::Identity()).inverse();
      ++stats_.singular_guard;
    }
    qd = j_inv * xd.head<2>();
    const ik::Vec3 bias = bias_acceleration<2>(model_.chain, r.q, qd);
    qdd = j_inv * (xdd - bias).head<2>();
    ok = all_finite(qd) && all_finite(qdd);
  }
  if (!ok) {
    held_ = true;
    ++stats_.held;
    out.q = last_q_;
    out.dq.setZero();
    out.ddq.setZero();
    return;
  }
  held_ = false;
  if (r.err_m > stats_.max_err_m) stats_.max_err_m = r.err_m;
  last_q_ = r.q;
  out.q = r.q;
  out.dq = qd;
  out.ddq = qdd;
}

namespace {

double parse_number(const std::string& spec, const std::string& text, const char* what) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size()) {
    throw std::invalid_argument("trajectory '" + spec + "': " + what + " must be a number, got '" + text + "'");
  }
  return v;
}

}  // namespace

std::unique_ptr<CircleTrajectory> make_cartesian_trajectory(const std::string& spec, const Vec2& anchor) {
  const std::string prefix = "cartesian:";
  std::vector<std::string> parts;
  size_t start = prefix.size();
  if (spec.compare(0, prefix.size(), prefix) != 0) {
    throw std::invalid_argument("trajectory '" + spec + "': expected 'cartesian:circle[:RADIUS_M[:PERIOD_S]]'");
  }
  for (;;) {
    const size_t colon = spec.find(':', start);
    parts.push_back(spec.substr(start, colon == std::string::npos ? std::string::npos : colon - start));
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  if (parts[0] != "circle" || parts.size() > 3) {
    throw std::invalid_argument("trajectory '" + spec +
                                "': expected 'cartesian:circle[:RADIUS_M[:PERIOD_S]]' (the one Cartesian path so far)");
  }
  CircleSpec circle;
  if (parts.size() > 1) circle.radius_m = parse_number(spec, parts[1], "RADIUS_M");
  if (parts.size() > 2) circle.period_s = parse_number(spec, parts[2], "PERIOD_S");
  return std::make_unique<CircleTrajectory>(circle, anchor);
}

std::unique_ptr<Trajectory<2>> make_reference_trajectory(const std::string& spec, const Vec2& anchor) {
  if (spec.compare(0, 10, "cartesian:") == 0) return make_cartesian_trajectory(spec, anchor);
  return make_trajectory<2>(spec, anchor);
}

}  // namespace armloop::cartesian
