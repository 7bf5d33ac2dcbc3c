# pathkd-trace: MESH + RAYS -> OUT through the engine (see src/usage.hpp).
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)

add_executable(pathkd-trace
  src/main.cpp
  src/ray_file.cpp
  src/trace_stats.cpp
)
target_link_libraries(pathkd-trace PRIVATE
  pathkd_engine pathkd_meshio CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_options(pathkd-trace PRIVATE -Wall -Wextra)
