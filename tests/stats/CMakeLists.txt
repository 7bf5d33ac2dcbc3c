# pathkd_stats on known values.
add_executable(pathkd_stats_tests stats_test.cpp)
target_link_libraries(pathkd_stats_tests PRIVATE pathkd_stats GTest::gtest_main)
gtest_discover_tests(pathkd_stats_tests DISCOVERY_TIMEOUT 60)
