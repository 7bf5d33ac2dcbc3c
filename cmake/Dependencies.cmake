# Every package pathkd builds against, found once, here. All are Debian packages
# (./pathkd.sh installs them and names each).
# Folders use the targets and variables this file defines and find nothing themselves.

find_package(Threads REQUIRED)
find_package(OpenCL REQUIRED)
# Mesh files: gzip, and glTF through Debian's libtinygltf (a shared library built with
# stb_image and nlohmann-json, so no translation unit defines TINYGLTF_IMPLEMENTATION).
find_package(ZLIB REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED CONFIG)

if(PATHKD_WITH_SERVICE)
  find_package(FlatBuffers REQUIRED CONFIG)
  find_package(spdlog REQUIRED CONFIG)
  find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)  # header-only, no CMake config
  # Prometheus metrics (--metrics-listen): prometheus-cpp-dev's core and pull exposer.
  find_package(prometheus-cpp CONFIG REQUIRED)
  # The balancer the deploy tests put in front of several servers (optional: they skip).
  find_program(PATHKD_HAPROXY haproxy PATHS /usr/sbin /sbin)
  # Debian's libstb-dev ships the implementations in libstb (no STB_*_IMPLEMENTATION here).
  find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
  find_library(STB_LIBRARY stb REQUIRED)
endif()

if(PATHKD_WITH_BENCH)
  # Optional: without Embree, bench/ builds its tested core but not pathkd-bench.
  find_package(embree 3 QUIET)
  # Charts need Debian's matplotlib, which lives with the system interpreter.
  if(EXISTS /usr/bin/python3)
    set(_pathkd_python /usr/bin/python3)
  else()
    find_package(Python3 COMPONENTS Interpreter QUIET)
    set(_pathkd_python "${Python3_EXECUTABLE}")
  endif()
  set(PATHKD_BENCH_PYTHON "${_pathkd_python}" CACHE FILEPATH "Python with matplotlib, for the charts")
endif()

# Tests.
find_package(GTest REQUIRED)
include(GoogleTest)
find_package(assimp QUIET)  # optional cross-checks of the glTF readers
