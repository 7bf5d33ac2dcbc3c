# Server tests: framing and verifier alone, the request handler with bytes in
# and out, the real server in-process on a port the OS picks, and the
# executable as a child process.
add_library(pathkd_server_testlib STATIC test_support.cpp)
target_include_directories(pathkd_server_testlib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(pathkd_server_testlib PUBLIC pathkd_server_core pathkd_client GTest::gtest)

foreach(name framing scene_state handler client round_trip error_paths sessions hardening)
  add_executable(pathkd_server_${name}_tests ${name}_test.cpp)
  target_link_libraries(pathkd_server_${name}_tests PRIVATE pathkd_server_testlib GTest::gtest_main)
  gtest_discover_tests(pathkd_server_${name}_tests DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS server TIMEOUT 120)
endforeach()

add_executable(pathkd_server_cli_tests cli_test.cpp)
target_link_libraries(pathkd_server_cli_tests PRIVATE pathkd_client GTest::gtest_main)
target_compile_definitions(pathkd_server_cli_tests PRIVATE
  "PATHKD_SERVER_EXE=\"$<TARGET_FILE:pathkd-server>\"")
add_dependencies(pathkd_server_cli_tests pathkd-server)
gtest_discover_tests(pathkd_server_cli_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS server TIMEOUT 120)
