# ODrive CAN Simple codec and drive mapping.
armloop_add_gtest(test_can_protocol
  SOURCES test_odrive_protocol.cpp test_drive_mapping.cpp test_no_allocation.cpp
  LIBS armloop::can_protocol armloop_malloc_guard)
