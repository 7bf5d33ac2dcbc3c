# Clients of the engine and of the server; one tool or library per folder.
foreach(dir lib anim replay render)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt")
    add_subdirectory(${dir})
  endif()
endforeach()
