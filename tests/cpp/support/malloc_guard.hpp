// Counts heap allocations made by the current thread while a MallocGuard is
// alive, in the spirit of Drake's LimitMalloc. Linking armloop_malloc_guard
// into a test binary replaces malloc/calloc/realloc/aligned allocation (and
// with them operator new) for that binary; outside a guard they just forward
// to glibc.
//
//   {
//     armloop::testing::MallocGuard guard;
//     for (...) control_step(...);
//     EXPECT_EQ(guard.allocations(), 0u);
//   }
#pragma once

#include <cstdint>

namespace armloop::testing {

class MallocGuard {
 public:
  MallocGuard() noexcept;
  ~MallocGuard();
  MallocGuard(const MallocGuard&) = delete;
  MallocGuard& operator=(const MallocGuard&) = delete;

  // Allocations (malloc, calloc, realloc, aligned variants, operator new)
  // made by this thread since the guard was created.
  uint64_t allocations() const noexcept;

 private:
  uint64_t start_;
};

// Total allocations this thread made inside any guard so far (monotonic).
uint64_t guarded_allocation_count() noexcept;

}  // namespace armloop::testing
