# The installed package works outside the tree: install into a temporary prefix,
# then configure, build and run tests/install/consumer (find_package(pathkd), an
# Engine, a Scene, one ray) against it.
add_test(NAME install.find_package_consumer
  COMMAND "${CMAKE_COMMAND}"
    "-DBUILD_DIR=${PROJECT_BINARY_DIR}"
    "-DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work"
    "-DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer"
    "-DCXX_COMPILER=${CMAKE_CXX_COMPILER}"
    "-DBUILD_TYPE=$<IF:$<CONFIG:>,Release,$<CONFIG>>"
    -P "${CMAKE_CURRENT_SOURCE_DIR}/install_and_consume.cmake")
set_tests_properties(install.find_package_consumer PROPERTIES LABELS install TIMEOUT 300)
