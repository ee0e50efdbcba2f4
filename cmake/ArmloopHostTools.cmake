# Host-side code generators and liblcm, taken from the project venv.
#
# ARMLOOP_PYTHON is the venv interpreter (./armloop creates it). It provides
#   - cantools  (C pack/unpack code from the DBC, generated at build time)
#   - lcm       (PyPI wheel: liblcm, headers, lcm-gen, lcm.jar and a CMake package)
# A cross build can instead point lcm_DIR at the target's liblcm package.

set(ARMLOOP_PYTHON "${CMAKE_SOURCE_DIR}/.venv/bin/python" CACHE FILEPATH
    "Python interpreter of the project venv (provides cantools and lcm)")
if(NOT EXISTS "${ARMLOOP_PYTHON}")
  message(FATAL_ERROR
    "ARMLOOP_PYTHON='${ARMLOOP_PYTHON}' does not exist. Run ./armloop setup first "
    "(it creates .venv), or pass -DARMLOOP_PYTHON=/path/to/python with cantools and lcm installed.")
endif()

if(NOT lcm_DIR)
  execute_process(
    COMMAND "${ARMLOOP_PYTHON}" -c
      "import lcm, pathlib; print(pathlib.Path(lcm.__file__).resolve().parent.parent / 'lib' / 'lcm' / 'cmake')"
    OUTPUT_VARIABLE _armloop_lcm_cmake_dir
    OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _armloop_lcm_rc)
  if(NOT _armloop_lcm_rc EQUAL 0)
    message(FATAL_ERROR "The venv at ${ARMLOOP_PYTHON} has no 'lcm' package (pip install lcm).")
  endif()
  set(lcm_DIR "${_armloop_lcm_cmake_dir}" CACHE PATH "Directory of lcmConfig.cmake")
endif()
find_package(lcm CONFIG REQUIRED)
include(${LCM_USE_FILE})   # lcm_wrap_types()
if(CMAKE_CROSSCOMPILING)
  include(ArmloopTargetLcm)  # link the target's liblcm, not the venv's
endif()

# armloop_cantools_c_library(<target> DBC <file.dbc> DATABASE_NAME <prefix>)
#
# Generates <prefix>.h/.c from the DBC with `cantools generate_c_source` into
# the build tree and wraps them in a static C library <target>. Nothing
# generated is committed; editing the DBC regenerates the code.
function(armloop_cantools_c_library target)
  cmake_parse_arguments(ARG "" "DBC;DATABASE_NAME" "" ${ARGN})
  set(out_dir "${CMAKE_CURRENT_BINARY_DIR}/generated")
  set(gen_c "${out_dir}/${ARG_DATABASE_NAME}.c")
  set(gen_h "${out_dir}/${ARG_DATABASE_NAME}.h")
  add_custom_command(
    OUTPUT "${gen_c}" "${gen_h}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${out_dir}"
    COMMAND "${ARMLOOP_PYTHON}" -m cantools generate_c_source
            --database-name "${ARG_DATABASE_NAME}" -o "${out_dir}" "${ARG_DBC}"
    DEPENDS "${ARG_DBC}"
    COMMENT "cantools: generating ${ARG_DATABASE_NAME}.c/.h from ${ARG_DBC}"
    VERBATIM)
  add_library(${target} STATIC "${gen_c}" "${gen_h}")
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${out_dir}>
    $<INSTALL_INTERFACE:include/armloop/generated>)
  set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()
