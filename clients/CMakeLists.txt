# Clients of the server; one tool or library per folder.
add_subdirectory(lib)     # pathkd_client: requests, replies, a connection, a spawned server
add_subdirectory(anim)    # pathkd_anim: glTF animations evaluated into per-frame meshes
add_subdirectory(replay)  # pathkd-replay
add_subdirectory(render)  # pathkd-render
