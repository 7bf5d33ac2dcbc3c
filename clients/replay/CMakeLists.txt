# pathkd-replay: replays glTF animations (or the embedded procedural one)
# against pathkd-server and measures the per-frame rebuild end to end.

# What pathkd-replay and pathkd-render share: one replaying connection and its
# summary (the spawned server is pathkd_client's).
add_library(pathkd_replay_core STATIC
  src/replay_client.cpp
  src/replay_summary.cpp
)
target_include_directories(pathkd_replay_core PUBLIC src)
target_link_libraries(pathkd_replay_core PUBLIC pathkd_anim pathkd_client nlohmann_json::nlohmann_json
  Threads::Threads PRIVATE pathkd_stats)

add_executable(pathkd-replay src/main.cpp)
target_link_libraries(pathkd-replay PRIVATE pathkd_replay_core CLI11::CLI11)
install(TARGETS pathkd-replay RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
