// The trajectory CSV format, independent of N: header
// t,q1..qN,dq1..dqN,ddq1..ddqN and one row per knot. Set-up only (reads
// and writes files, allocates, throws); defined in src/trajectory_csv.cpp
// so the templates stay free of <fstream>.
#pragma once

#include <string>
#include <vector>

namespace armloop::detail {

// "t", "q1".."qN", "dq1".."dqN", "ddq1".."ddqN".
std::vector<std::string> trajectory_csv_columns(int joints);

struct TrajectoryCsvRows {
  std::vector<double> t;       // s, strictly increasing
  std::vector<double> values;  // row-major, per row q1..qN, dq1..dqN, ddq1..ddqN
};

// Throws std::runtime_error "PATH:LINE:COLUMN: problem" (LINE and COLUMN
// 1-based; COLUMN left out where the problem is the whole line or file):
// file missing, header not exactly the columns above, wrong cell count,
// cell not a number or not finite, fewer than 2 rows, t not increasing.
TrajectoryCsvRows read_trajectory_csv(const std::string& path, int joints);

// Writes rows in the same format with shortest round-trip formatting.
// Throws std::runtime_error naming the path when it cannot be written.
void write_trajectory_csv_rows(const std::string& path, int joints, const TrajectoryCsvRows& rows);

}  // namespace armloop::detail
