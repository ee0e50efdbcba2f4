# The control core on a Cortex-M7 with FPU (the `baremetal` preset,
# cmake/toolchains/arm-none-eabi-cortex-m7.cmake): one image per committed
# RNN model, plus the ASMC alone, each checked for heap symbols after the
# link, and a size table (arm-none-eabi-size) of all of them. See
# docs/deploy.md for how to read it.
#
# The IK seed nets (*_ik_{f32,s8}) get an image each too: the ASMC core plus
# the seed, answered between ticks (ik_seed_service.c).
#
# Compiled here: firmware/core (headers; the tick's template), the C99 NN
# runtime's portable sources and the model headers. Not compiled: the
# trajectory generators and loaders (set-up code with heap tables and file
# I/O), the Eigen IK solver (firmware/ik), io/, can/, app/ (the Linux
# binary's layers).
set(_armloop_root ${CMAKE_CURRENT_SOURCE_DIR}/../..)
# Every preset passes the venv's interpreter; no generator runs here.
set(_armloop_python_unused "${ARMLOOP_PYTHON}")
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

# The runtime's sources minus the x86 vector paths (they compile to nothing
# on Arm anyway; listing them would only add empty objects).
set(ARMLOOP_MCU_NN_SOURCES
  ${_armloop_root}/firmware/nn/src/activation.c
  ${_armloop_root}/firmware/nn/src/activation_tables.c
  ${_armloop_root}/firmware/nn/src/dense.c
  ${_armloop_root}/firmware/nn/src/gru.c
  ${_armloop_root}/firmware/nn/src/ik_seed.c
  ${_armloop_root}/firmware/nn/src/kernel_select.c
  ${_armloop_root}/firmware/nn/src/lstm.c
  ${_armloop_root}/firmware/nn/src/matvec_portable.c
  ${_armloop_root}/firmware/nn/src/rnn_model.c)
add_library(armloop_mcu_nn STATIC ${ARMLOOP_MCU_NN_SOURCES})
set_target_properties(armloop_mcu_nn PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_include_directories(armloop_mcu_nn
  PUBLIC ${_armloop_root}/firmware/nn/include
  PRIVATE ${_armloop_root}/firmware/nn/src)
target_compile_definitions(armloop_mcu_nn PRIVATE ARMLOOP_NN_PORTABLE)
target_compile_options(armloop_mcu_nn PRIVATE -ffp-contract=off)  # as firmware/nn
armloop_target_warnings(armloop_mcu_nn)

set(ARMLOOP_MCU_FORBIDDEN_SYMBOLS malloc free calloc realloc _malloc_r _free_r _sbrk _sbrk_r
    _Znwj _Znaj __cxa_allocate_exception __cxa_throw)
set(ARMLOOP_MCU_IMAGES "")

# Compiles <target> against firmware/models/<model>.h, naming it through
# <prefix> (the model), <prefix>_UPPER (its macros' prefix), <prefix>_HEADER
# and <prefix>_S8 (1: int8, 0: f32).
function(_armloop_mcu_use_model target prefix model)
  string(TOUPPER ${model} upper)
  if(model MATCHES "_s8$")
    set(s8 1)
  else()
    set(s8 0)
  endif()
  target_compile_definitions(${target} PRIVATE ${prefix}=${model} ${prefix}_UPPER=${upper}
                             ${prefix}_HEADER="${model}.h" ${prefix}_S8=${s8})
  target_include_directories(${target} PRIVATE ${_armloop_root}/firmware/models)
endfunction()

# armloop_mcu_image(<name> [MODEL <RNN model name>] [IK_SEED <IK seed model name>])
function(armloop_mcu_image name)
  cmake_parse_arguments(ARG "" "MODEL;IK_SEED" "" ${ARGN})
  set(target armloop_mcu_${name})
  add_executable(${target} footprint.cpp startup.c no_heap.cpp)
  set_target_properties(${target} PROPERTIES SUFFIX ".elf")
  target_include_directories(${target} PRIVATE ${_armloop_root}/firmware/core/include)
  target_link_libraries(${target} PRIVATE Eigen3::Eigen armloop_mcu_nn m)
  # Eigen: no dynamic allocation can exist in fixed-size code; this makes
  # any that slipped in a compile error instead of a heap.
  target_compile_definitions(${target} PRIVATE EIGEN_NO_MALLOC EIGEN_NO_DEBUG EIGEN_DONT_VECTORIZE)
  if(ARG_MODEL)
    _armloop_mcu_use_model(${target} ARMLOOP_MCU_MODEL ${ARG_MODEL})
    if(ARG_MODEL MATCHES "_gru_")
      target_compile_definitions(${target} PRIVATE ARMLOOP_MCU_CELL_GRU=1)
    endif()
  endif()
  if(ARG_IK_SEED)
    target_sources(${target} PRIVATE ik_seed_service.c)
    _armloop_mcu_use_model(${target} ARMLOOP_MCU_IK_SEED ${ARG_IK_SEED})
  endif()
  target_link_options(${target} PRIVATE -nostartfiles -Wl,-Map=$<TARGET_FILE:${target}>.map)
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} -DELF=$<TARGET_FILE:${target}>
            "-DFORBIDDEN=${ARMLOOP_MCU_FORBIDDEN_SYMBOLS}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_no_heap.cmake
    VERBATIM)
  set(ARMLOOP_MCU_IMAGES ${ARMLOOP_MCU_IMAGES} ${target} PARENT_SCOPE)
endfunction()

armloop_mcu_image(asmc)
file(GLOB _armloop_model_headers CONFIGURE_DEPENDS ${_armloop_root}/firmware/models/*.h)
foreach(header IN LISTS _armloop_model_headers)
  get_filename_component(model ${header} NAME_WE)
  if(model MATCHES "^[a-z0-9]+_(lstm|gru)_(f32|s8)$")  # the RNN models; not *_vectors
    armloop_mcu_image(${model} MODEL ${model})
  elseif(model MATCHES "^[a-z0-9]+_ik_(f32|s8)$")  # the IK seed nets, beside the ASMC core
    armloop_mcu_image(${model} IK_SEED ${model})
  endif()
endforeach()

set(_elfs "")
foreach(t IN LISTS ARMLOOP_MCU_IMAGES)
  list(APPEND _elfs $<TARGET_FILE:${t}>)
endforeach()
add_custom_target(footprint ALL
  COMMAND ${CMAKE_COMMAND} -DSIZE=${CMAKE_SIZE} "-DELFS=${_elfs}"
          -DOUT=${CMAKE_BINARY_DIR}/footprint.txt -P ${CMAKE_CURRENT_SOURCE_DIR}/size_table.cmake
  DEPENDS ${ARMLOOP_MCU_IMAGES}
  COMMENT "Cortex-M7 footprint (text/data/bss per image)"
  VERBATIM)
