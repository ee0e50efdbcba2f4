# The control binary. `firmware_app` holds everything but main() so tests can
# drive the real loop in-process.
add_library(firmware_app STATIC
  src/control_loop.cpp
  src/drive_bank.cpp
  src/firmware_nets.cpp
  src/firmware_options.cpp
  src/publisher.cpp
  src/rt_setup.cpp
  src/stats_report.cpp)
target_include_directories(firmware_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(firmware_app
  PUBLIC armloop::core armloop::learned armloop::can_protocol armloop::io armloop::util Threads::Threads
  PRIVATE armloop::lcm_types lcm)
armloop_target_warnings(firmware_app)
armloop_export(firmware_app)

add_executable(armloop_firmware src/main.cpp)
target_link_libraries(armloop_firmware PRIVATE firmware_app armloop::util)
armloop_target_warnings(armloop_firmware)
install(TARGETS armloop_firmware RUNTIME DESTINATION bin)
install(DIRECTORY include/ DESTINATION include)
