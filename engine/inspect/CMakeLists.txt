# Read access to built frames (download_tree), for the engine tests' structural
# checks. Not installed: the engine's API ends at engine/include.
add_library(pathkd_engine_inspect STATIC src/tree_view.cpp)
target_include_directories(pathkd_engine_inspect PUBLIC include
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/../src")
target_compile_definitions(pathkd_engine_inspect PRIVATE
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
target_link_libraries(pathkd_engine_inspect PUBLIC pathkd_engine PRIVATE OpenCL::OpenCL)
