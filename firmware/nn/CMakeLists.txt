# armloop::nn: the C99 runtime of the learned inverse dynamics
# (docs/nn_runtime.md). No malloc, no OS calls, no global mutable state: the
# same sources build for a bare-metal Cortex-M7. Vector paths (AVX-512 VNNI,
# AVX2) compile in only when the compiler targets them.
#
#   ARMLOOP_NN_NATIVE    -march=native for armloop_nn only (default ON unless
#                        cross-compiling), so this host's vector paths build
#   ARMLOOP_NN_PORTABLE  force the portable C path (defines ARMLOOP_NN_PORTABLE)
#
# armloop::models: the exported model headers (firmware/models/<name>.h).
include(GNUInstallDirs)
include(CheckCCompilerFlag)

if(CMAKE_CROSSCOMPILING)
  set(_armloop_nn_native_default OFF)
else()
  set(_armloop_nn_native_default ON)
endif()
option(ARMLOOP_NN_NATIVE "Build armloop_nn with -march=native (the host's vector paths)" ${_armloop_nn_native_default})
option(ARMLOOP_NN_PORTABLE "Force the portable C path of armloop_nn" OFF)
check_c_compiler_flag(-march=native ARMLOOP_NN_HAS_MARCH_NATIVE)

set(ARMLOOP_NN_SOURCES
  src/activation.c
  src/activation_tables.c
  src/dense.c
  src/gru.c
  src/ik_seed.c
  src/kernel_select.c
  src/lstm.c
  src/matvec_avx2.c
  src/matvec_avx512.c
  src/matvec_portable.c
  src/rnn_model.c)

# armloop_nn_add_library(<target> [PORTABLE]): the runtime's sources as one
# static library (the shipped one, and a portable twin for the benchmark).
function(armloop_nn_add_library target)
  cmake_parse_arguments(ARG "PORTABLE" "" "" ${ARGN})
  add_library(${target} STATIC ${ARMLOOP_NN_SOURCES})
  set_target_properties(${target} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_include_directories(${target}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_FUNCTION_LIST_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/src)
  # No contraction: the double normalisation / de-normalisation must match
  # the Python reference's operation order exactly (vector code uses FMA
  # explicitly where it wants it).
  target_compile_options(${target} PRIVATE $<$<C_COMPILER_ID:GNU,Clang>:-ffp-contract=off>)
  if(ARMLOOP_NN_NATIVE AND ARMLOOP_NN_HAS_MARCH_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
  if(ARG_PORTABLE OR ARMLOOP_NN_PORTABLE)
    target_compile_definitions(${target} PRIVATE ARMLOOP_NN_PORTABLE)
  endif()
  if(UNIX)
    target_link_libraries(${target} PUBLIC m) # expf, tanhf, floor
  endif()
  armloop_target_warnings(${target})
endfunction()

armloop_nn_add_library(armloop_nn)
# armloop_export() names the alias after the target; this one is armloop::nn.
add_library(armloop::nn ALIAS armloop_nn)
set_property(GLOBAL APPEND PROPERTY ARMLOOP_EXPORT_TARGETS armloop_nn)
set_target_properties(armloop_nn PROPERTIES EXPORT_NAME nn)
install(DIRECTORY include/armloop_nn DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

# The same sources with ARMLOOP_NN_PORTABLE (benchmark comparison, tests).
armloop_nn_add_library(armloop_nn_portable PORTABLE)

# Model headers written by the exporter (`armloop export`) into firmware/models.
get_filename_component(_armloop_models_dir "${CMAKE_CURRENT_SOURCE_DIR}/../models" ABSOLUTE)
add_library(armloop_models INTERFACE)
target_include_directories(armloop_models INTERFACE
  $<BUILD_INTERFACE:${_armloop_models_dir}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/armloop_models>)
target_link_libraries(armloop_models INTERFACE armloop_nn)
add_library(armloop::models ALIAS armloop_models)
set_property(GLOBAL APPEND PROPERTY ARMLOOP_EXPORT_TARGETS armloop_models)
set_target_properties(armloop_models PROPERTIES EXPORT_NAME models)
install(DIRECTORY ${_armloop_models_dir}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/armloop_models
  OPTIONAL FILES_MATCHING PATTERN "*.h")

# Step-time benchmark (a report, not a test): paper-size LSTM and GRU,
# f32 and s8, JSON on stdout. The _portable twin shows the vector speed-up.
foreach(_variant IN ITEMS "" "_portable")
  add_executable(armloop_nn_bench${_variant} tools/nn_bench.c)
  set_target_properties(armloop_nn_bench${_variant} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_link_libraries(armloop_nn_bench${_variant} PRIVATE armloop_nn${_variant})
  armloop_target_warnings(armloop_nn_bench${_variant})
endforeach()
