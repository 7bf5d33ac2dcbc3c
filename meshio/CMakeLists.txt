# pathkd_meshio: mesh files (OBJ, PLY, OFF, glTF bind pose) -> pathkd::MeshData.

add_library(pathkd_meshio
  src/io_error.cpp
  src/file_bytes.cpp
  src/text_scan.cpp
  src/mesh_builder.cpp
  src/obj_reader.cpp
  src/ply_reader.cpp
  src/off_reader.cpp
  src/gltf_accessors.cpp
  src/gltf_reader.cpp
  src/mesh_io.cpp
)
# Only the value types (MeshData, Error) are used, all inline: no pathkd_engine,
# so that mesh I/O and its tests build and run without OpenCL.
target_include_directories(pathkd_meshio
  PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
         "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>"
  PRIVATE src)
target_link_libraries(pathkd_meshio PUBLIC pathkd_types)
# libtinygltf.so carries the implementation (and links libstb itself), so no
# translation unit here defines TINYGLTF_IMPLEMENTATION or STB_IMAGE_IMPLEMENTATION.
target_link_libraries(pathkd_meshio PRIVATE ZLIB::ZLIB TinyGLTF::TinyGLTF)
target_compile_features(pathkd_meshio PUBLIC cxx_std_20)
set_target_properties(pathkd_meshio PROPERTIES POSITION_INDEPENDENT_CODE ON EXPORT_NAME meshio)
add_library(pathkd::meshio ALIAS pathkd_meshio)
install(TARGETS pathkd_meshio EXPORT pathkdTargets
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(FILES include/pathkd/mesh_io.hpp DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/pathkd")
