# pathkd-bench: pathkd against Embree 3 in one process (issue 3). See README.md.
#
# pathkd_bench_core holds what needs neither the engine nor Embree (scenes in
# code, rays, the oracle, comparison, statistics, the time schedule), so tests/bench can test it
# while the engine is being written.

add_library(pathkd_bench_core STATIC
  src/mesh.cpp
  src/synthetic.cpp
  src/rays.cpp
  src/oracle.cpp
  src/compare.cpp
  src/stats.cpp
  src/schedule.cpp
)
target_include_directories(pathkd_bench_core PUBLIC src)
target_link_libraries(pathkd_bench_core PUBLIC pathkd_types Threads::Threads)
target_compile_options(pathkd_bench_core PRIVATE -Wall -Wextra)
# Watertightness of the oracle needs edge functions without fused multiply-add.
set_source_files_properties(src/oracle.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off;-O3")

# pathkd-server-overhead: the service's cost over in-process engine calls
# (prints figures, asserts nothing). Needs the server, not Embree.
if(PATHKD_WITH_SERVICE)
  add_executable(pathkd-server-overhead overhead/overhead.cpp)
  target_link_libraries(pathkd-server-overhead PRIVATE pathkd_server_core pathkd_client CLI11::CLI11)
  target_compile_options(pathkd-server-overhead PRIVATE -Wall -Wextra)
endif()

find_package(embree 3 QUIET)
find_package(CLI11 QUIET)
find_package(nlohmann_json 3 QUIET)

set(_missing "")
if(NOT TARGET pathkd_engine)
  list(APPEND _missing "pathkd_engine")
endif()
if(NOT embree_FOUND)
  list(APPEND _missing "Embree 3 (libembree-dev)")
endif()
if(NOT CLI11_FOUND)
  list(APPEND _missing "CLI11 (libcli11-dev)")
endif()
if(NOT nlohmann_json_FOUND)
  list(APPEND _missing "nlohmann_json (nlohmann-json3-dev)")
endif()
if(_missing)
  message(STATUS "pathkd-bench not built; missing: ${_missing}")
  return()
endif()

# Charts need Debian's matplotlib, which lives with the system interpreter.
if(EXISTS /usr/bin/python3)
  set(_python /usr/bin/python3)
else()
  find_package(Python3 COMPONENTS Interpreter QUIET)
  set(_python "${Python3_EXECUTABLE}")
endif()
set(PATHKD_BENCH_PYTHON "${_python}" CACHE FILEPATH "Python with matplotlib, for the charts")

add_executable(pathkd-bench
  src/main.cpp
  src/scenes.cpp
  src/measure.cpp
  src/embree_runner.cpp
  src/pathkd_runner.cpp
  src/report.cpp
)
target_link_libraries(pathkd-bench PRIVATE
  pathkd_bench_core pathkd_engine embree CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(pathkd-bench PRIVATE -Wall -Wextra)
target_compile_definitions(pathkd-bench PRIVATE
  PATHKD_BENCH_SHARED_DATA="${PATHKD_SHARED_DATA}"
  PATHKD_BENCH_PYTHON="${PATHKD_BENCH_PYTHON}"
  PATHKD_BENCH_PLOT_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/plot_results.py")
if(TARGET pathkd_meshio)
  target_link_libraries(pathkd-bench PRIVATE pathkd_meshio)
  target_compile_definitions(pathkd-bench PRIVATE PATHKD_BENCH_HAVE_MESHIO)
else()
  message(STATUS "pathkd-bench: pathkd_meshio not found; file scenes will be skipped")
endif()
