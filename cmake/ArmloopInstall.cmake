# Exported, namespaced targets: find_package(armloop) gives armloop::core,
# armloop::can_protocol, armloop::io, armloop::lcm_types ...
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

get_property(_armloop_export_targets GLOBAL PROPERTY ARMLOOP_EXPORT_TARGETS)
if(_armloop_export_targets)
  install(TARGETS ${_armloop_export_targets} EXPORT armloopTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(EXPORT armloopTargets NAMESPACE armloop::
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armloop)
  configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/armloopConfig.cmake.in
    ${CMAKE_CURRENT_BINARY_DIR}/armloopConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armloop)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/armloopConfigVersion.cmake
    COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/armloopConfig.cmake
                ${CMAKE_CURRENT_BINARY_DIR}/armloopConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/armloop)
endif()
