# dfq_daemon_common: code shared by the daemons and the LCM tools: the OSMesa renderer,
# the daemon helpers (signals, loop, screening and counters -> status_t), the request checks
# of the two world servers (render, screen) and LCM logs of observations.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET GLOBAL osmesa)
add_library(dfq_daemon_common STATIC dfq_daemon.c dfq_gl_render.c dfq_obslog.c dfq_world_server.c)
target_include_directories(dfq_daemon_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dfq_daemon_common PUBLIC dfq dfq_lcmtypes dfq_proto PkgConfig::LCM PkgConfig::OSMESA m)
