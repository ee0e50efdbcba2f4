cmake_minimum_required(VERSION 3.25)
project(armloop VERSION 0.1.0 LANGUAGES C CXX)

# armloop: fixed-rate firmware controller, ODE simulator and LCM/CAN protocols.
# The host-side Python (trainer/) is a separate pip project; this build only
# borrows its venv for code generators (lcm-gen, cantools) and liblcm.

option(ARMLOOP_BUILD_TESTS "Build the C++ GoogleTest suites" ON)
option(ARMLOOP_BUILD_SIM "Build the ODE simulator (needs libode-dev)" ON)
option(ARMLOOP_BUILD_JAVA "Build the Java jar of the LCM types (for lcm-spy)" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(ArmloopWarnings)
option(ARMLOOP_BAREMETAL "Build only the control core for a microcontroller (preset baremetal)" OFF)
if(ARMLOOP_BAREMETAL)  # firmware/baremetal: no OS, no LCM, no host tools
  add_subdirectory(firmware/baremetal)
  return()
endif()
include(ArmloopHostTools)   # ARMLOOP_PYTHON, lcm, cantools code generation

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Threads REQUIRED)

add_subdirectory(lcm_types)
add_subdirectory(firmware)
if(ARMLOOP_BUILD_SIM)
  add_subdirectory(sim)
endif()

if(ARMLOOP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

include(ArmloopInstall)
