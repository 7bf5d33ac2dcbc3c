# Server tests: framing and verifier alone, the request handler with bytes in
# and out, the real server in-process on a port the OS picks, and the
# executable as a child process.
add_library(pathkd_server_testlib STATIC test_support.cpp)
target_include_directories(pathkd_server_testlib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(pathkd_server_testlib PUBLIC pathkd_server_core pathkd_client GTest::gtest)

# The concurrency tests (many threads over one server or handler) also run under
# TSan in ./pathkd.sh test: label server-concurrency (which -L server matches too).
set(_concurrency scene_state handler sessions hardening)
foreach(name framing scene_state handler client round_trip error_paths sessions hardening metrics
    two_level)
  add_executable(pathkd_server_${name}_tests ${name}_test.cpp)
  target_link_libraries(pathkd_server_${name}_tests PRIVATE pathkd_server_testlib GTest::gtest_main)
  set(label server)
  if(name IN_LIST _concurrency)
    set(label server-concurrency)
  endif()
  gtest_discover_tests(pathkd_server_${name}_tests DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS ${label} TIMEOUT 120)
endforeach()

add_executable(pathkd_server_cli_tests cli_test.cpp)
target_link_libraries(pathkd_server_cli_tests PRIVATE pathkd_client GTest::gtest_main)
target_compile_definitions(pathkd_server_cli_tests PRIVATE
  "PATHKD_SERVER_EXE=\"$<TARGET_FILE:pathkd-server>\"")
add_dependencies(pathkd_server_cli_tests pathkd-server)
gtest_discover_tests(pathkd_server_cli_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS server TIMEOUT 120)
