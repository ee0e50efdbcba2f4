# Small set-up utilities shared by the armloop binaries (firmware, sim, tools).
add_library(util INTERFACE)
target_include_directories(util INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:include>)
armloop_export(util)
install(DIRECTORY include/ DESTINATION include)
