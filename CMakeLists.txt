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

# Parts beyond the engine can be left out (a quicker build while working on it).
option(PATHKD_WITH_SERVICE "Build proto/, server/ and clients/" ON)
option(PATHKD_WITH_BENCH "Build bench/ (pathkd-bench needs Embree)" ON)
option(PATHKD_WERROR "Treat compiler warnings as errors (./pathkd.sh test turns it on)" OFF)
# Sanitizers for every target of the tree: "address,undefined" or "thread" (./pathkd.sh
# test builds both in their own folders). UBSan reports abort the test that hit them.
set(PATHKD_SANITIZE "" CACHE STRING "Sanitizers: address,undefined or thread (empty: none)")
set_property(CACHE PATHKD_SANITIZE PROPERTY STRINGS "" "address,undefined" "thread")
if(PATHKD_SANITIZE)
  if(NOT PATHKD_SANITIZE MATCHES "^(address,undefined|undefined,address|address|undefined|thread)$")
    message(FATAL_ERROR "PATHKD_SANITIZE: '${PATHKD_SANITIZE}' is not address,undefined or thread")
  endif()
  add_compile_options(-fsanitize=${PATHKD_SANITIZE} -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=${PATHKD_SANITIZE})
  if(PATHKD_SANITIZE MATCHES "undefined")
    add_compile_options(-fno-sanitize-recover=undefined)
  endif()
  message(STATUS "pathkd: sanitizers ${PATHKD_SANITIZE} on every target")
endif()
# libFuzzer targets (tests/fuzz) fuzzed by CTest; needs clang (./pathkd.sh test uses
# clang-14 in its address,undefined folder).
option(PATHKD_FUZZ "Build the libFuzzer targets and fuzz them in CTest (clang)" OFF)
if(PATHKD_FUZZ)
  include(CheckCXXSourceCompiles)
  set(CMAKE_REQUIRED_FLAGS -fsanitize=fuzzer)
  check_cxx_source_compiles("extern \"C\" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) { return 0; }"
    PATHKD_HAVE_LIBFUZZER)
  unset(CMAKE_REQUIRED_FLAGS)
  if(NOT PATHKD_HAVE_LIBFUZZER)
    message(WARNING "PATHKD_FUZZ: ${CMAKE_CXX_COMPILER} has no -fsanitize=fuzzer (use clang); "
                    "only the corpus replays are built")
    set(PATHKD_FUZZ OFF)
  endif()
endif()

include(GNUInstallDirs)
include(cmake/Dependencies.cmake)

# The one set of warnings, linked by every target of the tree (see the end of this file).
add_library(pathkd_warnings INTERFACE)
target_compile_options(pathkd_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${PATHKD_WERROR}>:-Werror>)

enable_testing()

add_subdirectory(kernels)    # .cl sources, embedded into the binary at build time
add_subdirectory(stats)      # median and percentile, for every tool that reports timings
add_subdirectory(engine)     # host C++: device, buffers, build pipeline, trace; pathkd-trace
add_subdirectory(meshio)     # mesh files (OBJ, PLY, OFF, glTF bind pose) -> MeshData
if(PATHKD_WITH_SERVICE)
  add_subdirectory(proto)    # FlatBuffers wire schema (flatc at build time), framing
  add_subdirectory(server)   # pathkd-server
  add_subdirectory(clients)  # client library, animation, replay, render
endif()
if(PATHKD_WITH_BENCH)
  add_subdirectory(bench)    # pathkd-bench against Embree, pathkd-server-overhead
endif()
add_subdirectory(tests)
include(cmake/Install.cmake)  # pathkdConfig.cmake, for find_package(pathkd)

# Every library and executable defined above compiles with pathkd_warnings: walked
# here rather than named in each folder, so that no translation unit is left out.
# BUILD_INTERFACE keeps it out of the installed targets' usage requirements.
function(pathkd_link_warnings dir)
  get_property(targets DIRECTORY "${dir}" PROPERTY BUILDSYSTEM_TARGETS)
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    if(type MATCHES "^(STATIC_LIBRARY|SHARED_LIBRARY|MODULE_LIBRARY|OBJECT_LIBRARY|EXECUTABLE)$")
      target_link_libraries(${target} PRIVATE $<BUILD_INTERFACE:pathkd_warnings>)
    endif()
  endforeach()
  get_property(subdirs DIRECTORY "${dir}" PROPERTY SUBDIRECTORIES)
  foreach(subdir IN LISTS subdirs)
    pathkd_link_warnings("${subdir}")
  endforeach()
endfunction()
pathkd_link_warnings("${PROJECT_SOURCE_DIR}")
