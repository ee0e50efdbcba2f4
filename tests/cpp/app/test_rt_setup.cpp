// rt_setup: pinning affects the calling thread only, and refusals throw
// errors that name the call and what was asked. Each case runs on a thread
// of its own so the test process keeps its scheduling.
#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>

#include <stdexcept>
#include <string>
#include <thread>

#include "armloop/app/rt_setup.hpp"

namespace armloop::app {
namespace {

cpu_set_t affinity_of(pthread_t thread) {
  cpu_set_t set;
  CPU_ZERO(&set);
  pthread_getaffinity_np(thread, sizeof set, &set);
  return set;
}

// What `f` throws as std::runtime_error when run on a fresh thread ("" if nothing).
template <typename F>
std::string runtime_error_on_a_thread(F f) {
  std::string what;
  std::thread([&] {
    try {
      f();
    } catch (const std::runtime_error& e) {
      what = e.what();
    }
  }).join();
  return what;
}

TEST(RtSetup, PinToCpuPinsTheCallingThreadOnly) {
  const cpu_set_t before = affinity_of(pthread_self());
  int cpu = -1;
  for (int c = 0; c < CPU_SETSIZE && cpu < 0; ++c) {
    if (CPU_ISSET(c, &before)) cpu = c;
  }
  ASSERT_GE(cpu, 0);

  int pinned_count = 0;
  bool pinned_to_cpu = false;
  EXPECT_EQ(runtime_error_on_a_thread([&] {
              pin_to_cpu(cpu);
              const cpu_set_t now = affinity_of(pthread_self());
              pinned_count = CPU_COUNT(&now);
              pinned_to_cpu = CPU_ISSET(cpu, &now);
            }),
            "");
  EXPECT_EQ(pinned_count, 1);
  EXPECT_TRUE(pinned_to_cpu);
  const cpu_set_t after = affinity_of(pthread_self());
  EXPECT_TRUE(CPU_EQUAL(&before, &after)) << "another thread's affinity changed";
}

TEST(RtSetup, PinToAnOfflineCpuNamesTheCpu) {
  const int cpu = CPU_SETSIZE - 1;
  const cpu_set_t mine = affinity_of(pthread_self());
  if (CPU_ISSET(cpu, &mine)) GTEST_SKIP() << "CPU " << cpu << " exists here";
  const std::string error = runtime_error_on_a_thread([&] { pin_to_cpu(cpu); });
  EXPECT_NE(error.find("pin to CPU " + std::to_string(cpu)), std::string::npos) << error;
}

TEST(RtSetup, InvalidFifoPriorityNamesThePriority) {
  // SCHED_FIFO priorities are 1..99: 0 is refused whatever the capabilities.
  const std::string error = runtime_error_on_a_thread([] { use_fifo_scheduling(0); });
  EXPECT_NE(error.find("SCHED_FIFO priority 0"), std::string::npos) << error;
}

}  // namespace
}  // namespace armloop::app
