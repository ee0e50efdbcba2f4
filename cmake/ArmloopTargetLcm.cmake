# Cross builds: the venv's lcm package gives the host tools (lcm-gen, the
# jar) but its liblcm is built for this machine. Re-point the imported `lcm`
# target at the target's liblcm (Debian multiarch liblcm-dev:<arch>, LCM
# 1.3.1 on Debian 12); the C++ lcm-gen writes is header-only over the C API,
# which 1.3 already has.
# Multiarch -dev headers sit in /usr/include, which Debian's cross compilers
# search last (after their own libc's); no -I for it, or the host's libc
# headers would come first.
set(ARMLOOP_TARGET_LCM_INCLUDE_DIR /usr/include)
find_library(ARMLOOP_TARGET_LCM_LIBRARY NAMES lcm
  PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE} NO_DEFAULT_PATH)
if(NOT EXISTS ${ARMLOOP_TARGET_LCM_INCLUDE_DIR}/lcm/lcm-cpp.hpp OR NOT ARMLOOP_TARGET_LCM_LIBRARY)
  message(FATAL_ERROR
    "Cross build for ${CMAKE_SYSTEM_PROCESSOR}: no target liblcm found in "
    "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}. Install it with multiarch, e.g. "
    "`dpkg --add-architecture arm64 && apt-get update && apt-get install liblcm-dev:arm64` "
    "(./armloop build --preset aarch64 does this through scripts/bootstrap.sh cross).")
endif()
# The target's headers must win over the venv's (1.5) ones: lcm-cpp-impl.hpp
# must match the library it calls.
set_target_properties(lcm PROPERTIES
  IMPORTED_LOCATION "${ARMLOOP_TARGET_LCM_LIBRARY}"
  IMPORTED_LOCATION_RELEASE "${ARMLOOP_TARGET_LCM_LIBRARY}"
  IMPORTED_SONAME_RELEASE "liblcm.so.1"
  INTERFACE_INCLUDE_DIRECTORIES "")
set_target_properties(lcm-coretypes PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "")
message(STATUS "armloop: target liblcm ${ARMLOOP_TARGET_LCM_LIBRARY} (headers ${ARMLOOP_TARGET_LCM_INCLUDE_DIR}); lcm-gen from the venv")
