# ODrive CAN Simple protocol. The DBC is the single source of the byte
# layouts: cantools turns it into C at build time (build tree only) and
# can_protocol adds the node id scheme and typed messages on top.
armloop_cantools_c_library(odrive_cansimple_c
  DBC ${CMAKE_CURRENT_SOURCE_DIR}/odrive_cansimple.dbc
  DATABASE_NAME odrive_cansimple)
armloop_target_warnings(odrive_cansimple_c)
armloop_export(odrive_cansimple_c)

add_library(can_protocol src/odrive_protocol.cpp)
target_include_directories(can_protocol PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
# io_headers, not io: encoding frames needs the CanFrame type, not sockets.
target_link_libraries(can_protocol
  PUBLIC armloop::io_headers
  PRIVATE odrive_cansimple_c)
armloop_target_warnings(can_protocol)
armloop_export(can_protocol)

install(DIRECTORY include/ DESTINATION include)
# The generated header, from where armloop_cantools_c_library writes it.
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/odrive_cansimple.h
  DESTINATION include/armloop/generated)
