# pathkd-trace: MESH + RAYS -> OUT through the engine (see src/usage.hpp).

add_executable(pathkd-trace
  src/main.cpp
  src/ray_file.cpp
  src/trace_stats.cpp
)
target_link_libraries(pathkd-trace PRIVATE
  pathkd_engine pathkd_meshio pathkd_stats CLI11::CLI11 nlohmann_json::nlohmann_json)

install(TARGETS pathkd-trace RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")

add_subdirectory(tests)  # the tool run end to end against the brute-force oracle
