// No heap on the microcontroller: nothing is ever deleted. A class with a
// virtual destructor (Trajectory) still has a "deleting destructor" in its
// vtable that names operator delete; these trap instead of linking
// newlib's free() (and with it malloc's whole allocator).
#include <cstddef>

void operator delete(void*) noexcept { __builtin_trap(); }
void operator delete(void*, std::size_t) noexcept { __builtin_trap(); }
