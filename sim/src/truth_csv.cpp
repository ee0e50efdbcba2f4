#include "armloop/sim/truth_csv.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace armloop::sim {
namespace {
constexpr size_t kBufferBytes = 1 << 20;
}

TruthCsv::TruthCsv(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "w");
  if (file_ == nullptr) {
    throw std::runtime_error("--truth-csv " + path + ": cannot open (" + std::strerror(errno) + ")");
  }
  std::setvbuf(file_, nullptr, _IOFBF, kBufferBytes);
  failed_ = std::fputs("step,t,q1,q2,dq1,dq2,tau1,tau2,fric1,fric2,dist1,dist2,state1,state2,err1,err2\n",
                       file_) < 0;
}

TruthCsv::~TruthCsv() {
  if (file_ != nullptr) std::fclose(file_);
}

void TruthCsv::write(const TruthSample& r) noexcept {
  // %.17g round-trips a double exactly, so tests can compare bit for bit.
  const int n = std::fprintf(
      file_, "%lld,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%u,%u,%u,%u\n",
      static_cast<long long>(r.step), r.t_s, r.q(0), r.q(1), r.dq(0), r.dq(1), r.torques.applied(0),
      r.torques.applied(1), r.torques.friction(0), r.torques.friction(1), r.torques.disturbance(0),
      r.torques.disturbance(1), r.axis_state[0], r.axis_state[1], r.axis_error[0], r.axis_error[1]);
  failed_ = failed_ || n < 0;
}

void TruthCsv::close() {
  if (file_ == nullptr) return;
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  if (failed_ || !closed) {
    throw std::runtime_error("--truth-csv " + path_ + ": write failed (" + std::strerror(errno) + ")");
  }
}

}  // namespace armloop::sim
