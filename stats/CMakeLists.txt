# pathkd_stats: median and nearest-rank percentile, for every tool that reports timings.
add_library(pathkd_stats STATIC src/stats.cpp)
target_include_directories(pathkd_stats PUBLIC include)
target_compile_features(pathkd_stats PUBLIC cxx_std_20)
