# One folder per part under test (pathkd-trace's tests are beside it, in
# engine/tools/trace/tests), and the brute-force oracle that tests and bench share.
add_subdirectory(oracle)
add_subdirectory(stats)
add_subdirectory(engine)
add_subdirectory(io)
if(PATHKD_WITH_SERVICE)
  add_subdirectory(server)
  add_subdirectory(clients)
  add_subdirectory(python)
endif()
if(PATHKD_WITH_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(install)  # the installed package, used by a project outside the tree
