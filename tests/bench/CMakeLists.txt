# Tests of pathkd-bench (bench/): its own parts without engine or Embree, and
# the --quick run as a smoke test (results.json and charts exist, pathkd agrees
# with the brute-force oracle on every ray it checks; no timing is asserted).

add_executable(bench_core_tests
  oracle_test.cpp
  compare_test.cpp
  rays_test.cpp
  synthetic_test.cpp
  schedule_test.cpp
  measure_test.cpp
)
target_link_libraries(bench_core_tests PRIVATE pathkd_bench_core GTest::gtest_main)
gtest_discover_tests(bench_core_tests DISCOVERY_TIMEOUT 60)

if(TARGET pathkd-bench)
  set(_out "${CMAKE_CURRENT_BINARY_DIR}/quick_out")
  add_test(NAME bench_quick_run
           COMMAND ${CMAKE_COMMAND} -E env POCL_CACHE_DIR=${CMAKE_CURRENT_BINARY_DIR}/pocl_cache
                   $<TARGET_FILE:pathkd-bench> --quick --warmup 0.3 --out "${_out}")
  set_tests_properties(bench_quick_run PROPERTIES FIXTURES_SETUP bench_quick TIMEOUT 900)

  add_executable(bench_quick_check quick_check_test.cpp)
  target_link_libraries(bench_quick_check PRIVATE nlohmann_json::nlohmann_json GTest::gtest)
  add_test(NAME bench_quick_check COMMAND bench_quick_check "${_out}")
  set_tests_properties(bench_quick_check PROPERTIES FIXTURES_REQUIRED bench_quick TIMEOUT 60)
endif()
