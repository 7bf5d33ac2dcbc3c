# pathkd-server: Asio sessions -> request handler -> engine workers.
find_package(spdlog REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)

# Everything but main(), so that tests run the real server in-process.
add_library(pathkd_server_core STATIC
  src/worker_pool.cpp
  src/service_stats.cpp
  src/scene_state.cpp
  src/reply_builder.cpp
  src/wire_validation.cpp
  src/request_handler.cpp
  src/session.cpp
  src/server.cpp
)
target_include_directories(pathkd_server_core PUBLIC src)
target_include_directories(pathkd_server_core SYSTEM PUBLIC "${ASIO_INCLUDE_DIR}")
target_compile_definitions(pathkd_server_core PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED
  PRIVATE PATHKD_VERSION="${PROJECT_VERSION}")
target_link_libraries(pathkd_server_core PUBLIC pathkd_engine pathkd_proto spdlog::spdlog
  Threads::Threads)
target_compile_options(pathkd_server_core PRIVATE -Wall -Wextra)

add_executable(pathkd-server src/main.cpp)
target_link_libraries(pathkd-server PRIVATE pathkd_server_core CLI11::CLI11)
target_compile_options(pathkd-server PRIVATE -Wall -Wextra)
