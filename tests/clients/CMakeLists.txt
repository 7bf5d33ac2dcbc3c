# Tests of the clients: animation evaluation (pathkd_anim), bad glTF input, and
# the replay tool end to end against a real pathkd-server.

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
gtest_discover_tests(pathkd_anim_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS anim TIMEOUT 300)

# End to end: pathkd-replay and its client loop against a real pathkd-server.
if(TARGET pathkd-server AND TARGET pathkd-replay)
  add_executable(pathkd_replay_tests replay_e2e_test.cpp gltf_writer.cpp)
  target_link_libraries(pathkd_replay_tests PRIVATE pathkd_replay_core nlohmann_json::nlohmann_json
    GTest::gtest_main)
  target_compile_definitions(pathkd_replay_tests PRIVATE
    PATHKD_SERVER_EXE="$<TARGET_FILE:pathkd-server>"
    PATHKD_REPLAY_EXE="$<TARGET_FILE:pathkd-replay>")
  add_dependencies(pathkd_replay_tests pathkd-server pathkd-replay)
  gtest_discover_tests(pathkd_replay_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS clients TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# End to end: pathkd-render's PNGs, decoded with stb_image (Debian's libstb).
if(TARGET pathkd-server AND TARGET pathkd-render)
  add_executable(pathkd_render_tests render_e2e_test.cpp gltf_writer.cpp)
  target_include_directories(pathkd_render_tests SYSTEM PRIVATE "${STB_INCLUDE_DIR}")
  target_link_libraries(pathkd_render_tests PRIVATE nlohmann_json::nlohmann_json "${STB_LIBRARY}"
    GTest::gtest_main)
  target_compile_definitions(pathkd_render_tests PRIVATE
    PATHKD_SERVER_EXE="$<TARGET_FILE:pathkd-server>"
    PATHKD_RENDER_EXE="$<TARGET_FILE:pathkd-render>")
  add_dependencies(pathkd_render_tests pathkd-server pathkd-render)
  gtest_discover_tests(pathkd_render_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS clients TIMEOUT 300 RUN_SERIAL TRUE)
endif()
