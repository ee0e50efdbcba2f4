# armloop::cartesian_reference: Cartesian references for the two-link arm,
# solved to joint references by the IK in the tick (docs/ik_lcm.md). Apart
# from core because core must not depend on ik (ik builds on core).
include(GNUInstallDirs)

add_library(cartesian_reference STATIC src/circle_trajectory.cpp)
target_include_directories(cartesian_reference PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(cartesian_reference PUBLIC armloop::core armloop::ik)
target_compile_features(cartesian_reference PUBLIC cxx_std_17)
armloop_target_warnings(cartesian_reference)
armloop_export(cartesian_reference)
install(DIRECTORY include/armloop DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
