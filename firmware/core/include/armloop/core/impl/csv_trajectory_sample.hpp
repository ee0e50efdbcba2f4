// CsvTrajectory<N>::sample and duration: the part the tick calls.
// Eigen only.
#pragma once

#include "armloop/core/quintic.hpp"
#include "armloop/core/trajectory.hpp"

namespace armloop {

// Real-time: noexcept, no allocation. Finds the segment [t_i, t_i+1) that
// holds t starting from the last one used (O(1) for increasing t), by
// bisection otherwise. Not safe to call from two threads at once (cursor).
template <int N>
void CsvTrajectory<N>::sample(double t, Reference<N>& out) const noexcept {
  const size_t last = t_.size() - 1;
  if (!(t < t_[last])) {  // at or past the end (NaN too): the final pose
    out = knots_[last];
    if (t > t_[last] || t != t) {
      out.dq.setZero();
      out.ddq.setZero();
    }
    return;
  }
  if (t < t_[0]) {  // before the first knot: its pose, at rest
    out.q = knots_[0].q;
    out.dq.setZero();
    out.ddq.setZero();
    return;
  }
  size_t i = cursor_;
  if (!(t_[i] <= t && t < t_[i + 1])) {
    if (i + 2 <= last && t_[i + 1] <= t && t < t_[i + 2]) {
      ++i;  // the next segment: the common case at a fixed rate
    } else {
      size_t lo = 0, hi = last;  // invariant: t_[lo] <= t < t_[hi]
      while (hi - lo > 1) {
        const size_t mid = lo + (hi - lo) / 2;
        (t_[mid] <= t ? lo : hi) = mid;
      }
      i = lo;
    }
    cursor_ = i;
  }
  const Reference<N>& a = knots_[i];
  const Reference<N>& b = knots_[i + 1];
  quintic_hermite<N>(a.q, a.dq, a.ddq, b.q, b.dq, b.ddq, t_[i + 1] - t_[i], t - t_[i], out.q,
                     out.dq, out.ddq);
}

template <int N>
double CsvTrajectory<N>::duration() const noexcept {
  return t_.back();
}

}  // namespace armloop
