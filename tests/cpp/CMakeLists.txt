# C++ test suites (GoogleTest). Each area has its own directory; ctest runs
# them all, and `./armloop test` runs ctest inside a private network
# namespace so tests that need multicast find a loopback route.
find_package(GTest REQUIRED)
include(GoogleTest)

# armloop_add_gtest(<name> SOURCES ... LIBS ...)
function(armloop_add_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/support)
  armloop_target_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
endfunction()

# A malloc/new counting guard for "no allocation in the tick" tests (see
# tests/cpp/support/malloc_guard.hpp). Linked into a test binary it replaces
# the global allocation functions of that binary.
add_library(armloop_malloc_guard STATIC support/malloc_guard.cpp)
target_include_directories(armloop_malloc_guard PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)

add_subdirectory(io)
add_subdirectory(can)
add_subdirectory(core)
add_subdirectory(nn)
add_subdirectory(learned)
add_subdirectory(ik)
add_subdirectory(cartesian)
if(ARMLOOP_BUILD_SIM)
  add_subdirectory(sim)
endif()
add_subdirectory(app)

armloop_add_gtest(test_malloc_guard SOURCES support/guard_selftest.cpp LIBS armloop_malloc_guard)
