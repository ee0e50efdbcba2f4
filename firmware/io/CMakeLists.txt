# CAN bus backends behind armloop::io::CanBus, and armloop_can_probe.

# The CanFrame/CanFilter value types alone, for code that builds frames
# without opening a bus (can_protocol; a microcontroller build later).
add_library(io_headers INTERFACE)
target_include_directories(io_headers INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
armloop_export(io_headers)

add_library(io
  src/can_bus.cpp
  src/msgpack_subset.cpp
  src/socketcan_bus.cpp
  src/udp_can_bus.cpp
  src/udp_can_wire.cpp)
target_link_libraries(io PUBLIC armloop::io_headers)
armloop_target_warnings(io)
armloop_export(io)

install(DIRECTORY include/ DESTINATION include)

# candump/cansend-like probe for either backend (the interop tests' C++ peer).
add_executable(armloop_can_probe
  tools/can_probe.cpp
  tools/decoded_text.cpp
  tools/frame_text.cpp)
target_link_libraries(armloop_can_probe PRIVATE armloop::io armloop::can_protocol)
armloop_target_warnings(armloop_can_probe)
install(TARGETS armloop_can_probe RUNTIME DESTINATION bin)
