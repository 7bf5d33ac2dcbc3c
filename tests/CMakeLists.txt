find_package(GTest REQUIRED)
include(GoogleTest)
# One folder per part under test.
foreach(dir engine io server clients bench)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
