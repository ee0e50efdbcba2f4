#include "malloc_guard.hpp"

#include <cstddef>
#include <cstdlib>

// glibc's real allocator entry points.
extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t n, size_t size);
void* __libc_realloc(void* ptr, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* ptr);
}

namespace {
// Initial-exec TLS: reading these never allocates (no lazy TLS set-up).
__attribute__((tls_model("initial-exec"))) thread_local int g_depth = 0;
__attribute__((tls_model("initial-exec"))) thread_local uint64_t g_count = 0;

inline void note_allocation() noexcept {
  if (g_depth > 0) ++g_count;
}
}  // namespace

extern "C" {
void* malloc(size_t size) {
  note_allocation();
  return __libc_malloc(size);
}
void* calloc(size_t n, size_t size) {
  note_allocation();
  return __libc_calloc(n, size);
}
void* realloc(void* ptr, size_t size) {
  note_allocation();
  return __libc_realloc(ptr, size);
}
void free(void* ptr) { __libc_free(ptr); }
void* memalign(size_t alignment, size_t size) {
  note_allocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) {
  note_allocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) {
  note_allocation();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) return 12;  // ENOMEM
  *out = p;
  return 0;
}
}

namespace armloop::testing {

MallocGuard::MallocGuard() noexcept : start_(g_count) { ++g_depth; }
MallocGuard::~MallocGuard() { --g_depth; }
uint64_t MallocGuard::allocations() const noexcept { return g_count - start_; }
uint64_t guarded_allocation_count() noexcept { return g_count; }

}  // namespace armloop::testing
