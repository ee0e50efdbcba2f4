# armloop::core suites. Each binary is one concern; test_core_no_alloc
# links a checked build of the core (below) instead of armloop::core.
armloop_add_gtest(test_core_model
  SOURCES test_twolink_model.cpp test_asmc.cpp
  LIBS armloop::core)
armloop_add_gtest(test_core_trajectory
  SOURCES test_sines_trajectory.cpp test_csv_trajectory.cpp
  LIBS armloop::core)
armloop_add_gtest(test_core_control_step
  SOURCES test_control_step.cpp
  LIBS armloop::core)
armloop_add_gtest(test_core_learned_controllers
  SOURCES test_learned_controllers.cpp
  LIBS armloop::core)
armloop_add_gtest(test_core_closed_loop
  SOURCES test_closed_loop.cpp
  LIBS armloop::core)
armloop_add_gtest(test_core_other_joint_counts
  SOURCES test_other_joint_counts.cpp
  LIBS armloop::core)

# The core's sources again, with EIGEN_RUNTIME_NO_MALLOC and live
# assertions (also in Release), so Eigen itself aborts on a heap allocation
# anywhere in the tick while set_is_malloc_allowed(false).
get_target_property(_core_sources core SOURCES)
get_target_property(_core_dir core SOURCE_DIR)
list(TRANSFORM _core_sources PREPEND "${_core_dir}/")
add_library(core_eigen_no_malloc STATIC ${_core_sources})
target_include_directories(core_eigen_no_malloc PUBLIC "${_core_dir}/include")
target_link_libraries(core_eigen_no_malloc PUBLIC Eigen3::Eigen)
target_compile_definitions(core_eigen_no_malloc PUBLIC EIGEN_RUNTIME_NO_MALLOC)
target_compile_options(core_eigen_no_malloc PUBLIC -UNDEBUG)
armloop_target_warnings(core_eigen_no_malloc)
armloop_add_gtest(test_core_no_alloc
  SOURCES test_no_alloc.cpp
  LIBS core_eigen_no_malloc armloop_malloc_guard)

# Link-level proof of the tick's rules (see tick_symbols.cpp).
add_library(core_tick_symbols OBJECT tick_symbols.cpp)
target_include_directories(core_tick_symbols PRIVATE "${_core_dir}/include")
target_link_libraries(core_tick_symbols PRIVATE Eigen3::Eigen)
target_compile_options(core_tick_symbols PRIVATE -fno-exceptions -fno-rtti)
armloop_target_warnings(core_tick_symbols)
add_test(NAME core_tick_undefined_symbols
         COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DOBJECTS=$<TARGET_OBJECTS:core_tick_symbols>"
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_tick_symbols.cmake)
