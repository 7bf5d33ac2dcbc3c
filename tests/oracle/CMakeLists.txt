# pathkd_oracle: the double-precision brute-force oracle, the one judge of the
# engine tests, pathkd-trace's tests and the benchmark. It is test code, so it
# lives here; bench/ links it too, so that the benchmark's accuracy figures come
# from the same judge.
add_library(pathkd_oracle STATIC oracle.cpp closest_hits.cpp)
target_include_directories(pathkd_oracle PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(pathkd_oracle PUBLIC pathkd_types PRIVATE Threads::Threads)
# Watertightness needs edge functions without fused multiply-add (watertight.hpp).
target_compile_options(pathkd_oracle PRIVATE -ffp-contract=off -O3)
