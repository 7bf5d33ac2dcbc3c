# Mesh I/O tests: each reader on files the tests write, malformed inputs, the
# shared meshes' counts (skipped without ../shared/data). pathkd-trace's tests,
# which use pathkd_io_test_files, are in engine/tools/trace/tests.

add_library(pathkd_io_test_files STATIC test_files.cpp)
target_include_directories(pathkd_io_test_files PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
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
gtest_discover_tests(pathkd_io_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS io)
