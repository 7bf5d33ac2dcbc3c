# pathkd-server: Asio sessions -> request handler -> engine workers.

# Everything but main(), so that tests run the real server in-process.
add_library(pathkd_server_core STATIC
  src/worker_pool.cpp
  src/memory_budget.cpp
  src/metrics.cpp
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
  Threads::Threads PRIVATE pathkd_stats prometheus-cpp::pull)

add_executable(pathkd-server src/main.cpp)
target_link_libraries(pathkd-server PRIVATE pathkd_server_core CLI11::CLI11)
install(TARGETS pathkd-server RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
