# Mesh I/O tests: each reader on files the tests write, malformed inputs, the
# shared meshes' counts (skipped without ../shared/data), and pathkd-trace run
# end to end against a brute-force oracle.
find_package(ZLIB REQUIRED)
find_package(nlohmann_json REQUIRED)

add_library(pathkd_io_test_files STATIC test_files.cpp)
target_link_libraries(pathkd_io_test_files PUBLIC pathkd_meshio GTest::gtest ZLIB::ZLIB)

add_executable(pathkd_io_tests
  obj_reader_test.cpp
  ply_reader_test.cpp
  off_reader_test.cpp
  gltf_reader_test.cpp
  shared_meshes_test.cpp
  robustness_test.cpp
  assimp_gltf_test.cpp
)
target_link_libraries(pathkd_io_tests PRIVATE
  pathkd_io_test_files pathkd_meshio nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(pathkd_io_tests PRIVATE
  PATHKD_SHARED_DATA="${PATHKD_SHARED_DATA}")
target_compile_options(pathkd_io_tests PRIVATE -Wall -Wextra)
gtest_discover_tests(pathkd_io_tests DISCOVERY_TIMEOUT 60)

# The end-to-end test runs the real tool as a process, so it only needs the
# tool's path; it exists only where the tool (and so the engine) is built.
if(TARGET pathkd-trace)
  add_executable(pathkd_trace_cli_tests trace_cli_test.cpp)
  target_link_libraries(pathkd_trace_cli_tests PRIVATE
    pathkd_io_test_files nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(pathkd_trace_cli_tests PRIVATE
    PATHKD_TRACE_EXE="$<TARGET_FILE:pathkd-trace>")
  target_compile_options(pathkd_trace_cli_tests PRIVATE -Wall -Wextra)
  add_dependencies(pathkd_trace_cli_tests pathkd-trace)
  gtest_discover_tests(pathkd_trace_cli_tests DISCOVERY_TIMEOUT 60)
endif()
