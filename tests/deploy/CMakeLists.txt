# Several pathkd-servers behind HAProxy (deploy/haproxy.cfg) on loopback; the
# HAProxy tests skip with a message when haproxy is not installed.
add_executable(pathkd_deploy_tests haproxy_test.cpp)
target_link_libraries(pathkd_deploy_tests PRIVATE pathkd_replay_core pathkd_engine pathkd_client
  nlohmann_json::nlohmann_json GTest::gtest_main)
if(NOT PATHKD_HAPROXY)
  set(PATHKD_HAPROXY "")
endif()
target_compile_definitions(pathkd_deploy_tests PRIVATE
  "PATHKD_SERVER_EXE=\"$<TARGET_FILE:pathkd-server>\""
  "PATHKD_REPLAY_EXE=\"$<TARGET_FILE:pathkd-replay>\""
  "PATHKD_HAPROXY_CFG=\"${PROJECT_SOURCE_DIR}/deploy/haproxy.cfg\""
  "PATHKD_HAPROXY=\"${PATHKD_HAPROXY}\"")
add_dependencies(pathkd_deploy_tests pathkd-server pathkd-replay)
gtest_discover_tests(pathkd_deploy_tests DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS deploy TIMEOUT 300 RUN_SERIAL TRUE SKIP_REGULAR_EXPRESSION "SKIPPED:")
