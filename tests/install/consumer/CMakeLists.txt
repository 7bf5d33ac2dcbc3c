# A project outside the tree: pathkd found as an installed package.
cmake_minimum_required(VERSION 3.22)
project(pathkd_consumer LANGUAGES CXX)
find_package(pathkd 0.1 REQUIRED)
add_executable(pathkd_consumer main.cpp)
target_link_libraries(pathkd_consumer PRIVATE pathkd::engine)
