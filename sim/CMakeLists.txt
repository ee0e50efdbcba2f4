# sim/: the ODE two-link arm and the emulated ODrive drives in front of it.
#   sim_physics  the plant (ODE bodies, friction, disturbance): no bus, no LCM
#   sim_drives   one emulated ODrive axis per joint: CAN Simple in, torque out, no sockets
#   sim_engine   options, the lockstep/realtime clocks, bus service, truth outputs
#   armloop_sim  main(): flags -> bus -> SimEngine::run()
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

set(_sim_include
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)

add_library(sim_physics src/twolink_ode.cpp)
target_include_directories(sim_physics PUBLIC ${_sim_include})
target_link_libraries(sim_physics PUBLIC armloop::core PRIVATE PkgConfig::ODE)
armloop_target_warnings(sim_physics)
armloop_export(sim_physics)

add_library(sim_drives src/odrive_axis.cpp src/fault_injection.cpp)
target_include_directories(sim_drives PUBLIC ${_sim_include})
target_link_libraries(sim_drives PUBLIC armloop::can_protocol)
armloop_target_warnings(sim_drives)
armloop_export(sim_drives)

add_library(sim_engine
  src/sim_engine.cpp
  src/sim_options.cpp
  src/sim_stats.cpp
  src/truth_csv.cpp
  src/truth_publisher.cpp)
target_include_directories(sim_engine PUBLIC ${_sim_include})
target_link_libraries(sim_engine
  PUBLIC sim_physics sim_drives armloop::io armloop::util
  PRIVATE armloop::lcm_types lcm)
armloop_target_warnings(sim_engine)
armloop_export(sim_engine)

add_executable(armloop_sim app/sim_main.cpp)
target_link_libraries(armloop_sim PRIVATE sim_engine)
set_target_properties(armloop_sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/sim)
armloop_target_warnings(armloop_sim)
install(TARGETS armloop_sim RUNTIME DESTINATION bin)

install(DIRECTORY include/ DESTINATION include)
