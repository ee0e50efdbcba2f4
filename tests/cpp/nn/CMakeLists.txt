# armloop::nn suites; ctest names are prefixed nn_ (`ctest -R nn`). They
# include the runtime's internal headers (firmware/nn/src) to reach the
# kernel table of every compiled-in path (portable, AVX2, AVX-512 VNNI)
# and compare them with references written from docs/nn_runtime.md.
get_target_property(_nn_dir armloop_nn SOURCE_DIR)

# armloop_nn_add_gtest(<name> [PREFIX p] SOURCES ... LIBS ...): armloop_add_gtest
# with a prefix (default nn_) on every discovered test.
function(armloop_nn_add_gtest name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;LIBS" ${ARGN})
  if(NOT ARG_PREFIX)
    set(ARG_PREFIX nn_)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/../support ${_nn_dir}/src)
  armloop_target_warnings(${name})
  gtest_discover_tests(${name} TEST_PREFIX ${ARG_PREFIX} DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 300)
endfunction()

armloop_nn_add_gtest(test_nn_kernels
  SOURCES test_fixed.cpp test_activation.cpp test_matvec.cpp
  LIBS armloop::nn)
armloop_nn_add_gtest(test_nn_recurrent
  SOURCES test_recurrent.cpp
  LIBS armloop::nn)
armloop_nn_add_gtest(test_nn_model
  SOURCES test_model.cpp
  LIBS armloop::nn armloop_malloc_guard)
armloop_nn_add_gtest(test_nn_ik_seed
  SOURCES test_ik_seed.cpp
  LIBS armloop::nn armloop_malloc_guard)
# The ARMLOOP_NN_PORTABLE build of the same sources passes the same suites.
armloop_nn_add_gtest(test_nn_portable_build PREFIX nn_portable_build.
  SOURCES test_fixed.cpp test_activation.cpp test_matvec.cpp test_recurrent.cpp test_model.cpp
  LIBS armloop_nn_portable armloop_malloc_guard)
