// Reference trajectories q_d(t), qd_d(t), qdd_d(t) for N joints.
//
// Two kinds:
//   - SinesTrajectory: the built-in smooth family. Per joint a sum of
//     sinusoids, faded in from rest by a quintic smoothstep so that q, qd and
//     qdd are all continuous at t = 0 (the arm starts at rest at the anchor):
//         q_d(t) = anchor + w(t) * sum_k a_k (sin(omega_k t + phi_k) - sin(phi_k))
//     with w(t) = 10 s^3 - 15 s^4 + 6 s^5, s = min(t / ramp, 1). Amplitudes,
//     frequencies and phases come from a seed through splitmix64, so a seed
//     names the same trajectory on every platform and compiler.
//   - CsvTrajectory: a file with header t,q1..qN,dq1..dqN,ddq1..ddqN
//     (s, rad, rad/s, rad/s^2), strictly increasing t, interpolated to any
//     time by quintic Hermite segments (matching q, qd, qdd at both knots).
//
// Loading/constructing is set-up (may allocate, throws with the file name,
// line and column on bad input); sample() is real-time (noexcept, no
// allocation, O(1) amortised for increasing t).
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
};

// Parameters of the built-in family; defaults are what `sines:SEED` means.
struct SinesSpec {
  uint64_t seed = 1;
  int terms = 3;                    // sinusoids per joint
  double min_freq_hz = 0.1;
  double max_freq_hz = 0.5;
  double amplitude_rad[2] = {0.6, 0.8};  // per-joint bound on sum |a_k| (joint 1, joint 2, ...)
  double ramp_s = 1.0;              // fade-in time
};

template <int N>
class SinesTrajectory final : public Trajectory<N> {
 public:
  SinesTrajectory(const SinesSpec& spec, const Vec<N>& anchor);
  void sample(double t, Reference<N>& out) const noexcept override;
  double duration() const noexcept override;
  const std::string& name() const noexcept override { return name_; }

 private:
  struct Term {
    double amplitude, omega, phase;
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

}  // namespace armloop
