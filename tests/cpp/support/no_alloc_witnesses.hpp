// The two self-checks every "allocates nothing" binary needs, so that its
// zero-allocation test cannot pass vacuously:
//   - EigenCheckIsArmed: this binary really was built with
//     EIGEN_RUNTIME_NO_MALLOC and live assertions (an Eigen heap allocation
//     aborts);
//   - GuardCountsThisBinarysAllocations: armloop_malloc_guard really replaced
//     malloc/new in this binary (a link-order slip would make it count 0).
// Use once per test binary: ARMLOOP_NO_ALLOC_WITNESS_TESTS(IkNoAllocation)
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <memory>

#include "malloc_guard.hpp"

#define ARMLOOP_NO_ALLOC_WITNESS_TESTS(Suite)                \
  TEST(Suite, EigenCheckIsArmed) {                           \
    EXPECT_DEATH(                                            \
        {                                                    \
          Eigen::internal::set_is_malloc_allowed(false);     \
          Eigen::VectorXd v(64);                             \
          v.setZero();                                       \
        },                                                   \
        "heap allocation is forbidden");                     \
  }                                                          \
  TEST(Suite, GuardCountsThisBinarysAllocations) {           \
    ::armloop::testing::MallocGuard guard;                   \
    auto p = std::make_unique<int>(3);                       \
    EXPECT_GE(guard.allocations(), 1u);                      \
  }                                                          \
  static_assert(true, "require a semicolon after the macro")
