// --truth-csv: one row per control step k,
//
//   step,t,q1,q2,dq1,dq2,tau1,tau2,fric1,fric2,dist1,dist2,state1,state2,err1,err2
//
// where (t, q, dq) is the state at the start of step k, the one step k's
// encoder frames reported, and tau/fric/dist the torques acting from t to
// t + 1/rate (tau: the held command, joint side). So a row pairs a state with
// the torque that drove it forward, as inverse-dynamics data needs; the
// acceleration is the difference of consecutive rows. state/err are each
// axis's AxisState and active error bits after step k's commands.
//
// Rows go through a large stdio buffer: a write is a formatted copy, a
// system call only every few hundred rows.
#pragma once

#include <cstdio>
#include <string>

#include "armloop/sim/truth_sample.hpp"

namespace armloop::sim {

class TruthCsv {
 public:
  // Opens `path` and writes the header; throws std::runtime_error naming it.
  explicit TruthCsv(const std::string& path);
  ~TruthCsv();
  TruthCsv(const TruthCsv&) = delete;
  TruthCsv& operator=(const TruthCsv&) = delete;

  void write(const TruthSample& row) noexcept;

  // Flushes and closes; throws std::runtime_error if any write failed.
  void close();

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  bool failed_ = false;
};

}  // namespace armloop::sim
