# armloop::core: models, ASMC, trajectories, safety and the tick. No OS, no
# I/O, no LCM. The templates are defined in include/armloop/core/impl/ and
# instantiated here for the two-link arm (N = 2); other N include impl/.
include(GNUInstallDirs)

add_library(core STATIC
  src/controller.cpp
  src/csv_trajectory.cpp
  src/sines_trajectory.cpp
  src/trajectory_csv.cpp
  src/trajectory_factory.cpp
  src/twolink_defaults.cpp)
target_include_directories(core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(core PUBLIC Eigen3::Eigen)
target_compile_features(core PUBLIC cxx_std_17)
armloop_target_warnings(core)
armloop_export(core)
install(DIRECTORY include/armloop DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
