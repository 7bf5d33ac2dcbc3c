# pathkd_client: the client library of pathkd-server (POSIX sockets; the
# wire types come from pathkd_proto), and a spawned pathkd-server child process.
# The tools and the server tests use it.
add_library(pathkd_client STATIC
  src/requests.cpp
  src/replies.cpp
  src/connection.cpp
  src/server_process.cpp
)
target_include_directories(pathkd_client PUBLIC include)
target_link_libraries(pathkd_client PUBLIC pathkd_proto Threads::Threads)
