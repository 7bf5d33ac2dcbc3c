# Tests of the clients: animation evaluation (pathkd_anim), bad glTF input, and
# the replay tool end to end against a real pathkd-server.
find_package(TinyGLTF REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(assimp QUIET)

add_executable(pathkd_anim_tests
  gltf_writer.cpp
  reference_evaluator.cpp
  sampler_test.cpp
  generated_gltf_test.cpp
  shared_assets_test.cpp
  procedural_test.cpp
  bad_input_test.cpp
)
target_link_libraries(pathkd_anim_tests PRIVATE pathkd_anim TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json
  GTest::gtest_main)
target_compile_definitions(pathkd_anim_tests PRIVATE PATHKD_SHARED_DATA="${PATHKD_SHARED_DATA}")
if(assimp_FOUND)
  target_sources(pathkd_anim_tests PRIVATE assimp_crosscheck_test.cpp)
  target_link_libraries(pathkd_anim_tests PRIVATE assimp::assimp)
endif()
gtest_discover_tests(pathkd_anim_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
