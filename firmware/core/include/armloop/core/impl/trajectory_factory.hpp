// Definitions of make_trajectory<N> and write_trajectory_csv<N> (declared in
// armloop/core/trajectory.hpp). Set-up only. The core library instantiates
// N = 2; include this for other N.
#pragma once

#include <cmath>
#include <stdexcept>

#include "armloop/core/impl/csv_trajectory.hpp"
#include "armloop/core/impl/sines_trajectory.hpp"
#include "armloop/core/impl/trajectory_csv.hpp"
#include "armloop/core/trajectory.hpp"

namespace armloop {

namespace detail {

inline bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// Decimal digits only, no sign, no spaces, fits uint64.
inline uint64_t parse_seed(const std::string& spec, const std::string& digits) {
  const auto bad = [&] {
    return std::invalid_argument("trajectory '" + spec +
                                 "': SEED must be a decimal integer in [0, 2^64), got '" + digits + "'");
  };
  if (digits.empty() || digits.size() > 20) throw bad();
  uint64_t seed = 0;
  for (const char c : digits) {
    if (c < '0' || c > '9') throw bad();
    const auto digit = static_cast<uint64_t>(c - '0');
    if (seed > (UINT64_MAX - digit) / 10) throw bad();
    seed = seed * 10 + digit;
  }
  return seed;
}

}  // namespace detail

template <int N>
std::unique_ptr<Trajectory<N>> make_trajectory(const std::string& spec, const Vec<N>& anchor) {
  const std::string sines_prefix = "sines:";
  if (spec.compare(0, sines_prefix.size(), sines_prefix) == 0) {
    SinesSpec sines;
    sines.seed = detail::parse_seed(spec, spec.substr(sines_prefix.size()));
    return std::make_unique<SinesTrajectory<N>>(sines, anchor);
  }
  if (detail::ends_with(spec, ".csv")) {
    return std::make_unique<CsvTrajectory<N>>(CsvTrajectory<N>::load(spec));
  }
  throw std::invalid_argument("trajectory '" + spec +
                              "': expected 'sines:SEED' or the path of a .csv file");
}

template <int N>
void write_trajectory_csv(const Trajectory<N>& trajectory, double rate_hz, double duration_s,
                          const std::string& path) {
  if (!(std::isfinite(rate_hz) && rate_hz > 0.0)) {
    throw std::invalid_argument(path + ": sample rate must be finite and > 0 Hz, got " +
                                std::to_string(rate_hz));
  }
  if (!(std::isfinite(duration_s) && duration_s > 0.0)) {
    throw std::invalid_argument(path + ": duration must be finite and > 0 s, got " +
                                std::to_string(duration_s));
  }
  // Samples at k / rate, then exactly duration_s; a grid point a hair short
  // of the end (rounding) is dropped rather than leaving a 1-ulp segment.
  const auto whole_periods = static_cast<size_t>(std::floor(duration_s * rate_hz));
  const double last_grid_t = duration_s - 1e-6 / rate_hz;
  detail::TrajectoryCsvRows rows;
  const auto append = [&](double t) {
    Reference<N> ref;
    trajectory.sample(t, ref);
    rows.t.push_back(t);
    for (const Vec<N>* v : {&ref.q, &ref.dq, &ref.ddq}) {
      for (int j = 0; j < N; ++j) rows.values.push_back((*v)(j));
    }
  };
  for (size_t k = 0; k <= whole_periods; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    if (t < last_grid_t) append(t);
  }
  append(duration_s);
  detail::write_trajectory_csv_rows(path, N, rows);
}

}  // namespace armloop
