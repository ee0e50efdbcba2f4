# The control binary. `firmware_app` holds everything but main() so tests can
# drive the real loop in-process.
add_library(firmware_app STATIC
  src/control_loop.cpp
  src/drive_bank.cpp
  src/firmware_nets.cpp
  src/firmware_options.cpp
  src/ik_server.cpp
  src/publisher.cpp
  src/rt_setup.cpp
  src/stats_report.cpp)
target_include_directories(firmware_app PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_link_libraries(firmware_app
  PUBLIC armloop::core armloop::learned armloop::can_protocol armloop::io armloop::util Threads::Threads
         armloop::ik armloop::cartesian_reference
  PRIVATE armloop::lcm_types lcm)
armloop_target_warnings(firmware_app)
armloop_export(firmware_app)

add_executable(armloop_firmware src/main.cpp)
target_link_libraries(armloop_firmware PRIVATE firmware_app armloop::util)
armloop_target_warnings(armloop_firmware)
install(TARGETS armloop_firmware RUNTIME DESTINATION bin)
install(DIRECTORY include/ DESTINATION include)

# --self-test (docs/deploy.md): the NN kernels against the committed golden
# vectors and the ASMC against values derived from the model equations,
# generated into the build tree by selftest/asmc_reference.py.
set(_armloop_asmc_ref ${CMAKE_CURRENT_BINARY_DIR}/selftest/asmc_reference.h)
add_custom_command(
  OUTPUT ${_armloop_asmc_ref}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_CURRENT_BINARY_DIR}/selftest
  COMMAND "${ARMLOOP_PYTHON}" ${CMAKE_CURRENT_SOURCE_DIR}/selftest/asmc_reference.py ${_armloop_asmc_ref}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/selftest/asmc_reference.py
  COMMENT "ASMC reference values for the self-test"
  VERBATIM)
target_sources(armloop_firmware PRIVATE src/self_test.cpp ${_armloop_asmc_ref})
target_include_directories(armloop_firmware PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/selftest)
target_link_libraries(armloop_firmware PRIVATE armloop::models)
