# pathkd-render: traces a camera view of a mesh file, a glTF animation frame or
# the procedural scene through pathkd-server and writes PNG images.

add_executable(pathkd-render
  src/main.cpp
  src/shading.cpp
  src/png_writer.cpp
)
target_include_directories(pathkd-render PRIVATE src)
# Debian's libstb-dev ships the implementations in libstb (no STB_*_IMPLEMENTATION here).
target_include_directories(pathkd-render SYSTEM PRIVATE "${STB_INCLUDE_DIR}")
target_link_libraries(pathkd-render PRIVATE pathkd_replay_core pathkd_meshio CLI11::CLI11
  "${STB_LIBRARY}")
install(TARGETS pathkd-render RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
