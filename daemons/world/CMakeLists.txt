# dfq_world_server: the one world server (dfq_world_server.h) that the world daemons plug a
# front end into (dfq-render: the OpenGL renderer as its sensor; dfq-screen: an X display),
# and its bus side (dfq_world_bus.h), which dfq-camera shares for publishing observations.
add_library(dfq_world_server STATIC dfq_world_server.c dfq_world_bus.c)
target_include_directories(dfq_world_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dfq_world_server PUBLIC dfq dfq_daemon_common dfq_lcmtypes dfq_proto PkgConfig::LCM)
