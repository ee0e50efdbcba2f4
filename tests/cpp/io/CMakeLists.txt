# CAN bus backends and the python-can udp_multicast wire codec.
armloop_add_gtest(test_can_io
  SOURCES test_udp_can_wire.cpp test_udp_can_bus.cpp test_bus_spec.cpp test_socketcan_bus.cpp
  LIBS armloop::io armloop_malloc_guard)
