# The engine: host C++ over OpenCL. Its public headers (include/pathkd) name no
# OpenCL, Asio or FlatBuffers type.
add_library(pathkd_engine
  src/error.cpp
  src/validate.cpp
  src/cl_device.cpp
  src/cl_programs.cpp
  src/engine.cpp
  src/scene.cpp
  src/build_pipeline.cpp
  src/frame.cpp
)
target_include_directories(pathkd_engine PUBLIC include PRIVATE src)
target_compile_definitions(pathkd_engine PRIVATE
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
target_link_libraries(pathkd_engine PRIVATE OpenCL::OpenCL pathkd_kernels Threads::Threads)
target_compile_options(pathkd_engine PRIVATE -Wall -Wextra)

# Mesh files (OBJ, PLY, OFF, glTF bind pose) -> MeshData. Kept apart from the
# engine so that the engine knows no file format.
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/io/CMakeLists.txt")
  add_subdirectory(io)
endif()
