#include "armloop/app/rt_setup.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <string>

namespace armloop::app {

namespace {

[[noreturn]] void fail(const std::string& what, int err, const char* hint) {
  throw std::runtime_error(what + ": " + std::strerror(err) + " (" + hint + ")");
}

// Touch the stack once so its pages are resident before the loop starts.
__attribute__((noinline)) void prefault_stack(unsigned bytes) {
  volatile unsigned char* buf = static_cast<volatile unsigned char*>(__builtin_alloca(bytes));
  for (unsigned i = 0; i < bytes; i += 4096) buf[i] = 0;
}

}  // namespace

void lock_memory(unsigned stack_bytes) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    fail("mlockall", errno, "needs CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK");
  }
  prefault_stack(stack_bytes);
}

void use_fifo_scheduling(int priority) {
  sched_param param{};
  param.sched_priority = priority;
  const int err = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (err != 0) fail("SCHED_FIFO priority " + std::to_string(priority), err, "needs CAP_SYS_NICE");
}

void pin_to_cpu(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  const int err = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  if (err != 0) fail("pin to CPU " + std::to_string(cpu), err, "is that CPU online?");
}

}  // namespace armloop::app
