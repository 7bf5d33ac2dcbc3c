cmake_minimum_required(VERSION 3.22)
project(pathkd VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Where the third-party meshes live (tests and benchmarks skip without them).
set(PATHKD_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder of the shared test meshes (optional)")

find_package(Threads REQUIRED)
find_package(OpenCL REQUIRED)

enable_testing()

# Parts beyond the engine can be left out (a quicker build while working on it).
option(PATHKD_WITH_SERVICE "Build proto/, server/ and clients/" ON)
option(PATHKD_WITH_BENCH "Build bench/ (needs Embree)" ON)

add_subdirectory(kernels)   # .cl sources, embedded into the binary at build time
add_subdirectory(engine)    # host C++: device, buffers, build pipeline, trace; pathkd-trace
add_subdirectory(meshio)    # mesh files (OBJ, PLY, OFF, glTF bind pose) -> MeshData
if(PATHKD_WITH_SERVICE)
  add_subdirectory(proto)   # FlatBuffers wire schemas (flatc at build time)
  add_subdirectory(server)  # pathkd-server
  add_subdirectory(clients) # client library, animation, replay, render
endif()
if(PATHKD_WITH_BENCH)
  add_subdirectory(bench)   # pathkd-bench against Embree
endif()
add_subdirectory(tests)
