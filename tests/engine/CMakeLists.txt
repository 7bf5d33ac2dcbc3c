# Engine tests: seeded scene and ray generators, host-side tree checks, and one
# GoogleTest executable per topic, judged by the brute-force oracle (tests/oracle).
add_library(pathkd_engine_testlib STATIC
  scenes.cpp
  tree_check.cpp
  bvh_check.cpp
  test_util.cpp
)
target_include_directories(pathkd_engine_testlib PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(pathkd_engine_testlib PUBLIC pathkd_engine pathkd_engine_inspect pathkd_oracle
  GTest::gtest Threads::Threads)
if(EXISTS "${PATHKD_SHARED_DATA}")
  get_filename_component(pathkd_data_abs "${PATHKD_SHARED_DATA}" ABSOLUTE)
  target_compile_definitions(pathkd_engine_testlib PRIVATE "PATHKD_SHARED_DATA=\"${pathkd_data_abs}\"")
endif()
# The mesh loader is another part of the project; without it a minimal reader in
# test_util.cpp reads the two test meshes.
if(TARGET pathkd_meshio)
  target_link_libraries(pathkd_engine_testlib PRIVATE pathkd_meshio)
  target_compile_definitions(pathkd_engine_testlib PRIVATE PATHKD_HAVE_MESHIO)
else()
  target_link_libraries(pathkd_engine_testlib PRIVATE ZLIB::ZLIB)
endif()

set(PATHKD_ENGINE_TESTS checks stages hits meshes watertight validation scene_api precision bvh
    two_level packets ray_order)
# Suites that test the kd-tree's own stages run once; the others (oracle scenes, adversarial
# scenes, watertightness, the API) run again with every scene built as a BVH.
# (bvh, packets and ray_order choose their structures themselves.)
set(PATHKD_KD_ONLY_TESTS checks stages bvh packets ray_order)
foreach(name ${PATHKD_ENGINE_TESTS})
  add_executable(pathkd_test_${name} test_${name}.cpp)
  target_link_libraries(pathkd_test_${name} PRIVATE pathkd_engine_testlib GTest::gtest_main)
  # One process per executable: each process pays for an Engine (OpenCL context, programs
  # from PoCL's cache, about a second here), so per-test processes would double the time.
  add_test(NAME engine.${name} COMMAND pathkd_test_${name})
  set_tests_properties(engine.${name} PROPERTIES LABELS engine TIMEOUT 300)
  if(NOT name IN_LIST PATHKD_KD_ONLY_TESTS)
    add_test(NAME engine.${name}.bvh COMMAND pathkd_test_${name})
    set_tests_properties(engine.${name}.bvh PROPERTIES LABELS engine TIMEOUT 300
                         ENVIRONMENT PATHKD_TEST_STRUCTURE=bvh)
  endif()
endforeach()
add_custom_target(pathkd_engine_tests DEPENDS pathkd_engine_testlib)
foreach(name ${PATHKD_ENGINE_TESTS})
  add_dependencies(pathkd_engine_tests pathkd_test_${name})
endforeach()
