# The value types (rays, hits, meshes, build knobs, stats, errors): header only,
# for every library that passes them around without running the engine.
add_library(pathkd_types INTERFACE)
target_include_directories(pathkd_types INTERFACE
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/types/include>"
  "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>")
target_compile_features(pathkd_types INTERFACE cxx_std_20)

# The engine: host C++ over OpenCL. Its public headers (include/pathkd) name no
# OpenCL, Asio or FlatBuffers type.
add_library(pathkd_engine
  src/validate.cpp
  src/cl_device.cpp
  src/cl_programs.cpp
  src/engine.cpp
  src/scene.cpp
  src/buffer_pool.cpp
  src/device_sort.cpp
  src/build_pipeline.cpp
  src/build_kd.cpp
  src/build_bvh.cpp
  src/frame.cpp
  src/ray_order.cpp
  src/top_level.cpp
  src/two_level_scene.cpp
  src/two_level_trace.cpp
)
target_include_directories(pathkd_engine
  PUBLIC "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>"
         "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>"
  PRIVATE src)
target_compile_definitions(pathkd_engine PRIVATE
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
target_link_libraries(pathkd_engine PUBLIC pathkd_types
                      PRIVATE OpenCL::OpenCL pathkd_kernels Threads::Threads)

# Installed as pathkd::types and pathkd::engine (cmake/Install.cmake); the
# embedded kernels travel with the engine as pathkd::kernels.
set_target_properties(pathkd_types PROPERTIES EXPORT_NAME types)
set_target_properties(pathkd_engine PROPERTIES EXPORT_NAME engine)
add_library(pathkd::types ALIAS pathkd_types)
add_library(pathkd::engine ALIAS pathkd_engine)
install(TARGETS pathkd_types pathkd_engine EXPORT pathkdTargets
  ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}" LIBRARY DESTINATION "${CMAKE_INSTALL_LIBDIR}")
install(FILES include/pathkd/engine.hpp types/include/pathkd/types.hpp
  DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/pathkd")

add_subdirectory(inspect)      # download_tree, for the tests
add_subdirectory(tools/trace)  # pathkd-trace: MESH + RAYS -> OUT through the engine
