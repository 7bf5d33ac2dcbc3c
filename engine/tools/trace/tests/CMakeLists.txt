# pathkd-trace run as a process on files the test writes, its OUT records
# judged by the brute-force oracle (tests/oracle): it only needs the tool's path.
add_executable(pathkd_trace_cli_tests trace_cli_test.cpp)
target_link_libraries(pathkd_trace_cli_tests PRIVATE
  pathkd_io_test_files pathkd_oracle nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(pathkd_trace_cli_tests PRIVATE
  PATHKD_TRACE_EXE="$<TARGET_FILE:pathkd-trace>")
add_dependencies(pathkd_trace_cli_tests pathkd-trace)
gtest_discover_tests(pathkd_trace_cli_tests DISCOVERY_TIMEOUT 60)
