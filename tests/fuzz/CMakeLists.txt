# Fuzz targets: one framed message through the server's decode, verify and validate
# path (no device), the glTF readers (pathkd_meshio's and pathkd_anim's), and the
# PLY, OBJ and OFF readers. Every build runs each target's entry point over its seed
# corpus and its regression inputs (fuzz.<name>.replay); with PATHKD_FUZZ (clang with
# libFuzzer) CTest also fuzzes each for PATHKD_FUZZ_SECONDS (fuzz.<name>).

set(_corpus "${CMAKE_CURRENT_SOURCE_DIR}/corpus")
set(_regressions "${CMAKE_CURRENT_SOURCE_DIR}/regressions")

# name, sources, libraries, format (mesh readers)
set(_targets message obj ply off gltf anim_gltf)
set(_message_sources fuzz_message.cpp)
set(_message_libs pathkd_server_core pathkd_client pathkd_engine)
foreach(format obj ply off gltf)
  set(_${format}_sources fuzz_mesh.cpp)
  set(_${format}_libs pathkd_meshio)
endforeach()
set(_obj_format kObj)
set(_ply_format kPly)
set(_off_format kOff)
set(_gltf_format kGltf)
set(_anim_gltf_sources fuzz_anim_gltf.cpp)
set(_anim_gltf_libs pathkd_anim)

function(pathkd_fuzz_target name kind)
  set(exe pathkd_fuzz_${name}${kind})
  if(kind STREQUAL "_replay")
    add_executable(${exe} ${_${name}_sources} replay_main.cpp)
  else()
    add_executable(${exe} ${_${name}_sources})
    target_compile_options(${exe} PRIVATE -fsanitize=fuzzer)
    target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
  endif()
  target_link_libraries(${exe} PRIVATE ${_${name}_libs})
  if(_${name}_format)
    target_compile_definitions(${exe} PRIVATE PATHKD_FUZZ_FORMAT=${_${name}_format})
  endif()
endfunction()

foreach(name IN LISTS _targets)
  pathkd_fuzz_target(${name} _replay)
  add_test(NAME fuzz.${name}.replay
    COMMAND pathkd_fuzz_${name}_replay "${_corpus}/${name}" "${_regressions}/${name}")
  set_tests_properties(fuzz.${name}.replay PROPERTIES LABELS fuzz TIMEOUT 120)
endforeach()

add_executable(pathkd_fuzz_seed_tests seeds_test.cpp)
target_link_libraries(pathkd_fuzz_seed_tests PRIVATE pathkd_meshio pathkd_anim pathkd_proto
  GTest::gtest_main)
target_compile_definitions(pathkd_fuzz_seed_tests PRIVATE PATHKD_FUZZ_CORPUS="${_corpus}")
gtest_discover_tests(pathkd_fuzz_seed_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS fuzz)

# The seed writer (its output is committed under corpus/).
add_executable(pathkd_fuzz_make_seeds make_seeds.cpp ../clients/gltf_writer.cpp)
target_include_directories(pathkd_fuzz_make_seeds PRIVATE ../clients)
target_link_libraries(pathkd_fuzz_make_seeds PRIVATE pathkd_server_core pathkd_client
  nlohmann_json::nlohmann_json)

if(PATHKD_FUZZ)
  set(PATHKD_FUZZ_SECONDS 30 CACHE STRING "Seconds CTest fuzzes each target (PATHKD_FUZZ)")
  # Coverage feedback from the code under test, not only from the harnesses.
  foreach(lib pathkd_proto pathkd_server_core pathkd_client pathkd_meshio pathkd_anim)
    target_compile_options(${lib} PRIVATE -fsanitize=fuzzer-no-link)
  endforeach()
  foreach(name IN LISTS _targets)
    pathkd_fuzz_target(${name} "")
    set(work "${CMAKE_CURRENT_BINARY_DIR}/work/${name}")
    set(crashes "${CMAKE_CURRENT_BINARY_DIR}/crashes/${name}/")
    file(MAKE_DIRECTORY "${work}" "${crashes}")
    # New inputs go to the first folder (in the build tree); the seeds and the
    # regressions are read only. A crash, leak, timeout or out-of-memory fails the test
    # and leaves its input in build/.../crashes/<name>/.
    # libFuzzer stops at a corpus folder that does not exist: regressions only when kept.
    set(inputs "${_corpus}/${name}")
    if(EXISTS "${_regressions}/${name}")
      list(APPEND inputs "${_regressions}/${name}")
    endif()
    add_test(NAME fuzz.${name}
      COMMAND pathkd_fuzz_${name} -max_total_time=${PATHKD_FUZZ_SECONDS} -timeout=20
              -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=${crashes}
              "${work}" ${inputs})
    set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz
      TIMEOUT 300 ENVIRONMENT "ASAN_OPTIONS=detect_leaks=1;UBSAN_OPTIONS=print_stacktrace=1")
  endforeach()
endif()
