# The value types (rays, hits, meshes, build knobs, stats, errors): header only,
# for every library that passes them around without running the engine.
add_library(pathkd_types INTERFACE)
target_include_directories(pathkd_types INTERFACE
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/types/include>")
target_compile_features(pathkd_types INTERFACE cxx_std_20)

# The engine: host C++ over OpenCL. Its public headers (include/pathkd) name no
# OpenCL, Asio or FlatBuffers type.
add_library(pathkd_engine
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
target_link_libraries(pathkd_engine PUBLIC pathkd_types
                      PRIVATE OpenCL::OpenCL pathkd_kernels Threads::Threads)

add_subdirectory(inspect)      # download_tree, for the tests
add_subdirectory(tools/trace)  # pathkd-trace: MESH + RAYS -> OUT through the engine
