// Reference trajectories q_d(t), qd_d(t), qdd_d(t) for N joints.
//
// Two kinds:
//   - SinesTrajectory: the built-in smooth family. Per joint a sum of
//     sinusoids, faded in from rest by a quintic smoothstep so that q, qd and
//     qdd are all continuous at t = 0 (the arm starts at rest at the anchor):
//         q_d(t) = anchor + w(t) * sum_k a_k (sin(omega_k t + phi_k) - sin(phi_k))
//     with w(t) = 10 s^3 - 15 s^4 + 6 s^5, s = min(t / ramp, 1). Amplitudes,
//     frequencies and phases come from a seed through splitmix64, so a seed
//     names the same trajectory on every platform and compiler (up to the
//     last bit of the libm sin/cos). The draw order is part of the family's
//     definition: for each joint, for each term: frequency (uniform in
//     [min_freq_hz, max_freq_hz)), phase (uniform in [0, 2 pi)), weight u_k
//     (uniform in [0.5, 1)). The weights are scaled so that
//         sum_k a_k + |sum_k a_k sin phi_k| = amplitude_rad[joint],
//     which bounds |q_d - anchor| for all t, and is its supremum over
//     unbounded time (incommensurate frequencies): the bound is approached.
//   - CsvTrajectory: a file with header t,q1..qN,dq1..dqN,ddq1..ddqN
//     (s, rad, rad/s, rad/s^2), strictly increasing t, interpolated to any
//     time by quintic Hermite segments (matching q, qd, qdd at both knots).
//     Times are the file's: duration() is the last t, and before the first
//     row sample() gives the first pose at rest.
//
// Loading/constructing is set-up (may allocate, throws with the file name,
// line and column on bad input); sample() is real-time (noexcept, no
// allocation, O(1) amortised for increasing t).
//
// Definitions live in armloop/core/impl/ (*_sample.hpp: the real-time part);
// libcore instantiates N = 2, other N include those headers.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "armloop/core/asmc.hpp"
#include "armloop/core/types.hpp"

namespace armloop {

template <int N>
class Trajectory {
 public:
  virtual ~Trajectory() = default;
  // Fills out with q_d, qd_d, qdd_d at time t (s). For t beyond duration()
  // it returns the final pose with zero velocity and acceleration.
  virtual void sample(double t, Reference<N>& out) const noexcept = 0;
  // Length in seconds (infinity for the unbounded built-in family).
  virtual double duration() const noexcept = 0;
  // Short name for logs and telemetry, e.g. "sines:3" or the file name.
  virtual const std::string& name() const noexcept = 0;
  // True when the last sample() could not compute its reference and held
  // the last good one at rest instead (a reference solved per sample, like
  // the Cartesian one of firmware/cartesian, whose IK may fail); the tick
  // latches warning::kReferenceHeld. Tabulated and closed-form ones never do.
  virtual bool last_sample_held() const noexcept { return false; }
};

inline constexpr int kSinesMaxJoints = 8;

// Parameters of the built-in family; defaults are what `sines:SEED` means.
// The defaults are a 10 s tracking test for the two-link arm: three terms
// between 0.1 and 0.5 Hz (one to five periods in 10 s, far below the ~8 Hz
// of the sliding surface, Lambda = 50 rad/s), excursions up to 0.6 rad on
// the shoulder and 0.8 rad on the elbow (a large share of a planar arm's
// workspace without folding it), so peak rates stay under ~2 rad/s and
// ~9 rad/s^2 (seeds 0..99) and the joint torques well inside tau_max. A
// 1 s fade-in starts the arm from rest without a jerk.
struct SinesSpec {
  uint64_t seed = 1;
  int terms = 3;                    // sinusoids per joint
  double min_freq_hz = 0.1;
  double max_freq_hz = 0.5;
  // Per-joint bound on |q_d - anchor| (joint 1, joint 2, ...); joints not
  // listed stay at the anchor.
  double amplitude_rad[kSinesMaxJoints] = {0.6, 0.8};
  double ramp_s = 1.0;              // fade-in time
};

template <int N>
class SinesTrajectory final : public Trajectory<N> {
  static_assert(N <= kSinesMaxJoints, "SinesSpec::amplitude_rad holds kSinesMaxJoints joints");

 public:
  // Throws std::invalid_argument on a spec or anchor that is not usable
  // (terms < 1, frequencies not 0 < min <= max, negative amplitude,
  // ramp <= 0, anything non-finite).
  SinesTrajectory(const SinesSpec& spec, const Vec<N>& anchor);
  void sample(double t, Reference<N>& out) const noexcept override;
  double duration() const noexcept override;
  const std::string& name() const noexcept override { return name_; }

 private:
  struct Term {
    double amplitude, omega, phase, sin_phase;  // rad, rad/s, rad, 1
  };
  Vec<N> anchor_;
  double ramp_s_;
  std::vector<std::vector<Term>> terms_;  // [joint][k], built at construction
  std::string name_;
};

template <int N>
class CsvTrajectory final : public Trajectory<N> {
 public:
  // Throws std::runtime_error: missing file, bad header, non-numeric or
  // non-finite cell, too few rows (< 2), non-increasing t.
  static CsvTrajectory load(const std::string& path);
  void sample(double t, Reference<N>& out) const noexcept override;
  double duration() const noexcept override;
  const std::string& name() const noexcept override { return name_; }
  const Reference<N>& first() const noexcept { return knots_.front(); }

 private:
  CsvTrajectory(std::vector<double> t, std::vector<Reference<N>> knots, std::string name);

  std::vector<double> t_;
  std::vector<Reference<N>> knots_;
  mutable size_t cursor_ = 0;  // last segment used; speeds up increasing t
  std::string name_;
};

// Parses a trajectory spec from the command line:
//   "sines:SEED"            built-in family, anchored at `anchor`
//   "PATH.csv"              a CSV file (anchor unused)
// Throws std::invalid_argument / std::runtime_error with a clear message.
template <int N>
std::unique_ptr<Trajectory<N>> make_trajectory(const std::string& spec, const Vec<N>& anchor);

// Writes `trajectory` sampled at rate_hz over [0, duration_s] (the last row
// is at exactly duration_s) in the CsvTrajectory format, with shortest
// round-trip number formatting: loading the file gives back the samples
// bit for bit. Set-up/tooling use (export the built-in family, feed the
// trainer). Throws std::invalid_argument on a non-positive or non-finite
// rate or duration, std::runtime_error when the file cannot be written.
template <int N>
void write_trajectory_csv(const Trajectory<N>& trajectory, double rate_hz, double duration_s,
                          const std::string& path);

}  // namespace armloop
