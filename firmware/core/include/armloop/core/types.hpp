// Fixed-size linear algebra types used across the control core. Every size
// is a compile-time constant so nothing in a tick ever allocates.
#pragma once

#include <Eigen/Core>

namespace armloop {

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;

template <int N>
using Mat = Eigen::Matrix<double, N, N>;

using Vec2 = Vec<2>;
using Mat2 = Mat<2>;

// M_PI is POSIX, not C++17: newlib in strict mode (the Cortex-M build) lacks it.
inline constexpr double kPi = 3.14159265358979323846;

// True when every coefficient is finite (no NaN, no Inf). libfranka's
// checkFinite: applied to every output before it can leave the core.
template <typename Derived>
inline bool all_finite(const Eigen::MatrixBase<Derived>& m) noexcept {
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    const double v = m.coeff(i);
    if (!(v - v == 0.0)) return false;  // NaN or Inf; valid under -ffast-math too
  }
  return true;
}

}  // namespace armloop
