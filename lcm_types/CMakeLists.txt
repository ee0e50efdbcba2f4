# LCM message types. Only the .lcm sources live in git; lcm-gen writes the
# C++, Python and Java bindings into the build tree at build time.
file(GLOB ARMLOOP_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/armloop_msgs/*.lcm)
set(ARMLOOP_LCM_GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)

lcm_wrap_types(
  CPP_HEADERS armloop_lcm_cpp_headers
  PYTHON_SOURCES armloop_lcm_python_sources
  JAVA_SOURCES armloop_lcm_java_sources
  DESTINATION ${ARMLOOP_LCM_GEN_DIR}
  ${ARMLOOP_LCM_TYPES})

lcm_add_library(lcm_types CPP ${armloop_lcm_cpp_headers})
target_include_directories(lcm_types SYSTEM INTERFACE
  $<BUILD_INTERFACE:${ARMLOOP_LCM_GEN_DIR}>
  $<INSTALL_INTERFACE:include>)
armloop_export(lcm_types)
install(DIRECTORY ${ARMLOOP_LCM_GEN_DIR}/armloop_msgs DESTINATION include FILES_MATCHING PATTERN "*.hpp")

# Python bindings: a plain directory the host tools put on sys.path
# (armloop.paths.lcm_python_dir()); built by default so `armloop` finds them.
add_custom_target(lcm_types_python ALL DEPENDS ${armloop_lcm_python_sources})

if(ARMLOOP_BUILD_JAVA)
  find_package(Java 11 COMPONENTS Development REQUIRED)
  include(UseJava)
  get_target_property(ARMLOOP_LCM_JAR lcm-java JAR_FILE)
  add_jar(armloop_lcm_java
    SOURCES ${armloop_lcm_java_sources}
    INCLUDE_JARS ${ARMLOOP_LCM_JAR}
    OUTPUT_NAME armloop_lcm_types
    OUTPUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
  set(ARMLOOP_LCM_TYPES_JAR ${CMAKE_CURRENT_BINARY_DIR}/armloop_lcm_types.jar CACHE INTERNAL "")
  set(ARMLOOP_LCM_JAR ${ARMLOOP_LCM_JAR} CACHE INTERNAL "")
endif()
