# The soak with faults (pathkd_soak against a pathkd-server child on loopback). CTest
# runs a small one; server/README.md documents the larger run.
add_executable(pathkd_soak soak.cpp)
target_link_libraries(pathkd_soak PRIVATE pathkd_server_testlib pathkd_client CLI11::CLI11
  nlohmann_json::nlohmann_json)
target_compile_definitions(pathkd_soak PRIVATE
  "PATHKD_SERVER_EXE=\"$<TARGET_FILE:pathkd-server>\"")
add_dependencies(pathkd_soak pathkd-server)
add_test(NAME soak.small COMMAND pathkd_soak --clients 4 --frames 600 --fault-threads 3)
set_tests_properties(soak.small PROPERTIES LABELS soak TIMEOUT 600 RUN_SERIAL TRUE)
