# armloop::firmware_app suites. One binary per concern; the ones that need
# multicast (UDP CAN bus, LCM) skip with the reason when it is missing.
# Each process uses its own bus group (from its pid, port 43118) and its
# own LCM port, so ctest may run them side by side.
find_package(Threads REQUIRED)

armloop_add_gtest(test_app_queues
  SOURCES test_spsc_queue.cpp test_operator_mailbox.cpp
  LIBS armloop::firmware_app Threads::Threads)

armloop_add_gtest(test_app_options
  SOURCES test_flags.cpp test_firmware_options.cpp
  LIBS armloop::firmware_app armloop::util)

armloop_add_gtest(test_app_drive_bank
  SOURCES test_drive_bank_feedback.cpp test_drive_bank_commands.cpp test_drive_bank_arm.cpp
  LIBS armloop::firmware_app Threads::Threads)

armloop_add_gtest(test_app_firmware_nets
  SOURCES test_firmware_nets.cpp
  LIBS armloop::firmware_app)

armloop_add_gtest(test_app_duration_histogram
  SOURCES test_duration_histogram.cpp
  LIBS armloop::firmware_app armloop_malloc_guard)

armloop_add_gtest(test_app_control_loop
  SOURCES test_control_loop_run.cpp
  LIBS armloop::firmware_app Threads::Threads)

# Links the malloc guard: replaces this binary's allocation functions.
armloop_add_gtest(test_app_tick_no_alloc
  SOURCES test_tick_no_alloc.cpp
  LIBS armloop::firmware_app armloop_malloc_guard)

armloop_add_gtest(test_app_publisher
  SOURCES test_publisher.cpp
  LIBS armloop::firmware_app armloop::lcm_types lcm Threads::Threads)

armloop_add_gtest(test_app_rt_setup
  SOURCES test_rt_setup.cpp
  LIBS armloop::firmware_app Threads::Threads)

# The IK server's answers to every kind of request bytes (memq://, no network).
armloop_add_gtest(test_app_ik_server
  SOURCES test_ik_server.cpp
  LIBS armloop::firmware_app armloop::lcm_types lcm)
