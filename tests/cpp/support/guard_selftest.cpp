// The guard must see allocations, or every "no allocation" test would pass
// vacuously.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "malloc_guard.hpp"

// volatile sinks keep the optimiser from eliding the allocations.
void* volatile g_sink = nullptr;

TEST(MallocGuard, CountsOperatorNew) {
  armloop::testing::MallocGuard guard;
  auto p = std::make_unique<int>(3);
  g_sink = p.get();
  EXPECT_EQ(guard.allocations(), 1u);
}

TEST(MallocGuard, CountsContainerGrowth) {
  armloop::testing::MallocGuard guard;
  std::vector<double> v;
  for (int i = 0; i < 100; ++i) v.push_back(i);
  g_sink = v.data();
  EXPECT_GE(guard.allocations(), 2u);
}

TEST(MallocGuard, CountsMalloc) {
  armloop::testing::MallocGuard guard;
  g_sink = std::malloc(16);
  std::free(g_sink);
  EXPECT_EQ(guard.allocations(), 1u);
}

TEST(MallocGuard, IgnoresAllocationsOutsideTheGuard) {
  uint64_t inside = 0;
  {
    armloop::testing::MallocGuard guard;
    inside = guard.allocations();
  }
  g_sink = std::malloc(16);
  std::free(g_sink);
  EXPECT_EQ(inside, 0u);
}

TEST(MallocGuard, CountsNothingForStackWork) {
  armloop::testing::MallocGuard guard;
  volatile double sum = 0;
  for (int i = 0; i < 1000; ++i) sum = sum + i;
  EXPECT_EQ(guard.allocations(), 0u);
}
