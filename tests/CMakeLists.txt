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
  add_subdirectory(fuzz)
  add_subdirectory(soak)
  add_subdirectory(deploy)
endif()
if(PATHKD_WITH_BENCH)
  add_subdirectory(bench)
endif()
add_subdirectory(install)  # the installed package, used by a project outside the tree

# What ./pathkd.sh test builds in its sanitizer folders: everything the server,
# client, io, animation, engine, soak and fuzz tests run (pathkd_sanitized_tests), and
# the server's concurrency tests alone (pathkd_concurrency_tests, for TSan).
add_custom_target(pathkd_sanitized_tests)
add_custom_target(pathkd_concurrency_tests)
add_dependencies(pathkd_sanitized_tests pathkd_engine_tests pathkd_io_tests)
if(PATHKD_WITH_SERVICE)
  foreach(name framing scene_state handler client round_trip error_paths sessions hardening metrics cli)
    add_dependencies(pathkd_sanitized_tests pathkd_server_${name}_tests)
  endforeach()
  foreach(name scene_state handler sessions hardening)
    add_dependencies(pathkd_concurrency_tests pathkd_server_${name}_tests)
  endforeach()
  add_dependencies(pathkd_sanitized_tests pathkd-server pathkd_anim_tests pathkd_replay_tests
    pathkd_render_tests pathkd_fuzz_seed_tests pathkd_soak)
  get_property(_fuzz_targets DIRECTORY fuzz PROPERTY BUILDSYSTEM_TARGETS)
  foreach(target IN LISTS _fuzz_targets)
    add_dependencies(pathkd_sanitized_tests ${target})
  endforeach()
endif()
