// FK, Jacobian and solve allocate nothing. Two witnesses, as for the tick:
// MallocGuard counts this thread's malloc/new, and this binary and the ik
// sources linked into it are built with EIGEN_RUNTIME_NO_MALLOC and live
// assertions, so an Eigen heap allocation aborts.
#ifndef EIGEN_RUNTIME_NO_MALLOC
#error "build this test with EIGEN_RUNTIME_NO_MALLOC (see tests/cpp/ik/CMakeLists.txt)"
#endif
#ifdef NDEBUG
#error "build this test without NDEBUG: eigen_assert must be live"
#endif

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <limits>

#include "armloop/core/splitmix64.hpp"
#include "armloop/ik/solver.hpp"
#include "ik_test_support.hpp"
#include "malloc_guard.hpp"
#include "no_alloc_witnesses.hpp"

namespace armloop::ik {
namespace {

ARMLOOP_NO_ALLOC_WITNESS_TESTS(IkNoAllocation);

template <int N>
void solve_many(const IkModel<N>& model, IkWorkspace<N>& ws, int n, uint64_t seed) {
  SplitMix64 rng(seed);
  IkResult<N> r;
  // volatile: keeps the optimiser from dropping the FK / Jacobian calls
  volatile double sink = 0.0;
  for (int k = 0; k < n; ++k) {
    const Vec<N> q = test::random_q(rng, model.limits);
    Vec3 p;
    Jacobian<N> jac;
    fk_jacobian(model.chain, q, p, jac);
    sink = sink + fk_position(model.chain, q).x() + jac(0, 0);
    solve(model, ws, p, nullptr, r);
    solve(model, ws, p, &q, r);
    solve(model, ws, Vec3(5.0, 0.0, 0.0), nullptr, r);  // unreachable
    solve(model, ws, Vec3(std::numeric_limits<double>::quiet_NaN(), 0, 0), nullptr, r);
    sink = sink + r.err_m;
  }
}

TEST(IkNoAllocation, FkJacobianAndSolveAllocateNothing) {
  const auto tsai7 = make_tsai7_model();
  auto ws7 = make_workspace(tsai7);
  const auto twolink = make_twolink_model();
  auto ws2 = make_workspace(twolink);
  const auto seeded = make_tsai7_model(SeedKind::kNetF32);  // the f32 net where built, else plain
  auto wss = make_workspace(seeded);
  const auto seeded_s8 = make_tsai7_model(SeedKind::kNetS8);
  auto wss8 = make_workspace(seeded_s8);
  const auto dh = tsai7_dh();
  testing::MallocGuard guard;
  Eigen::internal::set_is_malloc_allowed(false);
  solve_many<7>(tsai7, ws7, 300, 1);
  solve_many<2>(twolink, ws2, 300, 2);
  solve_many<7>(seeded, wss, 100, 3);
  solve_many<7>(seeded_s8, wss8, 100, 4);
  Vec3 p;
  Jacobian<7> jac;
  fk_jacobian(dh, Vec<7>::Constant(0.3).eval(), p, jac);
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(guard.allocations(), 0u);
}

}  // namespace
}  // namespace armloop::ik
