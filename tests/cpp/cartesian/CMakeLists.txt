# armloop::cartesian_reference: the Cartesian circle solved by the tick's IK
# (FK matches the path, rates match finite differences, holds on failure,
# no allocation, the warning the tick latches). Links the malloc guard.
armloop_add_gtest(test_cartesian_reference
  SOURCES test_circle_trajectory.cpp
  LIBS armloop::cartesian_reference armloop_malloc_guard)
