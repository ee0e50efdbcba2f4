// Loading of CsvTrajectory<N> (set-up: reads the file, allocates, throws).
// The core library instantiates N = 2; include this for other N.
#pragma once

#include <utility>

#include "armloop/core/impl/csv_trajectory_sample.hpp"
#include "armloop/core/impl/trajectory_csv.hpp"
#include "armloop/core/trajectory.hpp"

namespace armloop {

template <int N>
CsvTrajectory<N>::CsvTrajectory(std::vector<double> t, std::vector<Reference<N>> knots,
                                std::string name)
    : t_(std::move(t)), knots_(std::move(knots)), name_(std::move(name)) {}

template <int N>
CsvTrajectory<N> CsvTrajectory<N>::load(const std::string& path) {
  detail::TrajectoryCsvRows rows = detail::read_trajectory_csv(path, N);
  std::vector<Reference<N>> knots(rows.t.size());
  for (size_t i = 0; i < knots.size(); ++i) {
    const double* row = rows.values.data() + i * 3 * N;
    for (int j = 0; j < N; ++j) {
      knots[i].q(j) = row[j];
      knots[i].dq(j) = row[N + j];
      knots[i].ddq(j) = row[2 * N + j];
    }
  }
  const size_t slash = path.find_last_of('/');
  return CsvTrajectory(std::move(rows.t), std::move(knots),
                       slash == std::string::npos ? path : path.substr(slash + 1));
}

}  // namespace armloop
