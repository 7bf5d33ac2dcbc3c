# pathkd-bench: pathkd against Embree 3 in one process, on the same threads, scenes and
# rays. See README.md here.
#
# pathkd_bench_core holds what needs neither the engine nor Embree (scenes in
# code, rays, the oracle, comparison, statistics, the time schedule), so tests/bench can test it
# while the engine is being written.

add_library(pathkd_bench_core STATIC
  src/mesh.cpp
  src/synthetic.cpp
  src/rays.cpp
  src/compare.cpp
  src/schedule.cpp
  src/measure.cpp
)
target_include_directories(pathkd_bench_core PUBLIC src)
# The oracle is the tests' one (tests/oracle), so that the accuracy figures come from
# the same judge as the engine tests.
target_link_libraries(pathkd_bench_core PUBLIC pathkd_types pathkd_stats pathkd_oracle Threads::Threads
  nlohmann_json::nlohmann_json)

# pathkd-server-overhead: the service's cost over in-process engine calls
# (prints figures, asserts nothing). Needs the server, not Embree.
if(PATHKD_WITH_SERVICE)
  add_executable(pathkd-server-overhead overhead/overhead.cpp)
  target_link_libraries(pathkd-server-overhead PRIVATE pathkd_server_core pathkd_client pathkd_stats
    CLI11::CLI11)
endif()

# pathkd-bench itself needs Embree (optional, cmake/Dependencies.cmake).
if(NOT embree_FOUND)
  message(STATUS "pathkd-bench not built; missing: Embree 3 (libembree-dev)")
  return()
endif()

add_executable(pathkd-bench
  src/main.cpp
  src/scenes.cpp
  src/embree_runner.cpp
  src/pathkd_runner.cpp
  src/report.cpp
  src/warmup.cpp
)
target_link_libraries(pathkd-bench PRIVATE
  pathkd_bench_core pathkd_engine pathkd_meshio embree CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(pathkd-bench PRIVATE
  PATHKD_BENCH_SHARED_DATA="${PATHKD_SHARED_DATA}"
  PATHKD_BENCH_PYTHON="${PATHKD_BENCH_PYTHON}"
  PATHKD_BENCH_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_results.py"
  PATHKD_BENCH_HAVE_MESHIO)

# pathkd-bench-two-level: two-level scenes against the same scenes flattened and against
# Embree's instances (prints figures, asserts nothing).
add_executable(pathkd-bench-two-level two_level/two_level.cpp)
target_link_libraries(pathkd-bench-two-level PRIVATE
  pathkd_engine pathkd_meshio pathkd_stats embree CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(pathkd-bench-two-level PRIVATE
  PATHKD_BENCH_SHARED_DATA="${PATHKD_SHARED_DATA}")
