# The simulator: the ODE arm against the closed form, the emulated drives
# frame by frame, the flags, and the whole engine over a real UDP bus.
armloop_add_gtest(test_sim_physics
  SOURCES test_twolink_ode.cpp
  LIBS armloop::sim_physics armloop_malloc_guard)

armloop_add_gtest(test_sim_drives
  SOURCES test_odrive_axis.cpp test_fault_injection.cpp
  LIBS armloop::sim_drives)

armloop_add_gtest(test_sim_options
  SOURCES test_sim_options.cpp
  LIBS armloop::sim_engine)

armloop_add_gtest(test_sim_engine
  SOURCES test_sim_engine.cpp
  LIBS armloop::sim_engine armloop::can_protocol armloop::io armloop::lcm_types lcm Threads::Threads)
