# pathkd_anim: glTF 2.0 animations (and an embedded procedural one) evaluated
# per the glTF 2.0 specification into per-frame meshes for the engine or server.

add_library(pathkd_anim
  src/math.cpp
  src/model.cpp
  src/sampler.cpp
  src/topology.cpp
  src/gltf_loader.cpp
  src/animator.cpp
  src/procedural.cpp
  src/camera.cpp
)
target_include_directories(pathkd_anim PUBLIC include PRIVATE src)
target_link_libraries(pathkd_anim PUBLIC pathkd_types)
# Debian ships tinygltf as a shared library built with stb_image and
# nlohmann-json (README.Debian): link it, define no TINYGLTF_IMPLEMENTATION.
target_link_libraries(pathkd_anim PRIVATE TinyGLTF::TinyGLTF)
# The glTF accessor reader is pathkd_meshio's (pathkd/gltf_accessors.hpp).
target_link_libraries(pathkd_anim PRIVATE pathkd_meshio)
