# The installed package: the libraries' headers and archives, the executables, and
# pathkdConfig.cmake with its version file, so that another project's
# find_package(pathkd) gets pathkd::engine, pathkd::types and pathkd::meshio.
# Each folder installs its own targets into the export set pathkdTargets.
include(CMakePackageConfigHelpers)

# The embedded kernels: the engine links them privately, so a static engine's
# consumers link them too.
set_target_properties(pathkd_kernels PROPERTIES EXPORT_NAME kernels)
install(TARGETS pathkd_kernels EXPORT pathkdTargets ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}")

set(PATHKD_INSTALL_CMAKEDIR "${CMAKE_INSTALL_LIBDIR}/cmake/pathkd")
install(EXPORT pathkdTargets NAMESPACE pathkd:: DESTINATION "${PATHKD_INSTALL_CMAKEDIR}")
configure_package_config_file(cmake/pathkdConfig.cmake.in
  "${PROJECT_BINARY_DIR}/pathkdConfig.cmake" INSTALL_DESTINATION "${PATHKD_INSTALL_CMAKEDIR}")
# 0.x: a minor version may change the API.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/pathkdConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/pathkdConfig.cmake"
  "${PROJECT_BINARY_DIR}/pathkdConfigVersion.cmake" DESTINATION "${PATHKD_INSTALL_CMAKEDIR}")
